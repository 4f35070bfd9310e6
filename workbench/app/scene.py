"""The 3D view of one session: the vessel on the water, its trail, the set-point and north.

Frames: world x points east, y north, z up, metres. Compass heading ψ is
measured clockwise from north, so the bow points along (sin ψ, cos ψ); the
meshes are built bow-along-+x, hence the vessel's yaw about z is
``π/2 − ψ``. The view is vessel-centred (the camera follows by
construction): ``/vessel`` stays at the origin, and the water grid and the
trail slide past it as the ship moves along its track at a nominal speed.

The meshes are package data (``workbench.assets``, the top-level ``assets/``
folder, built by ``assets/make_meshes.py``), so an installed workbench
finds them without its checkout; in a checkout whose files are missing they
are generated on the fly by that same script.
"""

from __future__ import annotations

import json
import runpy
from importlib import resources
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import viser
import viser.transforms as tf

ASSETS = Path(__file__).resolve().parents[2] / "assets"
PARTS = ("hull", "superstructure", "rudder")
#: The rudder blade is drawn this many times life size (a real one is a speck at ship scale).
RUDDER_SCALE = 2.5


@dataclass(frozen=True)
class VesselLook:
    """How a preset is drawn: which meshes, the nominal speed, the view scale."""

    mesh: str
    speed_m_s: float
    length_m: float


#: The mariner is a large cargo ship, so it borrows the cargo meshes.
LOOKS = {
    "cargo": VesselLook("cargo", speed_m_s=7.7, length_m=150.0),  # 15 kn
    "mariner": VesselLook("cargo", speed_m_s=7.7, length_m=150.0),
    "patrol": VesselLook("patrol", speed_m_s=12.9, length_m=30.0),  # 25 kn
}


def look_for(vessel_name: str) -> VesselLook:
    """The drawing settings of a preset; custom sets are drawn by size of their T1."""
    return LOOKS.get(vessel_name, LOOKS["cargo"])


def _asset_files():
    """The meshes' folder: the installed package ``workbench.assets``, else the checkout's ``assets/``."""
    try:
        files = resources.files("workbench.assets")
        if files.joinpath("meshes.json").is_file():
            return files
    except (ModuleNotFoundError, TypeError):
        pass
    return ASSETS


@lru_cache(maxsize=4)
def load_meshes(mesh: str) -> tuple[dict, np.ndarray]:
    """(part name → glTF bytes, rudder stock position in the vessel frame) for ``mesh``."""
    files = _asset_files()
    if files is ASSETS and (not all((ASSETS / f"{mesh}_{p}.glb").exists() for p in PARTS)
                            or not (ASSETS / "meshes.json").exists()):
        runpy.run_path(str(ASSETS / "make_meshes.py"), run_name="__main__")
    parts = {p: files.joinpath(f"{mesh}_{p}.glb").read_bytes() for p in PARTS}
    pivot = np.array(json.loads(files.joinpath("meshes.json").read_text())[mesh]["rudder_pivot_m"], dtype=float)
    return parts, pivot


def heading_to_wxyz(psi_rad: float) -> np.ndarray:
    """Quaternion (w, x, y, z) that points the bow (+x) along compass heading ψ."""
    return tf.SO3.from_z_radians(np.pi / 2 - psi_rad).wxyz


class Track:
    """Dead-reckoned position (east, north) at a nominal speed, and a decimated trail."""

    def __init__(self, speed_m_s: float, trail_points: int = 400, trail_spacing_s: float = 2.0):
        self.speed = speed_m_s
        self.position = np.zeros(2)
        self._trail: list[np.ndarray] = [self.position.copy()]
        self._trail_points = trail_points
        self._spacing = trail_spacing_s
        self._samples = 0

    def advance(self, psi: np.ndarray, dt: float) -> None:
        """Move along the headings ``psi`` (rad), one sample every ``dt`` seconds."""
        if len(psi) == 0:
            return
        step = self.speed * dt * np.column_stack([np.sin(psi), np.cos(psi)])
        path = self.position + np.cumsum(step, axis=0)
        every = max(1, int(round(self._spacing / dt)))
        index = np.arange(self._samples + 1, self._samples + len(psi) + 1)
        self._trail.extend(path[index % every == 0])
        del self._trail[:-self._trail_points]
        self._samples += len(psi)
        self.position = path[-1]

    def trail_relative(self) -> np.ndarray:
        """Trail points relative to the current position, shape (n, 2)."""
        return np.array(self._trail + [self.position]) - self.position


