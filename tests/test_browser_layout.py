"""The page at 800×500, 1280×720 and 1920×1080 in headless Chromium: charts and their controls on screen.

Truth: the window's own size. At each size the page reports it, the panels
are laid out for it (:func:`workbench.app.views.layout.layout_for`), and the
Motion tab's heading chart, the Loop tab's pole–zero map and the time-warp
slider that moves them lie inside the window, the map unclipped (no
horizontal scrollbar in the chart panel); at 1920×1080 the charts grow.
"""

from __future__ import annotations

import pytest

from workbench.app.views.layout import layout_for
from workbench.bench.browser import open_tab, uuid_of, wait_for

from support import hide_notices

pytestmark = pytest.mark.browser

SIZES = ((800, 500), (1280, 720), (1920, 1080))


def _box(page, selector):
    box = page.locator(selector).first.bounding_box()
    assert box is not None, selector
    return box


def _inside(box, width) -> bool:
    return box["x"] >= -0.5 and box["x"] + box["width"] <= width + 0.5


@pytest.mark.parametrize("size", SIZES, ids=[f"{w}x{h}" for w, h in SIZES])
def test_the_charts_and_their_controls_are_on_screen(page_720, size):
    page, session = page_720
    width, height = size
    page.set_viewport_size({"width": width, "height": height})
    expected = layout_for(width, height)
    wait_for(lambda: session.page.layout.layout == expected, 20)
    hide_notices(page)  # the software-WebGL notice covers the tabs
    open_tab(page, "Run")
    chart = session.page.plots.charts["heading"]
    wait_for(lambda: chart.handle is not None and chart.height == round(chart.base_height * expected.height_scale), 20)

    def chart_box():
        return page.evaluate("(u) => { const p = window.__viserTestpoints.uplots[u];"
                             " if (!p || !p.chart) return null; const r = p.chart.root.getBoundingClientRect();"
                             " return {x: r.x, y: r.y, width: r.width, height: r.height}; }", chart.uuid)

    def drawn_height():  # the height uPlot draws at (its own option, not the legend's rows)
        return page.evaluate("(u) => { const p = window.__viserTestpoints.uplots[u];"
                             " return p && p.chart ? p.chart.height : null; }", chart.uuid)

    open_tab(page, "Motion")
    wait_for(lambda: chart_box() is not None and drawn_height() is not None
             and abs(drawn_height() - chart.height) < 0.35 * chart.height, 20)
    box = chart_box()
    assert _inside(box, width) and box["y"] < height, box
    slider = _box(page, f"[id='{uuid_of(session.controls.warp)}']")
    assert _inside(slider, width) and slider["y"] + slider["height"] <= height, slider
    assert box["x"] + box["width"] <= slider["x"]  # side by side, not on top of each other
    if width >= 1600:
        assert box["width"] > 1.4 * 540 and chart.height > 1.3 * chart.base_height  # the charts grew
    open_tab(page, "Loop")
    page.locator("svg.pole-zero-map").first.wait_for(timeout=15000)
    svg = _box(page, "svg.pole-zero-map")
    assert _inside(svg, width) and svg["x"] + svg["width"] <= slider["x"], svg
    # The chart panel's scroll area shows the map whole: nothing wider than it.
    sideways = page.evaluate(
        "() => { const out = []; let e = document.querySelector('svg.pole-zero-map').parentElement;"
        " for (; e && e !== document.body; e = e.parentElement) { const o = getComputedStyle(e).overflowX;"
        " if ((o === 'auto' || o === 'scroll') && e.scrollWidth > e.clientWidth + 1)"
        " out.push([e.className, e.scrollWidth, e.clientWidth]); } return out; }")
    assert not sideways, sideways  # no scroll area around the map scrolls sideways
    page.set_viewport_size({"width": 1280, "height": 720})
