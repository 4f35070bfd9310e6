"""The Validation tab's evidence in headless Chromium: Identify, then "repeat N times" and model quality.

The tab starts on the demo scenario (cargo under sensor noise). Truths are
the core's own evidence functions on the same data, computed here apart from
the page: the coverage check of logs simulated here with ``simulation.run``
from the tab's settings and the same noise seeds; the residual
correlations of the session's result's innovations against the identified
log's rudder; each structure's fit % from ``identify`` on that log.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from support import identify_in_page
from workbench.bench.browser import chart_data, type_value, wait_for
from workbench.identification import identify
from workbench.identification.quality.evidence import (STRUCTURE_METHODS, coverage_check, innovations,
                                                       residual_correlation)
from workbench.ship.sensors import SensorModel
from workbench.simulation import run as simulation

pytestmark = pytest.mark.browser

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


def test_coverage_check_and_model_quality_show_what_the_core_computes(page_720, shots):
    page, session = page_720
    result, request = identify_in_page(page, session)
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
