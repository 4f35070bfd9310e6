"""A staged tab ends up with the page an unstaged one gets: every tab's elements, in their order.

A staged session (the server's) sends the tabs not shown at first after the
Run tab is drawn (:class:`~workbench.app.controls.staging.LaterMessages`).
Truth: the same page from a server whose sessions are built unstaged, every
message sent as it is made. Both are read from the browser's DOM with each tab selected (the control
panel's five, each with one of the chart panel's five): the labels, buttons,
inputs, headings, tables and charts the page shows, in document order.
"""

from __future__ import annotations

import time

import pytest

from workbench.app.controls.panel import VESSEL_FIELDS
from workbench.app.views.layout import CHART_TABS
from workbench.bench.browser import open_workbench

pytestmark = pytest.mark.browser

CONTROL_TABS = ("Run", "Vessel", "Sensors", "Observer", "Identify")

#: What the page shows as a list of "tag: text" in document order (text for labels, buttons and
#: headings only: values and readouts move with the simulation).
SHOWN_JS = r"""
() => [...document.querySelectorAll('label, button, input, h1, h2, h3, h4, table, .uplot')]
  .filter(e => e.checkVisibility())
  .map(e => {
    const tag = e.classList.contains('uplot') ? 'uplot' : e.tagName.toLowerCase();
    const text = ['label', 'button', 'h1', 'h2', 'h3', 'h4'].includes(tag) ? e.textContent.trim() : '';
    return tag === 'input' ? `input ${e.type}` : `${tag}: ${text}`;
  })
"""


@pytest.fixture(scope="module")
def unstaged_server(tmp_path_factory):
    """A workbench whose tabs are built unstaged (every message sent as it is made)."""
    from workbench.app import serve
    from workbench.app.server import shutdown

    server = serve(host="127.0.0.1", port=0, vessel="cargo", block=False,
                   recordings=tmp_path_factory.mktemp("recordings"), staged=False)
    yield server
    shutdown(server)


def settled(page, timeout_s: float = 20.0) -> list:
    """What the page shows once it stops changing (the same in two reads 0.5 s apart: a chart
    tab just shown builds its charts at its next push)."""
    deadline = time.monotonic() + timeout_s
    last = None
    while time.monotonic() < deadline:
        now = page.evaluate(SHOWN_JS)
        if now and now == last:
            return now
        last = now
        time.sleep(0.5)
    raise TimeoutError(f"the page kept changing: {last}")


def tab_contents(page) -> dict:
    """{(control tab, chart tab): what the page shows} with each pair of tabs selected in turn."""
    contents = {}
    for pair in zip(CONTROL_TABS, CHART_TABS):
        for name in pair:
            page.get_by_role("tab", name=name).click()
        contents[pair] = settled(page)
    return contents


def test_a_staged_tab_has_every_element_of_every_tab_in_its_order(chromium_context, workbench_server,
                                                                   unstaged_server):
    staged_page, staged = open_workbench(chromium_context, workbench_server)
    plain_page, plain = open_workbench(chromium_context, unstaged_server)
    try:
        assert staged.later is not None and staged.later.holding == 0  # staged, and everything sent
        assert plain.later is None
        for session in (staged, plain):
            session.pause()  # the same page at rest (a paused tab still draws every chart)
        got, want = tab_contents(staged_page), tab_contents(plain_page)
        for pair in want:
            assert got[pair] == want[pair], pair
        # the tabs read are the full ones: the Vessel tab's sliders in the panel's order, the Identify button
        labels = [e for e in got[("Vessel", "Estimates")] if e.startswith("label: ")]
        want_labels = [f"label: {label}" for _, label in VESSEL_FIELDS]
        assert [e for e in labels if e in want_labels] == want_labels, labels
        assert "button: Identify" in got[("Identify", "Validation")]
    finally:
        staged_page.close()
        plain_page.close()
