"""The page's own stamp of "GUI ready" (``workbench.bench.floor``) waits for the button to show.

Truth: a bare viser page whose Reset button is sent hidden at once and shown
only after a known delay on the server. A stamp taken before the button is on
screen (at the page's load, at the connection, at the hidden button's
arrival) would come before the delay; one after Playwright's polled time
would not be the page's own.
"""

from __future__ import annotations

import threading
import time

import pytest

from workbench.bench.floor import BUTTON, STAMP_GUI_READY, load_and_stamp

pytestmark = pytest.mark.browser

SHOWN_AFTER_S = 0.6


def test_the_stamp_is_when_the_button_shows_and_before_polling_finds_it(chromium_context):
    import viser

    bare = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)

    def hidden_then_shown(client):
        button = client.gui.add_button(BUTTON, visible=False)
        time.sleep(SHOWN_AFTER_S)
        button.visible = True

    bare.on_client_connect(hidden_then_shown)
    page = chromium_context.new_page()
    try:
        page.add_init_script(STAMP_GUI_READY)
        stamp, polled = load_and_stamp(page, f"http://127.0.0.1:{bare.get_port()}/")
    finally:
        page.close()
        # viser's stop waits 6 s for the browser's spare connection (the workbench's own stop closes
        # it, see test_server_stop); nothing here needs that wait
        threading.Thread(target=bare.stop, daemon=True).start()
    assert SHOWN_AFTER_S <= stamp <= polled + 0.01, (stamp, polled)
