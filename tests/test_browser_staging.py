"""The page's two stages in Chromium: the control panel is on screen before any chart or ship arrives.

Truths: the page's own clock (``performance.now()`` sampled every animation
frame from before the page's scripts run) for when the Reset button, the first
uPlot chart and the hull's scene node appear, and the session's record that
the page itself reported it had drawn the panel (not the fallback).
"""

from __future__ import annotations

import pytest

from workbench.bench.browser import wait_for

pytestmark = pytest.mark.browser

#: Records when the controls, the first chart and the hull first exist in the page.
SEEN_JS = r"""
window.__seen = {};
const look = () => {
  const now = performance.now(), seen = window.__seen;
  if (seen.button === undefined && [...document.querySelectorAll('button')].some(b => b.textContent.includes('Reset simulation')))
    seen.button = now;
  const ups = window.__viserTestpoints && window.__viserTestpoints.uplots;
  if (seen.chart === undefined && ups && Object.keys(ups).length) seen.chart = now;
  const nodes = window.__viserMutable && window.__viserMutable.nodeRefFromName;
  if (seen.hull === undefined && nodes && nodes['/vessel/hull']) seen.hull = now;
  if (seen.button === undefined || seen.chart === undefined || seen.hull === undefined) requestAnimationFrame(look);
};
requestAnimationFrame(look);
"""


def test_controls_are_drawn_before_the_charts_and_the_ship_are_sent(chromium_context, workbench_server):
    before = set(workbench_server.workbench_sessions)
    page = chromium_context.new_page()
    try:
        page.add_init_script(SEEN_JS)
        page.goto(f"http://127.0.0.1:{workbench_server.get_port()}")
        page.wait_for_function("() => ['button', 'chart', 'hull'].every(k => window.__seen[k] !== undefined)",
                               timeout=30000)
        seen = page.evaluate("() => window.__seen")
        new = set(workbench_server.workbench_sessions) - before
        assert len(new) == 1
        session = workbench_server.workbench_sessions[new.pop()]
        wait_for(lambda: session.staging.drawn, 10)  # the page's own report, not the 1 s fallback
        assert seen["button"] < seen["chart"] and seen["button"] < seen["hull"], seen
    finally:
        page.close()
