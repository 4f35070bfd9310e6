"""The page's two stages without a browser: the loop waits for the page's report, or for the fallback.

Truths: the report handle's own value (what a page sends), the session's tick
counter and which scene nodes exist on the server.
"""

from __future__ import annotations

import pytest

from support import FakeClient, run_ticks
from workbench.app.controls import staging
from workbench.app.session import Session
from workbench.bench.browser import wait_for


@pytest.fixture
def staged(server):
    s = Session(FakeClient(server), "patrol", scenario=None, staged=True)
    yield s
    s.stop()
    server.gui.reset()
    server.scene.reset()


def test_a_staged_session_builds_no_scene_until_its_first_scene_push(staged):
    assert staged.page.scene is None
    run_ticks(staged, 12)  # more than one scene period at 10 of 15 pushes a second
    assert staged.page.scene is not None and staged.page.scene.look == staged.vessel.look
    assert staged.page.plots.charts["heading"].uuid is not None


def test_the_pages_report_starts_the_loop_long_before_the_fallback(staged, monkeypatch):
    monkeypatch.setattr(staging, "STAGE_WAIT_S", 120.0)
    staged.start()
    staged.staging.handle.value = "800x600"  # anything but the report leaves it waiting
    assert not staged.staging.drawn and staged.ticks == 0
    staged.staging.handle.value = staging.DRAWN  # what the page's script sends
    assert staged.staging.drawn
    wait_for(lambda: staged.ticks > 2, 20)  # within 20 s of a 120 s fallback: the report released it


def test_a_page_that_never_reports_gets_its_charts_after_the_fallback(staged, monkeypatch):
    monkeypatch.setattr(staging, "STAGE_WAIT_S", 0.2)
    staged.start()
    wait_for(lambda: staged.ticks > 2, 20)
    assert not staged.staging.drawn
    assert staged.page.plots.charts["heading"].uuid is not None


@pytest.fixture
def sent(server, monkeypatch):
    """Every message the server's GUI hands to its connection, in order (recorded, then passed on)."""
    connection = server.gui._websock_interface
    messages, send = [], connection.queue_message

    def record(message):
        messages.append(message)
        send(message)

    monkeypatch.setattr(connection, "queue_message", record)
    return messages


def created(messages) -> list:
    """The uuids of the GUI elements ``messages`` create, in order."""
    return [m.uuid for m in messages if hasattr(m, "container_uuid")]


def test_the_other_tabs_reach_the_page_after_the_run_tab_in_the_order_they_were_built(server, sent):
    s = Session(FakeClient(server), "cargo", staged=True)
    try:
        c = s.controls
        first = created(sent)
        assert c.reset._impl.uuid in first and c.warp._impl.uuid in first  # the Run tab at once
        sliders = [h._impl.uuid for h in c.vessel.values()]
        assert not set(sliders) & set(first)  # the Vessel tab's sliders are held
        assert s.later.holding > 0 and server.gui._websock_interface is s.later
        del sent[:]
        assert s.later.release() > len(sliders)
        later = created(sent)
        assert [u for u in later if u in sliders] == sliders  # all of them, in the panel's order
        # the chart panel's tabs come with them (the Loop tab's pole-zero map), after the controls
        assert s.page.loop_view.map._impl.uuid in later and s.page.loop_view.map._impl.uuid not in first
        assert later.index(s.page.loop_view.map._impl.uuid) > later.index(sliders[-1])
        assert server.gui._websock_interface is not s.later  # the holder is out of the way
        assert s.later.holding == 0
        del sent[:]
        c.vessel["K"].value = c.vessel["K"].value * 1.01  # a change now goes out at once
        assert sliders[0] in [getattr(m, "uuid", None) for m in sent]
    finally:
        s.stop()
        server.gui.reset()
        server.scene.reset()


def test_a_session_stopped_before_its_second_stage_takes_the_holder_with_it(server):
    connection = server.gui._websock_interface
    s = Session(FakeClient(server), "cargo", staged=True)
    assert server.gui._websock_interface is s.later
    s.stop()
    try:
        assert server.gui._websock_interface is connection and s.later.holding == 0
    finally:
        server.gui.reset()
        server.scene.reset()
