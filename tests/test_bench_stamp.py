"""The page's own stamp of "GUI ready" (``workbench.bench.floor``) waits for the button to show.

Truth: a bare viser page whose Reset button is sent hidden at once and shown
only after a known delay on the server. A stamp taken before the button is on
screen (at the page's load, at the connection, at the hidden button's
arrival) would come before the delay; one after Playwright's polled time
(beyond the frame that draws it) would not be the page's own.
"""

from __future__ import annotations

import time

import pytest

from workbench.bench.floor import BUTTON, bare_server, floor_ratio, load_and_stamp, stop_bare

pytestmark = pytest.mark.browser

SHOWN_AFTER_S = 0.6
#: The stamp waits for the frame that draws the button; Playwright may find it in the document
#: before. The frame of the workbench's first render took up to 0.04 s longer than Playwright's
#: find here; under a loaded suite a software-rendered frame can take several times that.
FRAME_S = 0.3


def test_the_stamp_is_when_the_button_shows_and_before_polling_finds_it(chromium_context):
    bare = bare_server(button=False)

    def hidden_then_shown(client):
        button = client.gui.add_button(BUTTON, visible=False)
        time.sleep(SHOWN_AFTER_S)
        button.visible = True

    bare.on_client_connect(hidden_then_shown)
    page = chromium_context.new_page()
    try:
        stamp, polled = load_and_stamp(page, f"http://127.0.0.1:{bare.get_port()}/")
    finally:
        page.close()
        stop_bare(bare)
    assert SHOWN_AFTER_S <= stamp <= polled + FRAME_S, (stamp, polled)


def test_the_floor_compares_stamps_and_prints_nothing(chromium_context, capsys):
    """``bench --browser --json`` prints only its JSON: the bare viser server's banner goes to stderr.
    The workbench is the bench's own (recordings not saved, started with its banner on stderr)."""
    import contextlib
    import sys

    from workbench.app.server import serve, shutdown

    with contextlib.redirect_stdout(sys.stderr):
        server = serve(host="127.0.0.1", port=0, vessel="cargo", block=False, recordings=None)
    try:
        capsys.readouterr()
        out = floor_ratio(chromium_context, server.get_port(), 1)
        assert capsys.readouterr().out == ""
    finally:
        with contextlib.redirect_stdout(sys.stderr):
            shutdown(server)
    for stamped, polled in (("gui_ready_median_s", "gui_ready_polled_median_s"), ("viser_floor_s", "viser_floor_polled_s")):
        assert 0 < out[stamped] <= out[polled] + FRAME_S, out
    assert out["gui_ready_over_floor"] == out["gui_ready_median_s"] / out["viser_floor_s"]
