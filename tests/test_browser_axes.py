"""In headless Chromium at 1280×720: the axes of the observer tuner's charts read cleanly.

The ω0 tuning curve's y labels once ran to "100,000,000" and were clipped ("0,000,000"); the
Estimates charts, ~80 px of plot each, got one tick label "0" on a heading of ±7°.
Truths: the page's own text metrics (the canvas measures each tick label in the axis' font
and it must fit the space uPlot gives the axis, and lie inside the canvas), the labels uPlot
drew, and the sweep the session holds (every value drawn is at or below the top label).
"""

from __future__ import annotations


import numpy as np
import pytest

from workbench.bench.browser import chart_data, open_tab, type_value, wait_for

pytestmark = pytest.mark.browser

#: Per axis: the tick labels shown, each one's width in the axis' font, the room uPlot leaves for
#: them (axis size less the gap and the tick marks), and the label's canvas position (px).
AXES_JS = """(u) => {
  const c = window.__viserTestpoints.uplots[u].chart;
  const ctx = document.createElement('canvas').getContext('2d');
  const dpr = c.pxRatio || window.devicePixelRatio || 1;
  return c.axes.map((a, i) => {
    ctx.font = a.font[0];
    const scale = c.scales[a.scale];
    const ticks = (a.ticks && a.ticks.show) ? a.ticks.size : 0;
    const shown = (a._values || []).map((v, k) => [v, a._splits[k]]).filter(([v]) => v !== '' && v != null);
    return {label: a.label, room: a._size - a.gap - ticks, fontPx: a.font[1],
            canvas: [c.ctx.canvas.width / dpr, c.ctx.canvas.height / dpr],
            labels: shown.map(([v, split]) => ({text: v, value: split, width: ctx.measureText(v).width,
                                               at: c.valToPos(split, a.scale, true) / dpr}))};
  });
}"""


def _observer_lesson(page, session) -> None:
    """The tuner's lesson (patrol boat, σψ = 0.1°) with a full 60 s window, Estimates shown."""
    session.controls.scenario.value = "observer lag vs noise"  # the dropdown, set as the page would
    open_tab(page, "Run")
    page.get_by_role("button", name="Set up / reset to scenario").click()
    wait_for(lambda: session.vessel.key == "patrol", 15)
    type_value(page, session.controls.warp, 20)
    wait_for(lambda: session.live.sim.t > 70.0, 60)
    open_tab(page, "Observer")
    open_tab(page, "Estimates")


def test_the_observer_lessons_estimates_and_omega0_curve_axes_read_cleanly(page_720):
    """One observer lesson (the costly part: 70 s simulated at warp 20) serves both checks, in the order
    a student meets them: every Estimates chart labels its range's two ends and middle, then the ω0 tuning
    curve's axes show whole decades that fit."""
    page, session = page_720
    _observer_lesson(page, session)
    charts = session.page.observer.charts
    assert {"psi", "r", "r_dot", "r_ddot", "disturbance"} <= set(charts)

    def labels(chart):
        return [a["text"] for a in page.evaluate(AXES_JS, chart.uuid)[1]["labels"]] if chart.uuid else []

    t = session.live.sim.t
    wait_for(lambda: session.live.sim.t > t + 2.0 and all(labels(c) for c in charts.values()), 20)
    for name, chart in charts.items():
        shown = labels(chart)
        values = [float(v.replace(",", "").replace("−", "-")) for v in shown]
        # Labels all different ("0, 0, −0" is no axis) and more than the lone "0" of the defect:
        # the chart is given its labels, both round ends of its range and the middle (uPlot's own
        # step from the pixels once left "−2, 0" on the third derivative).
        assert len(values) == 3 and len(set(values)) == 3, (name, shown)
        lo, hi = charts[name].y_range
        assert values[0] == pytest.approx(lo, rel=0.01, abs=1e-3), (name, shown, (lo, hi))
        assert values[-1] == pytest.approx(hi, rel=0.01, abs=1e-3), (name, shown, (lo, hi))

    # The ω0 tuning curve, swept over the same lesson's plotted window.
    page.get_by_role("button", name="Sweep ω0 over the plotted window").click()
    page.get_by_text("ω0 tuning curve").first.wait_for(timeout=30000)
    curve = session.page.tuning.chart
    wait_for(lambda: curve.uuid is not None and chart_data(page, curve.uuid) is not None, 15)
    # The sweep reaches far above its own RMS at high ω0 (ψ''' noise ~ω0³): the case that clipped.
    assert 100 * np.nanmax(session.page.tuning.sweep.relative) > 1e4
    wait_for(lambda: all(a["labels"] for a in page.evaluate(AXES_JS, curve.uuid)), 15)
    x_axis, y_axis = page.evaluate(AXES_JS, curve.uuid)
    assert "%" in y_axis["label"] and "rad/s" in x_axis["label"]
    for axis in (x_axis, y_axis):
        values = [float(a["text"].replace(",", "")) for a in axis["labels"]]
        assert len(values) >= 3, axis  # at least three decades labelled
        np.testing.assert_allclose(np.log10(values), np.round(np.log10(values)), atol=1e-9)  # whole decades
    # y: every label fits beside the axis and lies wholly inside the canvas (not under the title).
    for label in y_axis["labels"]:
        assert label["width"] <= y_axis["room"], (label, y_axis["room"])
        assert y_axis["fontPx"] / 2 <= label["at"] <= y_axis["canvas"][1] - y_axis["fontPx"] / 2, label
    # x: neighbouring labels do not overlap.
    for left, right in zip(x_axis["labels"], x_axis["labels"][1:]):
        assert left["at"] + left["width"] / 2 < right["at"] - right["width"] / 2, (left, right)
    # Nothing is drawn above the top label, so no curve leaves the labelled range.
    drawn = np.concatenate([np.asarray(c, dtype=float) for c in chart_data(page, curve.uuid)[1:]])
    top = max(float(a["text"].replace(",", "")) for a in y_axis["labels"])
    assert np.nanmax(drawn) <= top * (1 + 1e-9), (np.nanmax(drawn), top)


def test_no_tick_label_is_cut_at_the_top_of_a_chart(page_720):
    """The Ship tab's Bode phase runs up to 0°, which uPlot labels at the very top edge: its
    label was drawn half above the canvas. Every y label of the Ship and Loop charts lies wholly
    inside its canvas."""
    page, session = page_720
    view = session.page
    for tab, charts in (("Ship", (view.ship_view.step, view.ship_view.magnitude, view.ship_view.phase)),
                        ("Loop", (view.loop_view.step,))):
        open_tab(page, tab)
        wait_for(lambda: all(c.uuid and page.evaluate(AXES_JS, c.uuid)[1]["labels"] for c in charts), 20)
        for chart in charts:
            y_axis = page.evaluate(AXES_JS, chart.uuid)[1]
            for label in y_axis["labels"]:
                assert y_axis["fontPx"] / 2 - 0.5 <= label["at"] <= y_axis["canvas"][1] - y_axis["fontPx"] / 2 + 0.5, \
                    (chart.title, label)
