"""The chart panel's SVG views grow with the panel at 800×500, 1280×720 and 1920×1080 (headless Chromium).

Truth: the browser's own layout. At each window size the Validation tab's Bode and pole–zero
views, and the Loop tab's Bode plot and pole–zero map, are rendered at least 80 % as wide as the
chart panel's scroll area that holds them, lie inside it (nothing wider than it: no sideways
scrolling) and their labels are drawn 9 px tall or more once the area is 500 px wide or wider.
Before they grew, the pole–zero map was 550 px of the 864 px area at 1920×1080 (64 %).
"""

from __future__ import annotations

import pytest

from support import identify_in_page
from workbench.app.views.layout import layout_for
from workbench.bench.browser import open_tab, wait_for

pytestmark = pytest.mark.browser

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


def test_svg_views_fill_the_chart_panel_at_each_window_size(workbench_page):
    page, session, _ = workbench_page
    page.set_viewport_size({"width": 1280, "height": 720})
    identify_in_page(page, session)
    page.locator("svg.identified-bode").first.wait_for(timeout=30_000)
    close = page.locator(".mantine-Notification-closeButton")  # the software-WebGL notice covers the tabs
    for i in range(close.count()):
        close.nth(i).click(timeout=5000)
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
    page.set_viewport_size({"width": 1280, "height": 720})
