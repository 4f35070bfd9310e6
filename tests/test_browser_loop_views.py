"""The Loop tab's margins, k_d locus and kept step responses in headless Chromium at 1280×720.

Truths, each computed here from the core without the view's code:

* gain and phase margins: python-control's ``margin`` on the loop built
  here as a series of python-control systems (sign(K)·controller, the gear
  1/(T_m·s + 1), the plant r/δ of :func:`workbench.ship.model.rudder_to_yaw_rate`
  and 1/s), for the gear and gains the page simulates; within 1e-6
  relative;
* the critical k_d: bisection on the largest real part of
  :func:`workbench.ship.autopilot.closed_loop_poles` over k_d, to 1e-9
  relative, and the page's value within 1e-6 relative of it;
* a kept step response: :func:`workbench.experiments.responses.closed_loop_step`
  of the setting before the change, on the chart's own time grid (float32
  transport: 1e-5).
"""

from __future__ import annotations

import dataclasses

import control
import numpy as np
import pytest

from workbench.bench.browser import chart_data, open_tab, type_value, wait_for
from workbench.experiments.responses import closed_loop_step, critical_gain
from workbench.ship import autopilot as ap
from workbench.ship.gear import gear_params
from workbench.ship.model import rudder_to_yaw_rate

pytestmark = pytest.mark.browser


def _simulated_loop(session):
    """(plant with the page's gear, autopilot) of the loop the simulator runs."""
    s = session.settings
    return gear_params(session.params, s.limits()), s.autopilot()


def _control_margins(p, autopilot):
    """python-control's margins of controller × gear × plant × 1/s, built from systems."""
    s = control.tf("s")
    controller = p.k_p + (autopilot.k_d * s / (autopilot.T_f * s + 1) if autopilot.has_derivative else 0)
    if autopilot.has_integral:
        controller = controller + autopilot.k_i / s
    loop = np.sign(p.K) * controller * (1 / (p.T_m * s + 1)) * rudder_to_yaw_rate(p) * (1 / s)
    gm, pm, w180, wc = control.margin(loop)
    return 20 * np.log10(gm), pm, w180, wc


def _svg_numbers(page, selector: str, names) -> dict:
    svg = page.locator(selector).first
    svg.wait_for(timeout=15000)
    return {n: float(svg.get_attribute(f"data-{n}")) for n in names}


def _check_margins(page, session):
    p, autopilot = _simulated_loop(session)
    gm_db, pm, w180, wc = _control_margins(p, autopilot)
    wait_for(lambda: session.page.loop_view.margins is not None
             and session.page.loop_view._shown == p and session.page.loop_view._autopilot == autopilot, 15)
    shown = {}

    def page_agrees():
        shown.update(_svg_numbers(page, "svg.loop-bode", ("gm-db", "w180", "pm-deg", "wc")))
        return shown["gm-db"] == pytest.approx(gm_db, rel=1e-6)
    wait_for(page_agrees, 15)
    assert shown["gm-db"] == pytest.approx(gm_db, rel=1e-6)
    assert shown["w180"] == pytest.approx(w180, rel=1e-6)
    assert shown["pm-deg"] == pytest.approx(pm, rel=1e-6)
    assert shown["wc"] == pytest.approx(wc, rel=1e-6)
    # stated in words, as rounded on the page
    page.get_by_text(f"gain margin {gm_db:.3g} dB").first.wait_for(timeout=15000)
    page.get_by_text(f"phase margin {pm:.3g}°").first.wait_for(timeout=15000)


def test_bode_plot_marks_the_margins_python_control_finds(page_720, shots):
    page, session = page_720
    open_tab(page, "Loop")
    _check_margins(page, session)
    page.locator("svg.loop-bode .gain-margin").first.wait_for(state="attached", timeout=15000)
    page.locator("svg.loop-bode .phase-margin").first.wait_for(state="attached", timeout=15000)
    page.locator("svg.loop-bode").first.scroll_into_view_if_needed()
    page.screenshot(path=str(shots / "loop-margins.png"))
    session.configure(controller="pd")
    wait_for(lambda: session.settings.k_d > 0, 15)
    _check_margins(page, session)


def _bisect_kd(p, autopilot, lo: float, hi: float) -> float:
    """k_d in (lo, hi) where the largest real part of the core's closed-loop poles changes sign."""
    worst = lambda k: ap.closed_loop_poles(p, dataclasses.replace(autopilot, k_d=k)).real.max()  # noqa: E731
    sign_lo = worst(lo) < 0
    assert (worst(hi) < 0) != sign_lo, "the bracket holds no crossing"
    while hi - lo > 1e-9 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if (worst(mid) < 0) == sign_lo else (lo, mid)
    return 0.5 * (lo + hi)


