"""In headless Chromium: the 3D view keeps the ship framed after the runs that used to lose it.

After the stability journey's limit cycle (k_p past the critical gain, gear limits on), a long
run at warp 200, Identify at warp 200, and a scenario and a vessel switch, the ship's position
projected through the camera the browser reports (``client.camera``: position, look-at, up,
vertical field of view, canvas aspect) is inside the 3D view, its length spans 0.25 … 2 view
widths at its distance (an orientation-free measure of its apparent size: 1.0 in the default
view of the narrow canvas at 1280×720), and the camera is outside the hull's bounding box.

The ship stays at the scene's origin and the world moves under it, so this framing is
structural: the tests also read the poses Chromium holds for ``/vessel`` (the origin) and
``/world`` (−the simulated position) after the long run and the switches.

Truths: the simulated position and heading the session holds (history), the bounding box of the
vessel's own meshes (read with trimesh), and a pinhole projection written out here.
"""

from __future__ import annotations

import io

import numpy as np
import pytest

from support import wait_scene_drawn
from workbench.bench.browser import open_tab, results_rows, type_value, wait_for
from workbench.experiments.responses import critical_gain
from workbench.ship.gear import gear_params
from workbench.ship.vessels import CARGO

pytestmark = pytest.mark.browser

#: The ship's length over the view's width at its distance, least and most.
APPARENT_LENGTH = (0.25, 2.0)
#: The ship's centre stays within this share of the half-width and half-height from the view's centre.
VIEW_MARGIN = 0.9


def hull_box(mesh: str) -> tuple[np.ndarray, np.ndarray]:
    """Corners (lo, hi) of the hull and superstructure in the vessel frame (bow +x, up +z), m."""
    import trimesh

    from workbench.app.views.scene import load_meshes

    parts, _ = load_meshes(mesh)
    bounds = [trimesh.load(io.BytesIO(parts[p]), file_type="glb").bounds for p in ("hull", "superstructure")]
    return np.min([b[0] for b in bounds], axis=0), np.max([b[1] for b in bounds], axis=0)


def project(camera, point) -> tuple[float, float, float]:
    """(x, y, depth): ``point`` in the camera's normalised view (±1 at the edges), depth in m."""
    position = np.asarray(camera.position, dtype=float)
    forward = np.asarray(camera.look_at, dtype=float) - position
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, np.asarray(camera.up_direction, dtype=float))
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    d = np.asarray(point, dtype=float) - position
    depth = float(d @ forward)
    half_height = np.tan(camera.fov / 2) * depth
    aspect = camera.image_width / camera.image_height
    return float(d @ right) / (half_height * aspect), float(d @ up) / half_height, depth


def settled(session) -> bool:
    """The browser reports looking at the fixed point by the ship (at the origin) for this ship."""
    from workbench.app.views.scene import camera_target

    length = session.vessel.look.length_m
    aim = camera_target(length)
    return np.linalg.norm(np.asarray(session.client.camera.look_at) - aim) < 0.03 * length


def assert_ship_at_origin(page, session, when: str) -> None:
    """The page draws the ship at the origin and the world at −the simulated position (paused:
    the last scene update drew the newest sample; float32 transport, 1 cm)."""
    vessel, world = wait_scene_drawn(page, session)
    np.testing.assert_allclose(vessel, (0.0, 0.0, 0.0), atol=1e-9, err_msg=when)
    np.testing.assert_allclose(world[:2], -np.array([session.live.history.last("east"),
                                                     session.live.history.last("north")]), atol=1e-2, err_msg=when)


def framing(session) -> dict:
    """Where the paused ship is in the browser's view: centre (x, y), apparent length, camera in hull."""
    session.pause()
    wait_for(lambda: not session.running, 10)
    wait_for(lambda: settled(session), 15)
    camera = session.client.camera
    look = session.vessel.look
    history = session.live.history
    ship = np.zeros(3)  # where the scene draws it, whatever its position on the earth
    psi = history.last("psi") if len(history) else 0.0
    x, y, depth = project(camera, ship)
    half_width = np.tan(camera.fov / 2) * depth * camera.image_width / camera.image_height
    # The camera in the vessel frame: bow along (sin ψ, cos ψ) east-north, as the scene yaws it.
    bow, port = np.array([np.sin(psi), np.cos(psi)]), np.array([-np.cos(psi), np.sin(psi)])
    offset = np.asarray(camera.position, dtype=float) - ship
    local = np.array([offset[:2] @ bow, offset[:2] @ port, offset[2]])
    lo, hi = hull_box(look.mesh)
    return {"x": x, "y": y, "depth": depth, "length_share": look.length_m / (2 * half_width),
            "in_hull": bool(np.all(local >= lo) and np.all(local <= hi)), "local": local}


def assert_framed(session, when: str) -> dict:
    f = framing(session)
    assert f["depth"] > 0 and abs(f["x"]) < VIEW_MARGIN and abs(f["y"]) < VIEW_MARGIN, (when, f)
    assert APPARENT_LENGTH[0] <= f["length_share"] <= APPARENT_LENGTH[1], (when, f)
    assert not f["in_hull"], (when, f)
    return f


