"""The page's icons are read once, when the server starts, not while a tab is built.

Truths: the workbench's own source (every ``Icon.NAME`` it names) and viser's
icon folder, pointed at one that does not exist while a session is built.
"""

from __future__ import annotations

import re
from pathlib import Path

import viser._icons

from support import FakeClient
from workbench.app import server as workbench_server
from workbench.app.session import Session

SOURCE = Path(workbench_server.__file__).resolve().parents[1]


def test_every_icon_the_workbench_names_is_read_at_start_and_all_fit_vipers_cache():
    named = {m for path in SOURCE.rglob("*.py") for m in re.findall(r"Icon\.([A-Z][A-Z_0-9]*)", path.read_text())}
    assert named == set(workbench_server.PAGE_ICONS)
    assert len(named) <= viser._icons.svg_from_icon.cache_info().maxsize


def test_a_tab_built_after_the_icons_were_read_opens_no_icon_zip(server, monkeypatch, tmp_path):
    workbench_server.read_page_icons()
    monkeypatch.setattr(viser._icons, "ICONS_DIR", tmp_path / "no icons here")  # a read would fail
    s = Session(FakeClient(server), "cargo", staged=True)
    try:
        s._toggle_run()  # Pause → Run: its other icon
    finally:
        s.stop()
        server.gui.reset()
        server.scene.reset()
