"""The KVLCC2 picked in headless Chromium: a user chooses it in the Vessel tab's preset dropdown and the
page sails its 3-DOF MMG hull, with the hull's own linear loop in the poles text. Truths: the MMG
hull's linearisation (:func:`workbench.ship.linearised.linearise`) closed with the P autopilot."""

from __future__ import annotations

import pytest

from workbench.bench.browser import open_tab, uuid_of, wait_for
from workbench.ship import autopilot as ap
from workbench.ship.hulls import MMGHull
from workbench.ship.model import format_poles

pytestmark = pytest.mark.browser


def test_the_kvlcc2_from_the_dropdown_sails_its_hull(page_720):
    page, session = page_720
    open_tab(page, "Vessel")
    box = page.locator(f"[id='{uuid_of(session.controls.preset)}']").first
    box.scroll_into_view_if_needed()
    box.click()
    page.get_by_role("option", name="kvlcc2").click()
    wait_for(lambda: session.vessel.key == "kvlcc2" and isinstance(getattr(session.live.sim, "hull", None), MMGHull), 20)
    with session.lock:
        plant = session.live.plant
    assert plant.name.startswith("KVLCC2") and plant.n1 == -1.0
    poles = format_poles(ap.closed_loop_poles(plant, session.settings.autopilot()))
    page.get_by_text(poles.split(",")[0]).first.wait_for(timeout=20000)  # the Vessel tab's poles line
    t0 = session.live.sim.t
    wait_for(lambda: session.live.sim.t > t0 + 10.0, 20)  # and the hull sails on
    assert session.live.sim.diverged is None
