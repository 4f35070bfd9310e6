"""In headless Chromium at 800×500, 1280×720 and 1920×1080: every tab row fits on one line.

At 800×500 the chart panel is about 310 px wide and its fifth tab ("Validation") used to wrap
onto a second row. Truth: the tabs' own boxes as the page lays them out: one row (the same
top), each inside its tab list and the window.
"""

from __future__ import annotations

import pytest

from workbench.app.views.layout import layout_for
from workbench.bench.browser import wait_for

pytestmark = pytest.mark.browser

SIZES = ((800, 500), (1280, 720), (1920, 1080))

TAB_BOXES_JS = """() => Array.from(document.querySelectorAll('[role=tablist]')).map(l => {
  const box = (e) => { const r = e.getBoundingClientRect(); return {x: r.x, y: r.y, right: r.right}; };
  return {list: box(l), tabs: Array.from(l.querySelectorAll('[role=tab]')).map(t => ({name: t.innerText, ...box(t)}))};
})"""


@pytest.mark.parametrize("size", SIZES, ids=[f"{w}x{h}" for w, h in SIZES])
def test_every_tab_row_fits_on_one_line(page_720, size):
    page, session = page_720
    width, height = size
    page.set_viewport_size({"width": width, "height": height})
    wait_for(lambda: session.page.layout.layout == layout_for(width, height), 20)
    # The server holds the new layout before the browser has laid the page out for it (a full run
    # once read the tabs still where 1280 px had put them, "Run" at 918 px of 800): read the boxes
    # once two reads a moment apart agree and every tab is inside the window; if that never comes,
    # the checks below say which tab is where.
    last = [None]

    def laid_out() -> bool:
        before, last[0] = last[0], page.evaluate(TAB_BOXES_JS)
        return before == last[0] and all(t["right"] <= width + 0.5 for tab_list in last[0] for t in tab_list["tabs"])

    try:
        wait_for(laid_out, 20, interval_s=0.25)
    except TimeoutError:
        pass
    lists = last[0]
    names = {t["name"] for tab_list in lists for t in tab_list["tabs"]}
    assert {"Motion", "Estimates", "Loop", "Ship", "Validation", "Run", "Identify"} <= names, names
    for tab_list in lists:
        tops = {round(t["y"]) for t in tab_list["tabs"]}
        assert len(tops) == 1, (size, tab_list)  # one row
        for tab in tab_list["tabs"]:
            assert tab_list["list"]["x"] - 0.5 <= tab["x"] and tab["right"] <= tab_list["list"]["right"] + 0.5, tab
            assert tab["right"] <= width + 0.5, tab
    page.set_viewport_size({"width": 1280, "height": 720})