def test_k_d_locus_marks_where_the_core_poles_cross(page_720, shots):
    page, session = page_720
    session.configure(controller="pd")
    wait_for(lambda: session.settings.k_d > 0, 15)
    open_tab(page, "Loop")
    svg = "svg.root-locus[data-gain='k_d']"
    p, autopilot = _simulated_loop(session)
    wait_for(lambda: session.page.loop_view._autopilot == autopilot, 15)
    shown = _svg_numbers(page, svg, ("critical", "current"))
    assert shown["current"] == pytest.approx(autopilot.k_d, rel=1e-12)
    # Stable now: raising k_d far enough (T_f's and the gear's lag) loses stability.
    hi = autopilot.k_d
    while ap.is_stable(p, dataclasses.replace(autopilot, k_d=hi)):
        hi *= 2
    truth = _bisect_kd(p, autopilot, autopilot.k_d, hi)
    assert shown["critical"] == pytest.approx(truth, rel=1e-6)
    page.get_by_text(f"k_d = {truth:.3g} s").first.wait_for(timeout=15000)
    page.locator(f"{svg} .locus-critical").first.wait_for(state="attached", timeout=15000)
    page.locator(f"{svg} .locus-current").first.wait_for(state="attached", timeout=15000)
    page.locator(svg).first.scroll_into_view_if_needed()
    page.screenshot(path=str(shots / "loop-kd-locus.png"))
    # Past the P limit of k_p the loop needs enough k_d: the mark moves to that lower limit.
    open_tab(page, "Vessel")
    k_p = round(1.3 * critical_gain(p), 2)
    type_value(page, session.controls.vessel["k_p"], k_p)
    wait_for(lambda: session.page.loop_view._shown is not None and session.page.loop_view._shown.k_p == k_p, 15)
    p2, autopilot2 = _simulated_loop(session)
    open_tab(page, "Loop")
    assert not ap.is_stable(p2, autopilot2)
    enough = autopilot2.k_d
    while not ap.is_stable(p2, dataclasses.replace(autopilot2, k_d=enough)):
        enough *= 1.5
    lower = _bisect_kd(p2, autopilot2, autopilot2.k_d, enough)
    page.get_by_text(f"unstable until the critical k_d = {lower:.3g} s").first.wait_for(timeout=15000)
    wait_for(lambda: float(page.locator(svg).first.get_attribute("data-current")) == autopilot2.k_d
             and abs(float(page.locator(svg).first.get_attribute("data-critical")) / lower - 1) < 1e-6, 15)


def test_a_kept_step_response_stays_on_the_chart_after_a_change(page_720, shots):
    page, session = page_720
    open_tab(page, "Loop")
    view = session.page.loop_view
    p_before, autopilot = _simulated_loop(session)
    wait_for(lambda: view._shown == p_before and view.step.uuid is not None, 15)
    page.get_by_role("button", name="Keep this step response").click()
    wait_for(lambda: len(view.snapshots.kept) == 1, 15)
    open_tab(page, "Vessel")
    type_value(page, session.controls.vessel["k_p"], round(3 * p_before.k_p, 3))
    wait_for(lambda: view._shown is not None and view._shown.k_p == round(3 * p_before.k_p, 3), 15)
    p_after, _ = _simulated_loop(session)
    open_tab(page, "Loop")
    data = {}

    def drawn():
        got = chart_data(page, view.step.uuid)
        if got is None or len(got) != 4:
            return False
        data["x"], data["now"], data["ghost"], data["kept"] = map(np.asarray, got)
        return True
    wait_for(drawn, 15)
    x = data["x"]
    _, before = closed_loop_step(p_before, float(x[-1]), n=x.size, autopilot=autopilot)
    _, after = closed_loop_step(p_after, float(x[-1]), n=x.size, autopilot=autopilot)
    np.testing.assert_allclose(data["kept"], np.clip(before, -5, 5), atol=1e-5)
    np.testing.assert_allclose(data["now"], np.clip(after, -5, 5), atol=1e-5)
    assert np.max(np.abs(data["kept"] - data["now"])) > 0.05  # two different responses
    page.get_by_text(f"kept: cargo, P k_p {p_before.k_p:.3g}").first.wait_for(timeout=15000)
    page.screenshot(path=str(shots / "loop-kept-step.png"))
    # On the next vessel the kept response lies on that vessel's time axis (NaN past its own end).
    session.controls.preset.value = "mariner"  # the dropdown, set as the page would
    wait_for(lambda: view._vessel is not None and view._vessel.key == "mariner", 15)
    open_tab(page, "Loop")
    wait_for(lambda: drawn() and data["x"][-1] != x[-1], 15)
    expected = np.interp(data["x"], x, np.clip(before, -5, 5), left=np.nan, right=np.nan)
    finite = np.isfinite(expected)
    assert finite.sum() > 10
    np.testing.assert_allclose(data["kept"][finite], expected[finite], atol=1e-5)
    assert np.all(np.isnan(data["kept"][~finite]))
    page.get_by_role("button", name="Clear kept curves").click()
    wait_for(lambda: (lambda got: got is not None and len(got) == 3)(chart_data(page, view.step.uuid)), 15)
