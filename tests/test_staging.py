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
