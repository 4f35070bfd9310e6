"""Build the vessel meshes of the workbench from a parametric hull.

Run ``python assets/make_meshes.py`` to rebuild ``assets/<vessel>_{hull,superstructure,rudder}.glb``
and ``assets/meshes.json``. Two ships that look different:

* ``cargo`` — a 150 m container ship: full-bodied hull (block coefficient ≈ 0.7),
  transom stern, an aft bridge and funnel, container stacks on deck.
* ``patrol`` — a 30 m patrol boat: fine V-shaped hull, raked bow, a forward
  wheelhouse with a mast.

Frame: x forward (bow at +x), y to port, z up, metres, waterline at z = 0.
The rudder is its own mesh with its stock (the axis it turns about) on the
local z axis, so the app deflects it with one rotation about z; the stock's
position in the vessel frame is ``rudder_pivot_m`` in ``meshes.json``.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import trimesh

ASSETS = Path(__file__).resolve().parent


@dataclass(frozen=True)
class HullShape:
    """Parameters of the lofted hull.

    length_m, beam_m : overall length and beam
    draft_m, freeboard_m : depth below and above the waterline
    bow_fullness, stern_fullness : exponent of the waterline taper towards bow
        and stern (large = full, box-like; small = fine)
    deadrise : section shape exponent (1 = round bilge, < 1 = V-shaped)
    transom : fraction of the beam kept at the stern (a flat transom)
    """

    length_m: float
    beam_m: float
    draft_m: float
    freeboard_m: float
    bow_fullness: float
    stern_fullness: float
    deadrise: float
    transom: float


def hull_mesh(shape: HullShape, n_stations: int = 48, n_section: int = 16) -> trimesh.Trimesh:
    """A closed hull lofted through cross-sections along x."""
    half_l = shape.length_m / 2
    xs = np.linspace(-half_l, half_l, n_stations)
    xi = xs / half_l  # −1 stern … +1 bow
    half_beam = np.where(
        xi >= 0,
        1 - np.abs(xi) ** shape.bow_fullness,
        1 - (1 - shape.transom) * np.abs(xi) ** shape.stern_fullness,
    )
    half_beam = np.maximum(half_beam, 0.02) * shape.beam_m / 2
    # The keel rises towards the bow so the stem is raked.
    keel = -shape.draft_m * np.where(xi > 0.6, 1 - ((xi - 0.6) / 0.4) ** 2 * 0.7, 1.0)
    # A section runs from the port deck edge down to the keel and up to starboard.
    angles = np.linspace(0, np.pi, n_section)
    rings = []
    for x, hb, k in zip(xs, half_beam, keel):
        c, s = np.cos(angles), np.sin(angles)
        y = hb * np.sign(c) * np.abs(c) ** shape.deadrise
        z = k * s ** 0.5
        ring = np.column_stack([np.full(n_section, x), y, z])
        deck = np.array([[x, -hb, shape.freeboard_m], [x, hb, shape.freeboard_m]])
        rings.append(np.vstack([deck[1], ring, deck[0]]))
    rings = np.array(rings)  # (stations, m, 3), a closed loop per station
    m = rings.shape[1]
    vertices = rings.reshape(-1, 3)
    faces = []
    for i in range(n_stations - 1):
        for j in range(m):
            a, b = i * m + j, i * m + (j + 1) % m
            c, d = a + m, b + m
            faces += [[a, c, b], [b, c, d]]
    # Caps: fan from each end ring's centroid.
    for i, flip in ((0, False), (n_stations - 1, True)):
        centre = len(vertices)
        vertices = np.vstack([vertices, rings[i].mean(axis=0)])
        for j in range(m):
            a, b = i * m + j, i * m + (j + 1) % m
            faces.append([centre, b, a] if flip else [centre, a, b])
    mesh = trimesh.Trimesh(vertices, np.array(faces), process=True)
    # The rings and caps are wound consistently by construction; only the overall
    # orientation may be inside-out (trimesh's fix_normals would need networkx).
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def box(extents, centre) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=extents, transform=trimesh.transformations.translation_matrix(centre))


def paint(mesh: trimesh.Trimesh, rgb) -> trimesh.Trimesh:
    """Give ``mesh`` a matte material of colour ``rgb``.

    glTF's default material is fully metallic, which renders black without an
    environment map (the workbench runs without one), hence an explicit
    dielectric material.
    """
    material = trimesh.visual.material.PBRMaterial(
        baseColorFactor=np.array([*rgb, 255], dtype=np.uint8), metallicFactor=0.0, roughnessFactor=0.75)
    mesh.visual = trimesh.visual.TextureVisuals(material=material)
    return mesh


def assemble(parts) -> trimesh.Scene:
    """One scene (one glTF file) holding several single-coloured meshes."""
    scene = trimesh.Scene()
    for i, part in enumerate(parts):
        scene.add_geometry(part, geom_name=f"part_{i}")
    return scene


def rudder_mesh(chord_m: float, span_m: float, thickness_m: float) -> trimesh.Trimesh:
    """A flat rudder blade hanging below its stock at the origin, trailing edge towards −x."""
    blade = box([chord_m, thickness_m, span_m], [-0.45 * chord_m, 0, -span_m / 2])
    stock = trimesh.creation.cylinder(radius=thickness_m * 0.8, height=span_m * 0.4,
                                      transform=trimesh.transformations.translation_matrix([0, 0, span_m * 0.15]))
    return assemble([paint(blade, (230, 150, 20)), paint(stock, (60, 60, 60))])


def cargo() -> dict:
    shape = HullShape(length_m=150, beam_m=24, draft_m=8, freeboard_m=5, bow_fullness=2.2,
                      stern_fullness=4.0, deadrise=0.25, transom=0.55)
    hull = assemble([paint(hull_mesh(shape), (170, 40, 35))])
    deck = 5.0
    parts = [paint(box([22, 20, 12], [-58, 0, deck + 6]), (235, 235, 230)),  # accommodation block
             paint(box([10, 26, 3], [-56, 0, deck + 13.5]), (235, 235, 230)),  # bridge wings
             paint(box([6, 5, 10], [-68, 0, deck + 17]), (40, 40, 45))]  # funnel
    colours = [(30, 90, 170), (200, 120, 30), (40, 140, 70), (180, 40, 40), (120, 120, 130)]
    rng = np.random.default_rng(7)
    for k, x in enumerate(np.arange(-38, 62, 12.5)):
        tiers = int(rng.integers(2, 5))
        width = 20 if x < 50 else 12
        parts.append(paint(box([12, width, 2.6 * tiers], [x, 0, deck + 1.3 * tiers]), colours[k % len(colours)]))
    superstructure = assemble(parts)
    rudder = rudder_mesh(chord_m=6.0, span_m=7.0, thickness_m=0.6)
    return {"hull": hull, "superstructure": superstructure, "rudder": rudder,
            "rudder_pivot_m": [-72.0, 0.0, -0.5], "shape": asdict(shape)}


def patrol() -> dict:
    shape = HullShape(length_m=30, beam_m=6.5, draft_m=1.6, freeboard_m=2.2, bow_fullness=1.3,
                      stern_fullness=6.0, deadrise=0.7, transom=0.8)
    hull = assemble([paint(hull_mesh(shape), (125, 135, 145))])
    deck = 2.2
    parts = [paint(box([8, 4.6, 2.6], [2.0, 0, deck + 1.3]), (210, 215, 220)),  # wheelhouse
             paint(box([3.5, 4.0, 0.3], [3.8, 0, deck + 2.75]), (30, 40, 60)),  # bridge windows roof
             paint(trimesh.creation.cylinder(radius=0.15, height=6.0,
                                             transform=trimesh.transformations.translation_matrix([0.5, 0, deck + 5.6])),
                   (60, 60, 60)),  # mast
             paint(box([0.3, 2.4, 0.15], [0.5, 0, deck + 7.5]), (60, 60, 60)),  # yard
             paint(box([2.0, 1.4, 1.0], [9.0, 0, deck + 0.5]), (90, 95, 100)),  # bow gun mount
             paint(box([1.8, 0.2, 0.2], [10.8, 0, deck + 0.8]), (50, 50, 50)),  # barrel
             paint(box([5, 5.4, 0.9], [-8.0, 0, deck + 0.45]), (190, 195, 200))]  # aft deck housing
    superstructure = assemble(parts)
    rudder = rudder_mesh(chord_m=1.2, span_m=1.4, thickness_m=0.15)
    return {"hull": hull, "superstructure": superstructure, "rudder": rudder,
            "rudder_pivot_m": [-14.2, 0.0, -0.3], "shape": asdict(shape)}


BUILDERS = {"cargo": cargo, "patrol": patrol}


def main() -> None:
    info = {}
    for name, build in BUILDERS.items():
        parts = build()
        for part in ("hull", "superstructure", "rudder"):
            parts[part].export(ASSETS / f"{name}_{part}.glb", include_normals=True)
        info[name] = {"rudder_pivot_m": parts["rudder_pivot_m"], "shape": parts["shape"]}
        print(f"{name}: wrote {name}_hull.glb, {name}_superstructure.glb, {name}_rudder.glb")
    (ASSETS / "meshes.json").write_text(json.dumps(info, indent=2) + "\n")


if __name__ == "__main__":
    main()
