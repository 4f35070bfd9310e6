"""A closed tab's collection walks only what was made after the server started, and frees it.

The server freezes the objects it has at start (modules, viser, ~140 000):
a full collection at each closed tab otherwise walked them all, holding
every other tab's loop 116–159 ms (2–3 ms frozen). Truths: the garbage
collector's own counts, and a weak reference to a reference cycle made
after the start.
"""

from __future__ import annotations

import gc
import weakref

from workbench.app.server import serve, shutdown
from workbench.bench.browser import wait_for
from workbench.bench.tabs import close_raw_tabs, open_raw_tabs


class _Cycle:
    def __init__(self):
        self.me = self


def test_start_objects_are_frozen_and_a_closed_tab_collects_what_came_later():
    gc.disable()  # only the tab's close may collect, not an automatic pass meanwhile
    server = serve(host="127.0.0.1", port=0, block=False, recordings=None)
    try:
        assert gc.get_freeze_count() > 20_000  # the process's start objects (~140 000 here)
        raw = open_raw_tabs(server.get_port(), 1)
        wait_for(lambda: len(server.workbench_sessions) == 1, 60)
        cycle = _Cycle()
        dead = weakref.ref(cycle)
        del cycle
        assert dead() is not None  # garbage, not collected yet
        close_raw_tabs(raw)
        wait_for(lambda: len(server.workbench_sessions) == 0, 30)
        wait_for(lambda: dead() is None, 10)  # the closed tab's collection found it
        # what a collection walks now is a small share of what the process holds
        assert len(gc.get_objects()) < 0.25 * gc.get_freeze_count()
    finally:
        shutdown(server)
        gc.enable()
    assert gc.get_freeze_count() == 0  # a stopped server's objects can be collected again
