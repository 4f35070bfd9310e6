"""The 3D view's compass and set-point labels stay with the ship at warp 200 (a real session, no browser).

The ship stays at the scene's origin (the world moves under it), so the labels sit at their
offsets about the origin and move only when the set-point does. Truth: the ship's position the
server holds for the ``/vessel`` node and the set-point course it draws (the ``/setpoint`` node's
yaw, ψ_set = π/2 − yaw), with the offsets stated here in units of the compass ring's radius
r = 0.9 ship lengths: "N (0°)" at 1.5 r north of the ship, "E (90°)" at
1.1 r east, "set-point course" at 1.2 r along the course, or, within 15° of north, at least 0.5 r
clear of the north label. Exact to 1e-6 m (the positions are float arithmetic of the same numbers).
"""

from __future__ import annotations

import numpy as np
import pytest

from support import run_ticks


def _course(scene) -> float:
    w, _, _, z = scene.setpoint.wxyz
    return float(np.pi / 2 - 2.0 * np.arctan2(z, w))


@pytest.mark.parametrize(("amplitude_deg", "near_north"), [(5.0, True), (40.0, False)])
def test_the_labels_sit_at_the_ships_position_plus_their_offsets_after_a_run_at_warp_200(session, amplitude_deg,
                                                                                          near_north):
    session.configure(excitation="steps", amplitude_deg=amplitude_deg, warp=200)
    run_ticks(session, 40)
    scene = session.page.scene
    length = scene.look.length_m
    r = 0.9 * length
    ship = np.array(scene.vessel.position, dtype=float)
    np.testing.assert_array_equal(ship, (0.0, 0.0, 0.0))  # the ship stays at the origin ...
    assert np.hypot(*scene.position) > 5 * length  # ... and sailed far on the earth
    np.testing.assert_allclose(np.array(scene.world.position)[:2], -scene.position, atol=1e-9)
    labels = {name: np.array(scene.labels[name].position, dtype=float) for name in ("north", "east", "setpoint")}
    np.testing.assert_allclose(labels["north"], ship + [0.0, 1.5 * r, 0.3], atol=1e-6)
    np.testing.assert_allclose(labels["east"], ship + [1.1 * r, 0.0, 0.3], atol=1e-6)
    psi_set = _course(scene)
    off_north = (np.rad2deg(psi_set) + 180.0) % 360.0 - 180.0
    assert (abs(off_north) < 15.0) == near_north  # the steps put the set-point where this case needs it
    along = 1.2 * r * np.array([np.sin(psi_set), np.cos(psi_set), 0.0]) + [0.0, 0.0, 1.0]
    if abs(off_north) >= 15.0:
        np.testing.assert_allclose(labels["setpoint"], ship + along, atol=1e-6)
    else:
        assert np.hypot(*(labels["setpoint"] - labels["north"])[:2]) >= 0.5 * r
        assert np.hypot(*(labels["setpoint"] - ship)[:2]) <= 1.5 * r  # still beside the ship
    assert scene.labels["setpoint"].visible



#: The poses the page holds for scene nodes (viser's own store, what it draws them at), by name.
_POSES = """(names) => names.map((n) => {
  const d = window.__viserMutable.nodePoseData[n];
  return d ? d.position : null;
})"""


@pytest.mark.browser
def test_the_page_holds_the_labels_beside_the_ship_after_a_run_at_warp_200(page_720, shots):
    """The same offsets in the page: the positions Chromium holds for the label nodes after a run at
    warp 200 with the set-point 5° off north, paused (float32 transport: 1e-3 m), beside the ship
    at the origin, the world at −the ship's position."""
    from workbench.bench.browser import type_value, wait_for

    page, session = page_720
    session.configure(excitation="steps", amplitude_deg=5.0)
    type_value(page, session.controls.warp, 200)
    scene = session.page.scene
    length = scene.look.length_m
    wait_for(lambda: np.hypot(*scene.position) > 5 * length, 60)
    page.get_by_role("button", name="Pause").click()
    names = ["/vessel", "/labels/north", "/labels/east", "/labels/setpoint", "/world"]

    def held():
        got = page.evaluate(_POSES, names)
        return None if any(g is None for g in got) else np.array(got, dtype=float)

    def settled():  # paused, and the page holds the world where the server last put it
        poses = held()
        return (not session.running and poses is not None
                and np.allclose(poses[4][:2], -scene.position, atol=1e-2))

    wait_for(settled, 20)
    vessel, north, east, setpoint, world = held()
    np.testing.assert_allclose(vessel, (0.0, 0.0, 0.0), atol=1e-9)
    assert np.hypot(*world[:2]) > 5 * length
    r = 0.9 * length
    np.testing.assert_allclose(north, vessel + [0.0, 1.5 * r, 0.3], atol=1e-3)
    np.testing.assert_allclose(east, vessel + [1.1 * r, 0.0, 0.3], atol=1e-3)
    assert np.hypot(*(setpoint - north)[:2]) >= 0.5 * r and np.hypot(*(setpoint - vessel)[:2]) <= 1.5 * r
    page.screenshot(path=str(shots / "scene-labels-near-north.png"))
