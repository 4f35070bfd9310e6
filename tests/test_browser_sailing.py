"""In headless Chromium: the rendered ship sails at the simulated position, and its picture.

The ship stays at the scene's origin and the world (water, track) moves under it: the rendered
positions of ``/vessel`` and ``/world`` are read through viser's test hook
(``__viserMutable.nodeRefFromName``). Truth: the session's own simulated
position (history ``east``/``north``): the ship at the origin, the world at −that position. The screenshot of the sailing ship
with its track, ``ship-sails.png``, goes to the ``shots`` folder (conftest).
"""

from __future__ import annotations

import numpy as np
import pytest

from workbench.bench.browser import wait_for

from support import hide_notices

pytestmark = pytest.mark.browser



def node_position(page, name: str):
    """The rendered position (x, y, z) of scene node ``name``, or None."""
    return page.evaluate(
        "(n) => { const o = window.__viserMutable.nodeRefFromName[n];"
        " return o ? [o.position.x, o.position.y, o.position.z] : null; }", name)


def test_the_rendered_ship_sails_at_the_simulated_position(page_720, shots):
    page, session = page_720
    session.configure(warp=100.0)
    wait_for(lambda: len(session.live.history) > 0 and np.hypot(session.live.history.last("east"),
                                                            session.live.history.last("north")) > 200.0, 30)
    page.get_by_role("button", name="Pause").click()
    wait_for(lambda: not session.running, 10)
    east, north = session.live.history.last("east"), session.live.history.last("north")

    def rendered_at_truth():  # the ship sits at (east, north) on the water that moved under it
        xyz = node_position(page, "/world")
        return xyz is not None and np.hypot(xyz[0] + east, xyz[1] + north) < 1e-2

    wait_for(rendered_at_truth, 10)
    np.testing.assert_allclose(node_position(page, "/vessel"), (0.0, 0.0, 0.0), atol=1e-9)
    before = np.array(node_position(page, "/world")[:2])
    page.get_by_role("button", name="Run", exact=True).click()
    wait_for(lambda: np.hypot(*(np.array(node_position(page, "/world")[:2]) - before)) > 50.0, 20)
    # The ship stayed where the camera looks: at the origin, the target a tenth of a length off it.
    np.testing.assert_allclose(node_position(page, "/vessel"), (0.0, 0.0, 0.0), atol=1e-9)
    target = np.asarray(session.client.camera.look_at)[:2]
    assert np.hypot(*target) < 0.2 * session.vessel.look.length_m
    here = np.array([session.live.history.last("east"), session.live.history.last("north")])
    # Let the track grow for the picture: a few hundred metres more of it.
    wait_for(lambda: np.hypot(session.live.history.last("east") - here[0],
                              session.live.history.last("north") - here[1]) > 300.0, 20)
    hide_notices(page)  # the software-WebGL notice covers the view
    page.screenshot(path=str(shots / "ship-sails.png"))
