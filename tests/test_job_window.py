"""The identification job's window: heap blocks and one OpenBLAS thread while it runs, the server's pin after.

Truths: the kernel's count of a fresh interpreter's minor page faults
(``/proc/thread-self/stat``; a freshly mapped block faults in every page it
writes, a block reused from the heap none), OpenBLAS's own thread count, and
``identify`` called directly on the same log (the command line's path).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from workbench.app.state import jobs, process_settings
from workbench.bench.browser import wait_for
from workbench.app.state.process_settings import job_window, job_window_open
from workbench.experiments import excitation
from workbench.identification import IdentifyOptions, identify
from workbench.simulation import run as simulation
from workbench.ship.vessels import CARGO

BLOCK_SAMPLES = 375_000  # 3 MB of float64: over the pinned 256 KB, under numpy's 4 MB huge-page advice
ROUNDS = 20
PAGES_PER_BLOCK = BLOCK_SAMPLES * 8 // 4096
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def no_job_running():
    """A job left running by an earlier test (a closed tab's finishes on its own) holds the window."""
    wait_for(lambda: not job_window_open(), 120)


HEAP_CHECK = """
import json
import numpy as np
from workbench.app.state.process_settings import job_window, job_window_open, pin_mmap_threshold

def minor_faults():
    with open("/proc/thread-self/stat") as stat:
        return int(stat.read().rsplit(")", 1)[1].split()[7])

def faults_per_block():
    np.ones({samples})
    before = minor_faults()
    for _ in range({rounds}):
        np.ones({samples})
    return (minor_faults() - before) / {rounds}

if not pin_mmap_threshold():  # what serve() does
    print(json.dumps(None))
else:
    pinned = faults_per_block()
    with job_window():
        opened = job_window_open()
        during = faults_per_block()
    print(json.dumps([pinned, during, faults_per_block(), opened, job_window_open()]))
"""


def test_a_job_reuses_heap_blocks_and_the_pin_comes_back_after():
    # In a fresh interpreter, as a server starts: after a whole suite in one process the heap's
    # state (arenas, blocks other tests left) decides where a block comes from, not the settings.
    script = HEAP_CHECK.format(samples=BLOCK_SAMPLES, rounds=ROUNDS)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120,
                          env=dict(os.environ, PYTHONPATH=str(ROOT)), cwd=ROOT)
    assert done.returncode == 0, done.stderr[-2000:]
    measured = json.loads(done.stdout)
    if measured is None:
        pytest.skip("not glibc: no mmap threshold to pin")
    pinned, during, after, opened, still_open = measured
    print(f"faults per 3 MB block: pinned {pinned:.0f}, in a job {during:.0f}, after {after:.0f}")
    assert opened and not still_open
    assert pinned > 0.8 * PAGES_PER_BLOCK  # each block a fresh mapping
    assert during < 0.05 * PAGES_PER_BLOCK  # each block the one freed before it
    assert after > 0.8 * PAGES_PER_BLOCK


def test_blas_runs_on_one_thread_in_a_job_and_gets_its_threads_back():
    setters = process_settings._openblas_thread_setters()
    if not setters:
        pytest.skip("no OpenBLAS loaded")
    before = [get() for get, _ in setters]
    with job_window():
        assert [get() for get, _ in setters] == [1] * len(setters)
    assert [get() for get, _ in setters] == before


def test_overlapping_jobs_share_one_window():
    """Two sessions' jobs: the settings come back only when the second one ends."""
    first_in, release_first = threading.Event(), threading.Event()

    def first():
        with job_window():
            first_in.set()
            release_first.wait(10)

    thread = threading.Thread(target=first)
    thread.start()
    assert first_in.wait(10)
    with job_window():
        release_first.set()
        thread.join(10)
        assert job_window_open()  # the first ended; this one still holds the window
    assert not job_window_open()


def test_the_page_job_gives_the_command_lines_numbers():
    """The job (in its window) and ``identify`` outside it agree on the same log and options."""
    exc = excitation.from_name("multisine", CARGO, seed=1)
    sensor = simulation.SensorModel(heading_sigma_deg=0.1, rudder_sigma_deg=0.1, seed=1)
    _, log = simulation.run(CARGO, exc, 1200.0, dt=0.02, sensor=sensor)
    options = IdentifyOptions()
    direct = identify(log, "output-error", options)
    job = jobs.IdentifyJob()
    assert job.start(jobs.Request(log, "output-error", options, CARGO, "a test log"))
    job.join(120)
    state = job.poll()
    assert state is not None and state[0] == "done" and state[1].error is None
    paged = state[1].result
    assert paged.structure == direct.structure
    for name in ("K", "T1", "T2", "T3"):
        # one BLAS thread instead of several sums in another order: the search ends within its
        # tolerance (T2 lies in a flat valley, 6e-7 relative seen), a hundred-thousandth of the
        # interval; another gear or option moves T2 by a percent of it
        low, high = direct.ci95[name]
        assert abs(getattr(paged, name) - getattr(direct, name)) <= 1e-5 * (high - low), name
    for name, interval in direct.ci95.items():
        assert paged.ci95[name] == pytest.approx(interval, rel=1e-6), name
    assert not job_window_open()
