"""Fixtures for the browser tests: headless Debian Chromium through Playwright, a real server.

Browser tests are marked ``@pytest.mark.browser`` and skip (saying why) when
``/usr/bin/chromium`` is absent; CI installs it. Playwright drives that
binary directly (``playwright install`` is never needed).

Screenshots of the journeys go to a temporary folder (the ``shots`` fixture):
a test run never rewrites the tracked ``assets/screenshots/``. To refresh the
README's pictures, ask for it: ``WORKBENCH_SCREENSHOTS=assets/screenshots``.
"""

from __future__ import annotations

from pathlib import Path

import os

import pytest

CHROMIUM = Path("/usr/bin/chromium")
#: The viewport the journeys are checked and photographed at.
VIEWPORT = {"width": 1280, "height": 720}
#: Environment variable naming the folder screenshots are saved to (relative to the repository).
SHOTS_ENV = "WORKBENCH_SCREENSHOTS"
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def shots(tmp_path_factory) -> Path:
    """Where screenshots go: ``$WORKBENCH_SCREENSHOTS`` when set, else a temporary folder."""
    asked = os.environ.get(SHOTS_ENV)
    folder = (ROOT / asked) if asked else tmp_path_factory.mktemp("screenshots")
    folder.mkdir(parents=True, exist_ok=True)
    return folder


@pytest.fixture(scope="module")
def server():
    """A bare viser server on an ephemeral loopback port, for sessions driven without a browser."""
    import viser

    srv = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield srv
    srv.stop()


@pytest.fixture
def session(server):
    """A patrol-boat session on the bare server's shared APIs, with the controls' plain defaults
    (driven by :func:`support.run_ticks`, no loop thread)."""
    from support import FakeClient
    from workbench.app.session import Session

    s = Session(FakeClient(server), "patrol", scenario=None)
    yield s
    s.stop()
    server.gui.reset()
    server.scene.reset()


@pytest.fixture(scope="session")
def chromium_context(tmp_path_factory):
    """One persistent headless Chromium context for the whole browser suite."""
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} not found: apt-get install -y chromium (browser tests need it)")
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is in the test extra")
    from workbench.bench.browser import launch

    with sync_api.sync_playwright() as playwright:
        context = launch(playwright, tmp_path_factory.mktemp("chromium-profile"))
        yield context
        context.close()


@pytest.fixture(scope="module")
def workbench_server(tmp_path_factory):
    """A workbench on an ephemeral loopback port (cargo preset), stopped after the module;
    closed tabs' recordings go to a temporary folder (``server.workbench_recordings``)."""
    from workbench.app import serve
    from workbench.app.server import shutdown

    server = serve(host="127.0.0.1", port=0, vessel="cargo", block=False,
                   recordings=tmp_path_factory.mktemp("recordings"))
    yield server
    shutdown(server)


@pytest.fixture
def workbench_page(chromium_context, workbench_server):
    """A fresh tab (so a fresh session) on the workbench: (page, session, server)."""
    from workbench.bench.browser import open_workbench

    page, session = open_workbench(chromium_context, workbench_server)
    yield page, session, workbench_server
    page.close()


@pytest.fixture
def page_720(chromium_context, workbench_server):
    """A fresh tab at 1280×720, the size the journeys are checked and photographed at."""
    from workbench.bench.browser import open_workbench

    page, session = open_workbench(chromium_context, workbench_server)
    page.set_viewport_size(VIEWPORT)
    yield page, session
    page.close()