class VesselScene:
    """Scene nodes of one client: ``/vessel`` (hull, superstructure, rudder), water, trail, markers."""

    def __init__(self, scene: viser.SceneApi, vessel_name: str):
        self.scene = scene
        scene.configure_environment_map(hdri=None)  # software WebGL stalls on the default HDRI
        scene.configure_default_lights(enabled=True, cast_shadow=False)
        scene.set_up_direction("+z")
        # Without an environment map the default lights leave dark paint nearly black.
        scene.add_light_ambient("/lights/ambient", intensity=0.7)
        scene.add_light_hemisphere("/lights/sky", sky_color=(200, 220, 255), ground_color=(60, 70, 90), intensity=1.0)
        self.vessel = scene.add_frame("/vessel", show_axes=False)
        self.rudder = None
        self.look = None
        self._mesh_nodes = []
        self.set_vessel(vessel_name)

    def set_vessel(self, vessel_name: str) -> None:
        """(Re)build the vessel meshes, water and markers for a preset's size."""
        look = look_for(vessel_name)
        if self.look == look:
            return
        self.look = look
        for node in reversed(self._mesh_nodes):  # children before parents
            node.remove()
        parts, pivot = load_meshes(look.mesh)
        self._mesh_nodes = [
            self.scene.add_glb("/vessel/hull", parts["hull"]),
            self.scene.add_glb("/vessel/superstructure", parts["superstructure"]),
        ]
        size = look.length_m
        rudder_frame = self.scene.add_frame("/vessel/rudder", show_axes=False, position=pivot)
        # The blade drawn RUDDER_SCALE× life size, and a pointer along it a fifth of the ship long,
        # so a few degrees of rudder are visible at the whole-ship zoom; the label gives the value.
        pointer = np.array([[[0.0, 0.0, 1.0], [-0.2 * size, 0.0, 1.0]]], dtype=np.float32)
        self._mesh_nodes += [rudder_frame,
                             self.scene.add_glb("/vessel/rudder/blade", parts["rudder"], scale=RUDDER_SCALE),
                             self.scene.add_line_segments("/vessel/rudder/pointer", pointer, colors=(230, 120, 20),
                                                          thickness=4.0, thickness_units="screen")]
        self.rudder_label = self.scene.add_label("/vessel/rudder_label", "δ +0.0°",
                                                 position=(pivot[0] - 0.25 * size, 0.0, 0.1 * size))
        self._mesh_nodes.append(self.rudder_label)
        self.rudder = rudder_frame
        # Water: grid lines only, shifted by the position modulo one cell so the grid looks
        # endless. A shaded plane (or viser's grid shader) costs a full-screen fragment pass
        # per frame, which halves the frame rate under software WebGL.
        self.grid_section = size / 2
        k = np.arange(-24, 25) * self.grid_section
        reach = k[-1]
        lines = [[[x, -reach, 0.0], [x, reach, 0.0]] for x in k] + [[[-reach, y, 0.0], [reach, y, 0.0]] for y in k]
        self.water = self.scene.add_line_segments("/water", np.array(lines, dtype=np.float32),
                                                  colors=(120, 170, 215), thickness=1.0, thickness_units="screen")
        radius = 0.9 * size
        ring = np.linspace(0, 2 * np.pi, 73)
        circle = np.column_stack([radius * np.sin(ring), radius * np.cos(ring), np.full_like(ring, 0.3)])
        self.scene.add_line_segments("/compass/ring", np.stack([circle[:-1], circle[1:]], axis=1),
                                     colors=(170, 170, 185), thickness=1.5,
                                     thickness_units="screen")
        self.scene.add_line_segments("/compass/north", np.array([[[0, 1.25 * radius, 0.3], [0, 1.45 * radius, 0.3]]]),
                                     colors=(220, 40, 40), thickness=4.0,
                                     thickness_units="screen")
        self.scene.add_label("/compass/N", "N (0°)", position=(0.0, 1.5 * radius, 0.3))
        self.scene.add_label("/compass/E", "E (90°)", position=(1.1 * radius, 0.0, 0.3))
        self.setpoint = self.scene.add_frame("/setpoint", show_axes=False)
        self.scene.add_line_segments("/setpoint/line", np.array([[[0.6 * radius, 0, 0.5], [1.2 * radius, 0, 0.5]]]),
                                     colors=(40, 200, 90), thickness=4.0,
                                     thickness_units="screen")
        self.scene.add_icosphere("/setpoint/tip", radius=0.03 * size, color=(40, 200, 90),
                                 position=(1.2 * radius, 0.0, 0.5))
        self.scene.add_label("/setpoint/label", "set-point", position=(1.25 * radius, 0.0, 1.0))
        self.trail = self.scene.add_line_segments("/trail", np.zeros((1, 2, 3)), colors=(90, 90, 110),
                                                  thickness=2.0, thickness_units="screen")

    def update(self, psi: float, delta: float, psi_set: float, track: Track) -> None:
        """Yaw the vessel, deflect the rudder, turn the set-point marker, slide water and trail."""
        self.vessel.wxyz = heading_to_wxyz(psi)
        # Positive δ turns the trailing edge to starboard (−y in the vessel frame).
        self.rudder.wxyz = tf.SO3.from_z_radians(delta).wxyz
        self.rudder_label.text = f"rudder δ {np.rad2deg(delta):+.1f}°"
        if np.isfinite(psi_set):
            self.setpoint.visible = True
            self.setpoint.wxyz = heading_to_wxyz(psi_set)
        else:
            self.setpoint.visible = False
        offset = -np.mod(track.position, self.grid_section)
        self.water.position = (offset[0], offset[1], 0.0)
        trail = track.trail_relative()
        if len(trail) >= 2:
            pts = np.column_stack([trail, np.full(len(trail), 0.2)]).astype(np.float32)
            self.trail.points = np.stack([pts[:-1], pts[1:]], axis=1)


def reset_camera(client: viser.ClientHandle, vessel_name: str) -> None:
    """Look at the vessel from astern and above, north up-screen at heading 0, the ship filling
    the narrow 3D view between the two panels."""
    size = look_for(vessel_name).length_m
    client.camera.up_direction = (0.0, 0.0, 1.0)
    client.camera.position = (0.35 * size, -1.1 * size, 0.6 * size)
    client.camera.look_at = (-0.1 * size, 0.0, 0.0)