def resume(page, session) -> None:
    if not session.running:
        open_tab(page, "Run")
        page.get_by_role("button", name="Run", exact=True).click()
        wait_for(lambda: session.running, 10)


def advance_by(session, seconds: float, timeout_s: float = 60.0) -> None:
    t = session.live.sim.t
    wait_for(lambda: session.live.sim.t > t + seconds, timeout_s)


def test_the_ship_stays_framed_through_a_limit_cycle_a_long_run_and_identify(page_720):
    page, session = page_720
    assert_framed(session, "page load")
    # The lecturer's journey: k_p past the critical gain with the gear's limits on, a limit cycle.
    resume(page, session)
    k_crit = critical_gain(gear_params(CARGO, session.settings.limits()))
    open_tab(page, "Vessel")
    type_value(page, session.controls.vessel["k_p"], round(1.5 * k_crit, 2))
    page.get_by_text("Unstable closed loop").first.wait_for(timeout=15000)
    session.configure(warp=200.0)
    advance_by(session, 1000.0)
    assert_framed(session, "limit cycle")
    # A long run at warp 200 with the preset's gain: with the limit cycle's 1000 s, 2000 s at 7.7 m/s,
    # some 15 km (about 95 lengths) from the origin. The ship stays at the scene's origin and the
    # world moves, so a longer run (it was 8000 s in all) only adds wall time.
    type_value(page, session.controls.vessel["k_p"], CARGO.k_p)
    resume(page, session)
    advance_by(session, 1000.0)
    assert_framed(session, "long run at warp 200")
    assert_ship_at_origin(page, session, "long run at warp 200")
    # Identify while the ship sails on at warp 200.
    resume(page, session)
    open_tab(page, "Identify")
    page.get_by_role("button", name="Identify", exact=True).click()
    open_tab(page, "Validation")
    results_rows(page, 120.0)
    assert_framed(session, "identify at warp 200")


def test_the_ship_stays_framed_after_a_scenario_and_a_vessel_switch(page_720):
    page, session = page_720
    session.configure(warp=200.0)
    advance_by(session, 500.0)  # far from the origin the next ship starts at: ~3.9 km, ~24 lengths
    session.controls.scenario.value = "observer lag vs noise"  # the dropdown, set as the page would
    open_tab(page, "Run")
    page.get_by_role("button", name="Set up / reset to scenario").click()
    wait_for(lambda: session.vessel.key == "patrol", 15)
    advance_by(session, 20.0)
    patrol = assert_framed(session, "scenario switch to the patrol boat")
    assert_ship_at_origin(page, session, "scenario switch to the patrol boat")
    resume(page, session)
    session.configure(warp=200.0)
    advance_by(session, 300.0)
    session.controls.preset.value = "cargo"  # the vessel dropdown, set as the page would
    wait_for(lambda: session.vessel.key == "cargo", 15)
    resume(page, session)
    advance_by(session, 200.0)
    cargo = assert_framed(session, "vessel switch to the cargo ship")
    assert_ship_at_origin(page, session, "vessel switch to the cargo ship")
    # Each ship is framed for its own size, not the other's: the same share of the view.
    assert cargo["length_share"] == pytest.approx(patrol["length_share"], rel=0.5), (patrol, cargo)


def test_zooming_with_the_wheel_neither_enters_the_hull_nor_loses_the_ship(page_720):
    """The browser's own orbit controls are bounded: a user who scrolls all the way in or out
    (nothing on the server re-frames the view) still sees the ship framed."""
    page, session = page_720
    session.pause()
    wait_for(lambda: settled(session), 15)
    camera = session.client.camera
    box = page.locator("canvas").first.bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)

    def distance() -> float:
        return float(np.linalg.norm(np.asarray(camera.position) - np.asarray(camera.look_at)))

    for direction, when in ((-1, "scrolled all the way in"), (1, "scrolled all the way out")):
        before = distance()
        for _ in range(60):
            page.mouse.wheel(0, direction * 400)
        wait_for(lambda: abs(distance() - before) > 0.2 * before, 15)  # the wheel did dolly
        last = [distance()]

        def still() -> bool:  # two reports a moment apart agree: the dolly has ended
            now, last[0] = last[0], distance()
            return abs(now - last[0]) < 1e-6 * before

        wait_for(still, 15, interval_s=0.5)
        assert_framed(session, when)


@pytest.mark.parametrize("size", ((800, 500), (1920, 1080)), ids=("800x500", "1920x1080"))
def test_the_ship_stays_framed_in_the_narrowest_and_the_widest_layout(page_720, size):
    """At 800×500 the 3D view is a strip about 120 px wide: the default view backs off so the
    ship still fits; at 1920×1080 it is wide and the ship keeps its size."""
    from workbench.app.views.layout import layout_for

    page, session = page_720
    page.set_viewport_size({"width": size[0], "height": size[1]})
    wait_for(lambda: session.page.layout.layout == layout_for(*size), 20)
    session.configure(warp=200.0)
    # 750 s at warp 200 (was 1500 s): the ship sails ~5.8 km, some 36 lengths, from where it started.
    advance_by(session, 750.0)
    assert_framed(session, f"warp 200 at {size[0]}×{size[1]}")
    page.set_viewport_size({"width": 1280, "height": 720})
