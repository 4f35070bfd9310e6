"""Memory comes back after long tabs close: ten 2.5 h recordings saved at once, then released.

The pattern of ten long tabs closing together, without the viser page
around them: ten full logs (447 200 samples each, what 3 min at 50× makes)
written as closed tabs' CSVs from ten threads at once, then dropped.
Truth: the process's resident memory (``/proc``) against its size before
the logs existed.
"""

from __future__ import annotations

import threading

import numpy as np

from workbench.app.server import give_memory_back, pin_mmap_threshold
from workbench.app.state.recording import LOG_COLUMNS, LOG_DTYPES, Recorder
from workbench.data.logio import write_log_csv as write_csv
from workbench.bench.tabs import rss_mb
from workbench.data.logio import read_log_csv

SAMPLES = 447_200
CHUNK = 400  # what a tick at 50× and 15 Hz appends, about


def filled_recorder() -> Recorder:
    record = Recorder(LOG_COLUMNS, 450_000, LOG_DTYPES, spill=True)
    for start in range(0, SAMPLES, CHUNK):
        t = (np.arange(start, start + CHUNK) + 1) * 0.02
        rudder = np.cos(t / 50).astype(np.float32)
        record.append({"t": t, "heading": np.sin(t / 100), "rudder": rudder, "rudder_cmd": rudder,
                       "heading_set": np.zeros(CHUNK, np.float32)})
    return record


def test_ten_long_recordings_saved_at_once_leave_memory_near_idle(tmp_path):
    assert pin_mmap_threshold()  # what serve() does (this machine is glibc)
    give_memory_back()
    idle = rss_mb()
    records = [filled_recorder() for _ in range(10)]
    paths = [tmp_path / f"tab{i}.csv" for i in range(10)]
    threads = [threading.Thread(target=lambda r=r, p=p: write_csv(r.to_log(0, {}, include_spilled=True), p))
               for r, p in zip(records, paths)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    for record in records:
        record.close()
    del records
    give_memory_back()
    after = rss_mb()
    print(f"ten saved 447 200-sample recordings: RSS idle {idle:.0f} MB, after {after:.0f} MB")
    assert after - idle < 50.0
    log = read_log_csv(paths[3].read_bytes())
    assert len(log) == SAMPLES and np.allclose(np.diff(log.t), 0.02)
