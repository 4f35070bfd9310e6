"""The vessel meshes in assets/ and their generator.

Truths: the hull parameters the generator states (length, beam), closed
surfaces, and that the two ships differ.
"""

from __future__ import annotations

import json
import runpy
from pathlib import Path

import pytest
import trimesh

ASSETS = Path(__file__).resolve().parents[1] / "assets"


def test_generator_builds_closed_hulls_of_the_stated_size():
    builders = runpy.run_path(str(ASSETS / "make_meshes.py"))["BUILDERS"]
    sizes = {}
    for name, build in builders.items():
        parts = build()
        hull = parts["hull"].to_geometry()
        shape = parts["shape"]
        assert hull.is_watertight and hull.is_winding_consistent and hull.volume > 0  # closed, outward
        (x0, y0, _), (x1, y1, _) = hull.bounds
        assert x1 - x0 == pytest.approx(shape["length_m"])
        assert y1 - y0 == pytest.approx(shape["beam_m"], rel=0.01)
        rudder = parts["rudder"].to_geometry()
        assert rudder.bounds[1][0] <= 0.5 * shape["beam_m"]  # the blade trails aft of its stock
        sizes[name] = x1 - x0
    assert sizes["cargo"] > 4 * sizes["patrol"]


def test_assets_exist_for_every_part():
    info = json.loads((ASSETS / "meshes.json").read_text())
    for vessel in ("cargo", "patrol"):
        assert len(info[vessel]["rudder_pivot_m"]) == 3
        for part in ("hull", "superstructure", "rudder"):
            scene = trimesh.load(ASSETS / f"{vessel}_{part}.glb")
            assert len(scene.geometry) >= 1



def test_meshes_ship_as_package_data_and_every_package_is_listed():
    """A non-editable ``pip install .`` must carry the meshes (package workbench.assets = assets/)
    and every subpackage of workbench (the package list is explicit, not found)."""
    import tomllib

    root = ASSETS.parent
    tool = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert tool["package-dir"]["workbench.assets"] == "assets"
    assert {"*.glb", "meshes.json"} <= set(tool["package-data"]["workbench.assets"])
    found = {".".join(p.parent.relative_to(root).parts) for p in (root / "workbench").rglob("__init__.py")}
    assert found | {"workbench.assets"} == set(tool["packages"])
    assert (ASSETS / "__init__.py").exists()


def test_scene_reads_the_asset_files():
    from workbench.app.views.scene import load_meshes

    parts, pivot = load_meshes("cargo")
    assert parts["hull"] == (ASSETS / "cargo_hull.glb").read_bytes()
    assert list(pivot) == json.loads((ASSETS / "meshes.json").read_text())["cargo"]["rudder_pivot_m"]
