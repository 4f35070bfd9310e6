"""The Validation tab after one Identify in headless Chromium: its frequency views, their width, its evidence.

One tab records five minutes of the demo scenario (cargo under sensor noise) at
1280×720 and identifies them in the page, once for the module: the three checks
read the same result, and identifying is most of what each of them cost alone
(a fresh tab, five minutes of data at warp 200, the job). They are ordered so that
each one leaves what the next reads as it found it: the frequency views only read;
the width check resizes the window and puts it back to 1280×720; the evidence check,
last, adds the model-quality and coverage outcomes below the others. Each one opens
the tab it reads, so any one of them also passes alone.

Truths, computed here apart from the page:

* frequency: the core's frequency evidence
  (:func:`workbench.identification.quality.frequency.frequency_evidence`) of the session's
  own result on the same ω grid, and the true ship's response r/δ from
  scipy.signal.freqs on the polynomials of the request's nominal parameters;
* width: the browser's own layout. At each window size the Validation tab's Bode and
  pole–zero views, and the Loop tab's Bode plot and pole–zero map, are rendered at least
  80 % as wide as the chart panel's scroll area that holds them, lie inside it (nothing
  wider than it: no sideways scrolling) and their labels are drawn 9 px tall or more once
  the area is 500 px wide or wider. Before they grew, the pole–zero map was 550 px of the
  864 px area at 1920×1080 (64 %);
* evidence: the coverage check of logs simulated here with ``simulation.run`` from the
  tab's settings and the same noise seeds; the residual correlations of the session's
  result's innovations against the identified log's rudder; each structure's fit % from
  ``identify`` on that log.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from scipy import signal

from conftest import VIEWPORT
from support import hide_notices, identify_in_page
from workbench.app.views.layout import layout_for
from workbench.bench.browser import chart_data, open_tab, open_workbench, type_value, wait_for
from workbench.identification import identify
from workbench.identification.quality import frequency as fq
from workbench.identification.quality.evidence import (STRUCTURE_METHODS, coverage_check, innovations,
                                                       residual_correlation)
from workbench.ship.sensors import SensorModel
from workbench.simulation import run as simulation

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def identified(chromium_context, workbench_server):
    """(page, session, result, request): a 1280×720 tab on the demo scenario after Identify on five minutes."""
    page, session = open_workbench(chromium_context, workbench_server)
    page.set_viewport_size(VIEWPORT)
    result, request = identify_in_page(page, session)
    # What the three read is the identified result and the settings; left running at warp 200 the tab
    # would simulate and stream 10 000 samples a second for nothing, beside the page and the coverage jobs.
    session.pause()
    yield page, session, result, request
    page.close()


# ---------------------------------------------------------------- the Bode and pole–zero views

def _numbers(svg, name: str) -> np.ndarray:
    return np.array(json.loads(svg.get_attribute(f"data-{name}")), dtype=float)


def test_identified_bode_and_poles_are_drawn_with_their_band_beside_the_truth(identified, shots):
    page, session, result, request = identified
    open_tab(page, "Validation")
    assert request.nominal is not None  # the demo's data are simulated: the truth is drawn

    bode = page.locator("svg.identified-bode").first
    bode.wait_for(timeout=30_000)
    omega = _numbers(bode, "omega")
    expected = fq.frequency_evidence(result, omega)
    np.testing.assert_allclose(_numbers(bode, "magnitude"), expected.magnitude, rtol=1e-12)
    np.testing.assert_allclose(_numbers(bode, "phase"), expected.phase_deg, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(_numbers(bode, "magnitude-lo"), expected.magnitude_band[0], rtol=1e-12)
    np.testing.assert_allclose(_numbers(bode, "magnitude-hi"), expected.magnitude_band[1], rtol=1e-12)
    p = request.nominal
    _, h = signal.freqs([p.K * p.T3, p.K], [p.T1 * p.T2, p.T1 + p.T2, p.n1], worN=omega)
    np.testing.assert_allclose(_numbers(bode, "true-magnitude"), np.abs(h), rtol=1e-9)
    assert bode.locator("polygon.band-magnitude").count() == 1 and bode.locator("polyline.true-phase").count() == 1

    pz = page.locator("svg.identified-pole-zero").first
    pz.wait_for(timeout=10_000)
    poles = np.array(json.loads(pz.get_attribute("data-poles")))
    np.testing.assert_allclose(poles[:, 0] + 1j * poles[:, 1], expected.poles, rtol=1e-12)
    lo = np.array(json.loads(pz.get_attribute("data-pole-lo")))
    np.testing.assert_allclose(lo[:, 0], expected.pole_spread[0].real, rtol=1e-12)
    true_poles = np.array(json.loads(pz.get_attribute("data-true-poles")))
    np.testing.assert_allclose(np.sort(true_poles[:, 0]), np.sort(np.roots([p.T1 * p.T2, p.T1 + p.T2, p.n1]).real),
                               rtol=1e-9)
    assert pz.locator("path.identified-pole").count() == expected.poles.size
    assert pz.locator("line.pole-spread").count() == expected.poles.size
    page.get_by_text("Identified poles").first.wait_for(timeout=10_000)
    bode.scroll_into_view_if_needed()
    page.screenshot(path=str(shots / "validation-frequency.png"))
    pz.scroll_into_view_if_needed()
    page.screenshot(path=str(shots / "validation-pole-zero.png"))


# ---------------------------------------------------------------- the SVG views' width

SIZES = ((800, 500), (1280, 720), (1920, 1080))

#: The SVG's rendered box, the chart panel's scroll area holding it (its inner width), the smallest label font (px) and the
#: scroll areas around it that are wider than they show.
_MEASURE = """(sel) => {
  const svg = document.querySelector(sel);
  if (!svg) return null;
  const panel = svg.closest('.mantine-ScrollArea-viewport');
  const r = svg.getBoundingClientRect(), p = panel.getBoundingClientRect(), inner = panel.clientWidth;
  const fonts = Array.from(svg.querySelectorAll('text')).map(t => t.getBoundingClientRect().height).filter(h => h > 0);
  const sideways = [];
  for (let e = svg.parentElement; e && e !== document.body; e = e.parentElement) {
    const o = getComputedStyle(e).overflowX;
    if ((o === 'auto' || o === 'scroll') && e.scrollWidth > e.clientWidth + 1) sideways.push(e.className);
  }
  return {width: r.width, left: r.left, right: r.right, panel: inner, panelLeft: p.left, panelRight: p.right,
          font: fonts.length ? Math.min(...fonts) : 0, sideways};
}"""


def _check(page, selector: str, size):
    box = page.evaluate(_MEASURE, selector)
    assert box is not None, selector
    assert box["width"] >= 0.8 * box["panel"], (selector, size, box)
    assert box["left"] >= box["panelLeft"] - 0.5 and box["right"] <= box["panelRight"] + 0.5, (selector, size, box)
    assert not box["sideways"], (selector, size, box)
    if box["panel"] >= 500:
        assert box["font"] >= 9.0, (selector, size, box)  # text boxes: ~1.2 × the font size
    return box


def test_svg_views_fill_the_chart_panel_at_each_window_size(identified):
    page, session, _, _ = identified
    open_tab(page, "Validation")
    page.locator("svg.identified-bode").first.wait_for(timeout=30_000)
    hide_notices(page)  # the software-WebGL notice covers the tabs
    for width, height in SIZES:
        page.set_viewport_size({"width": width, "height": height})
        expected = layout_for(width, height)
        wait_for(lambda: session.page.layout.layout == expected, 20)
        open_tab(page, "Validation")
        for selector in ("svg.identified-bode", "svg.identified-pole-zero"):
            page.locator(selector).first.wait_for(timeout=10_000)
            wait_for(lambda: (page.evaluate(_MEASURE, selector) or {}).get("panel", 0) > 0.9 * expected.chart_px - 60, 10)
            _check(page, selector, (width, height))
        open_tab(page, "Loop")
        for selector in ("svg.loop-bode", "svg.pole-zero-map"):
            page.locator(selector).first.wait_for(timeout=15_000)
            _check(page, selector, (width, height))
    page.set_viewport_size(VIEWPORT)  # as the module's tab was: the evidence check reads it at this size
    wait_for(lambda: session.page.layout.layout == layout_for(VIEWPORT["width"], VIEWPORT["height"]), 20)


# ---------------------------------------------------------------- model quality and coverage (last: it adds to the tab)

#: Coverage runs of the check (small: each is a simulation and an identification).
RUNS = 2


def _table(page, header: str) -> dict:
    """{first cell: cells} of the Markdown table whose header holds ``header``."""
    table = page.locator("table").filter(has_text=header)
    table.wait_for(timeout=120_000)
    rows = {}
    for row in table.locator("tr").all()[1:]:
        cells = [c.strip() for c in row.inner_text().split("\t")]
        rows[cells[0]] = cells
    return rows


def test_coverage_check_and_model_quality_show_what_the_core_computes(identified, shots):
    page, session, result, request = identified
    open_tab(page, "Validation")
    view = session.evidence.view

    # model quality: correlations and every structure's fit
    page.get_by_role("button", name="Model quality (residuals, every structure)").click()
    structures = _table(page, "validation fit")
    log = request.log
    e = innovations(result)
    o = result.overlay
    u = np.interp(o.t[o.validation_start:], log.t, log.rudder)
    truth = residual_correlation(e, u, max_lag=25, confidence=0.99)
    dt = float(np.median(np.diff(o.t[o.validation_start:])))
    for name, key in (("auto", "auto"), ("cross", "cross")):
        chart = view.charts[name]
        wait_for(lambda: chart.uuid is not None and chart_data(page, chart.uuid) is not None, 30)
        x, r, hi, lo = (np.array(a) for a in chart_data(page, chart.uuid))
        np.testing.assert_allclose(x, truth["lags"] * dt, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(r, truth[key], atol=1e-9)
        assert hi == pytest.approx(np.full(x.size, truth["band"]), rel=1e-9) and np.allclose(lo, -hi)
    text = view.quality_table.content
    assert f"at **{truth['auto_outside']}** of 50 lags" in text
    assert f"at **{truth['cross_outside']}** of 51 lags" in text
    shown_text = page.locator("p").filter(has_text="residual autocorrelation outside it").inner_text()
    assert f"±{truth['band']:.3g}" in shown_text and f"at {truth['auto_outside']} of 50 lags" in shown_text
    for name in ("first-order", "nonlinear", "second-order"):
        row = next(cells for label, cells in structures.items() if label.startswith(name + " ") or label == name)
        fit = (result if result.structure == name else identify(log, STRUCTURE_METHODS[name], request.options))
        assert float(row[1].rstrip(" %")) == pytest.approx(fit.metrics["heading_fit_percent"], abs=0.006), row
    chart = view.charts["structures"]
    x, measured, *runs = (np.array(a) for a in chart_data(page, chart.uuid))
    assert len(runs) == 3 and x[-1] == 0.0
    k = o.validation_start
    idx = np.searchsorted(o.t[k:] - o.t[-1], x)
    np.testing.assert_allclose(measured, np.rad2deg(o.heading_measured[k:][idx]), atol=1e-9)

    # coverage: "repeat N times", against the same check made here from the tab's settings
    type_value(page, view.runs, RUNS)
    wait_for(lambda: int(view.runs.value) == RUNS, 10)
    page.get_by_role("button", name="Repeat N times (coverage check)").click()
    page.get_by_text(re.compile(r"Working: Coverage check, \d of 2 runs")).first.wait_for(timeout=60_000)
    shown = _table(page, "calibrated")
    s = session.settings

    def make_log(seed):
        sensor = SensorModel(s.heading_noise_deg, s.rudder_noise_deg, s.outliers_percent / 100.0, seed=10_000 + seed)
        return simulation.run(request.nominal, session.live.excitation, len(log) * log.dt, log.dt, sensor=sensor,
                              limits=s.limits(), autopilot=s.autopilot(), environment=s.environment(),
                              allow_unstable=True)[1]

    params = request.nominal
    expected = coverage_check(make_log, {k: getattr(params, k) for k in ("K", "T1", "T2", "T3")}, RUNS,
                              lambda lg: identify(lg, request.method, request.options))
    for name, count in expected["covered"].items():
        assert shown[name][2] == f"{count} / {RUNS}", shown[name]
        assert shown[name][4].startswith("yes" if expected["calibrated"][name] else "no"), shown[name]
    lo, hi = expected["band"]
    assert f"in {lo}–{hi} of {RUNS} runs" in view.coverage_table.content
    page.get_by_text("Coverage check:").first.scroll_into_view_if_needed()
    page.screenshot(path=str(shots / "validation-evidence.png"))
