"""Many tabs on one server keep their time warp, and record every step they take.

A real server with 20 raw viser clients, each a full session reading every
push (what a browser gets, without the rendering), streaming at the cargo
ship's default 50× for a quarter of a minute. Truths: wall time × warp (each tab's
simulated time must reach 0.95 of it), and each tab's own step count (its
log must hold every sample its simulator made, memory and disk together).
"""

from __future__ import annotations

import threading
import time

import pytest

from support import RawClient
from workbench.app.server import serve, shutdown
from workbench.bench.browser import wait_for

TABS = 20
#: Wall time the tabs stream for (30 s before). A tab's clock moves once a tick, so each end of the window
#: can lag by one tick (1/15 s, stretched 2-3x by the governor under this load): ≲ 3 % of 15 s for both ends
#: together, when the clocks are not read in step, against the 5 % the check allows. No other check depends
#: on the length: 15 s at 50x is ~37 500 samples a tab, far below the 450 000 the log keeps in memory, so
#: neither length reached the disk spill.
STREAM_S = 15.0


def read_everything(client: RawClient, received: list, index: int) -> None:
    try:
        while True:
            received[index] += len(client.ws.recv())
    except Exception:  # the connection closed: the test is over
        pass


@pytest.mark.slow
def test_twenty_tabs_each_keep_095_of_their_warp_and_lose_no_sample():
    srv = serve(host="127.0.0.1", port=0, block=False, recordings=None, max_sessions=TABS + 2)
    clients = []
    try:
        received = [0] * TABS
        for i in range(TABS):
            clients.append(RawClient(srv.get_port()))
            threading.Thread(target=read_everything, args=(clients[-1], received, i), daemon=True).start()
        wait_for(lambda: len(srv.workbench_sessions) == TABS, 120)
        sessions = list(srv.workbench_sessions.values())
        wait_for(lambda: all(s.ticks > 3 for s in sessions), 60)
        start = {id(s): s.live.sim.t for s in sessions}
        wall0 = time.monotonic()
        time.sleep(STREAM_S)
        wall = time.monotonic() - wall0
        ratios = sorted((s.live.sim.t - start[id(s)]) / (s.settings.warp * wall) for s in sessions)
        for s in sessions:
            with s.lock:
                made = round(s.live.sim.t / s.dt)
                recorded = s.live.record.dropped + len(s.live.record)
            assert recorded == made, (recorded, made)
        print(f"{TABS} tabs × {wall:.0f} s: warp ratio min {ratios[0]:.3f} median {ratios[TABS // 2]:.3f}; "
              f"tick stretch {sessions[0].pacing.governor.stretch:.2f}")
        assert ratios[0] >= 0.95, ratios
        assert min(received) > 0  # every tab was being pushed to
    finally:
        for client in clients:
            client.close()
        shutdown(srv)
