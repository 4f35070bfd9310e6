"""The three user journeys in headless Chromium at 1280×720, with a screenshot of each.

(1) A student raises k_p past the stability limit: the Loop tab's pole–zero
map shows a pole in the right half-plane, the modes table says unstable and
the warning appears; (2) a user tunes ω0 under σψ = 0.1°: the per-state RMS
readouts change with ω0 and the RMS ψ'' error is smaller at an interior ω0
than at both ends; the ω0 control and the estimation charts are on screen
together; the ω0 tuning curve's minimum for ψ'' is interior and "use the best ω0" sets it; (3) Identify under noise (the default scenario): K and T1 within
their 95 % intervals of the truth, the heading overlay drawn, and the
heading fit within a few points of the noise floor.

Truths: the critical gain from :func:`workbench.experiments.responses.critical_gain`,
the simulated states the session holds, the parameters the data were
simulated with, and the noise floor computed from the sensor setting.
Screenshots go to the ``shots`` folder (conftest: temporary unless ``WORKBENCH_SCREENSHOTS`` names one).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from support import wait_scene_drawn
from workbench.bench.browser import chart_data, open_tab, results_rows, type_value, uuid_of, wait_for
from workbench.experiments.responses import critical_gain
from workbench.ship.gear import gear_params
from workbench.ship.vessels import CARGO

pytestmark = pytest.mark.browser

from conftest import VIEWPORT


def _in_viewport(box) -> bool:
    return (box is not None and box["x"] >= 0 and box["y"] >= 0
            and box["x"] + box["width"] <= VIEWPORT["width"] and box["y"] + box["height"] <= VIEWPORT["height"])


def _chart_box(page, chart):
    """The on-screen box of a uPlot chart (its root element, through viser's test hook)."""
    return page.evaluate(
        "(u) => { const p = window.__viserTestpoints.uplots[u]; if (!p || !p.chart) return null;"
        " const r = p.chart.root.getBoundingClientRect();"
        " return {x: r.x, y: r.y, width: r.width, height: r.height}; }", chart.uuid) if chart.uuid else None


def test_journey_1_gain_past_the_stability_limit(page_720, shots):
    page, session = page_720
    open_tab(page, "Loop")
    page.locator("svg.pole-zero-map").wait_for(timeout=15000)
    assert page.locator("svg.pole-zero-map .pole-unstable").count() == 0
    k_crit = critical_gain(gear_params(CARGO, session.settings.limits()))  # the loop the page simulates
    open_tab(page, "Vessel")
    type_value(page, session.controls.vessel["k_p"], round(1.2 * k_crit, 2))
    page.get_by_text("Unstable closed loop").first.wait_for(timeout=15000)
    page.locator("svg.pole-zero-map .pole-unstable").first.wait_for(timeout=15000)
    assert "**unstable**" in session.page.loop_view.modes.content
    assert f"k_p = {k_crit:.3g}" in session.page.loop_view.modes.content
    page.screenshot(path=str(shots / "journey-1-stability-limit.png"))
    type_value(page, session.controls.vessel["k_p"], CARGO.k_p)
    wait_for(lambda: session.held is None, 15)
    wait_for(lambda: page.locator("svg.pole-zero-map .pole-unstable").count() == 0, 15)


def _readout_for(page, session, log10_omega0: float) -> dict:
    """Set ω0 by its log10 box as a user would; the RMS readouts once the page shows them."""
    type_value(page, session.controls.omega0, log10_omega0)
    lag = f"{4 / 10 ** log10_omega0:.3g} s"
    wait_for(lambda: f"4/ω0 = {lag}" in session.page.observer.readout.content, 15)
    page.get_by_text(f"4/ω0 = {lag}").first.wait_for(timeout=15000)  # what the page shows
    t = session.live.sim.t
    wait_for(lambda: session.live.sim.t > t + 1.0, 15)  # at least one push after the re-run
    return dict(session.page.observer.rms)


def test_journey_2_omega0_trades_lag_against_noise(page_720, shots):
    page, session = page_720
    session.controls.scenario.value = "observer lag vs noise"  # the dropdown, set as the page would
    open_tab(page, "Run")
    page.get_by_role("button", name="Set up / reset to scenario").click()
    wait_for(lambda: session.vessel.key == "patrol" and session.settings.heading_noise_deg == pytest.approx(0.1), 15)
    type_value(page, session.controls.warp, 20)
    wait_for(lambda: session.live.sim.t > 70.0, 60)  # a full 60 s window of patrol-boat data
    open_tab(page, "Observer")
    open_tab(page, "Estimates")
    rms = {w: _readout_for(page, session, w) for w in (-1.0, 0.25, 1.5)}
    assert rms[-1.0] != rms[0.25]  # moving ω0 changes every per-state readout
    assert all(rms[-1.0][s] != rms[0.25][s] for s in ("psi", "r", "r_dot", "r_ddot"))
    middle = rms[0.25]["r_dot"]
    assert middle < rms[-1.0]["r_dot"] and middle < rms[1.5]["r_dot"], rms  # interior minimum of ψ'' error
    # At 1280×720 the ω0 control and the estimation charts are on screen together.
    slider = page.locator(f"[id='{uuid_of(session.controls.omega0)}']").first.bounding_box()
    assert _in_viewport(slider), slider
    for state in ("r", "r_dot"):
        assert _in_viewport(_chart_box(page, session.page.observer.charts[state])), state
    _readout_for(page, session, 0.25)  # leave it at the best of the three, as the user would
    # The tuning curve: one click sweeps ω0 over the window; ψ'' has an interior best ω0.
    open_tab(page, "Observer")
    page.get_by_role("button", name="Sweep ω0 over the plotted window").click()
    page.get_by_text("ω0 tuning curve").first.wait_for(timeout=30000)
    sweep = session.page.tuning.sweep
    assert sweep.interior("r_dot"), sweep.rms[:, 2]
    curve = session.page.tuning.chart
    wait_for(lambda: chart_data(page, curve.uuid) is not None, 15)
    plotted = np.array(chart_data(page, curve.uuid)[3])  # ψ'' (% of its RMS), as the browser draws it
    assert 0 < int(np.argmin(plotted)) < len(plotted) - 1
    best, _ = sweep.best("r_dot")
    page.get_by_role("button", name="Use the best ω0 for ψ''").click()
    wait_for(lambda: session.settings.omega0 == pytest.approx(best, rel=0.012), 15)
    page.get_by_text("ω0 tuning curve").first.scroll_into_view_if_needed()
    page.screenshot(path=str(shots / "journey-2-observer-tuning.png"))


def test_journey_3_identify_under_noise(page_720, shots):
    page, session = page_720
    assert session.settings.heading_noise_deg > 0  # the default scenario is noisy
    assert session.settings.method == "output-error"  # the second-order fit with intervals it teaches
    # Ten minutes recorded from rest with the sensor's noise from its first seed, not however
    # long the page took to load: the 95 % intervals of one fixed realisation are checked, so
    # the outcome does not depend on the machine's timing (a random one misses ~1 in 7 times).
    session.pause()
    with session.lock:
        session.live.set_sensors(session.settings)
        session.live.reset()
        for _ in range(30):
            session.live.advance(1000)
    open_tab(page, "Identify")
    page.get_by_role("button", name="Identify", exact=True).click()
    open_tab(page, "Validation")
    rows = results_rows(page, 120.0)
    for label, name in (("K (1/s)", "K"), ("T1 (s)", "T1"), ("T (s)", "T")):
        lo, hi = (float(v) for v in re.findall(r"[-+]?\d[\d.e+-]*", rows[label][3])[:2])
        truth = CARGO.T_first_order if name == "T" else getattr(CARGO, name)
        assert lo <= truth <= hi, rows[label]
    text = session.page.validation.table.content
    fit, floor = (float(v) for v in re.findall(r"\*\*(-?[\d.]+) %\*\*", text)[:2])
    # The free run from the measured initial state on held-out data: a few points below the
    # white-noise floor (measured 87.7–90.1 % against 95.0–95.2 % on recordings like this one).
    assert -1.0 < floor - fit < 8.0, text
    chart = session.page.validation.charts["heading"]
    wait_for(lambda: chart_data(page, chart.uuid) is not None, 15)
    x, measured, predicted = (np.array(a) for a in chart_data(page, chart.uuid))
    assert len(x) > 100 and np.std(measured - predicted) < 0.5 * np.std(measured)
    assert session.page.validation.charts["r_ddot"].uuid is None  # no ψ''' comparison under noise
    # the 3D view waits a second after the clicks: the picture shows it at the recording's end
    wait_scene_drawn(page, session)
    page.screenshot(path=str(shots / "journey-3-identify-under-noise.png"))
