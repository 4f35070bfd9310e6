"""A server killed outright loses no recording: the next one on the same folder recovers it.

Row files in process: every sample a recorder keeps is in its named file
as it is recorded (truth: the recorder's own whole log), a live file is
never taken, a row cut by a kill is dropped. Then for real: a server
subprocess whose tab has spilled most of its log (``record_samples``
2 000) dumps what the tab recorded, is killed with SIGKILL, and a new
``serve`` on the same folder must say it recovered that recording and
hold it as a CSV equal to the dump, sample for sample (CSV precision), stating
the vessel, sensor and gear the tab ran (truth: the tab's own metadata, dumped).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from support import RawClient, lines_of, reap, wait_line
from workbench.app.state import unsaved
from workbench.app.state.recording import LOG_COLUMNS, LOG_DTYPES, Recorder, recover_unsaved
from workbench.data.logio import read_log_csv

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def row_folder(tmp_path):
    unsaved.use_folder(tmp_path / "unsaved")
    yield tmp_path / "unsaved"
    unsaved.use_folder(None)


def chunk(start: int, n: int) -> dict:
    t = (np.arange(start, start + n) + 1) * 0.02
    return {"t": t, "heading": np.sin(t / 7), "rudder": np.cos(t / 3), "rudder_cmd": np.cos(t / 3 + 0.1),
            "heading_set": np.zeros(n)}


def filled(n: int, capacity: int = 300) -> Recorder:
    record = Recorder(LOG_COLUMNS, capacity, LOG_DTYPES, spill=True)
    for start in range(0, n, 70):
        record.append(chunk(start, min(70, n - start)))
    return record


def test_every_recorded_sample_is_in_the_named_row_file_until_the_recorder_closes(row_folder):
    record = filled(1000)
    assert 0 < len(record) < record.spilled  # most of it has left memory
    (path,) = row_folder.glob("*.rows")
    columns, rows = unsaved.read_rows(path)
    whole = record.to_log(0, include_spilled=True)
    assert columns == LOG_COLUMNS and len(rows) == len(whole) == 1000
    np.testing.assert_array_equal(rows[:, 0], whole.t)
    np.testing.assert_array_equal(rows[:, 2], whole.rudder)  # the float32 value the recorder keeps
    record.close()
    assert not list(row_folder.glob("*.rows"))


def test_a_live_recorders_file_is_never_recovered(row_folder, tmp_path):
    record = filled(500)
    assert recover_unsaved(tmp_path, row_folder) == []
    assert len(list(row_folder.glob("*.rows"))) == 1
    record.close()


def test_an_orphan_is_recovered_and_a_row_cut_by_the_kill_is_dropped(row_folder, tmp_path):
    record = filled(500)
    (path,) = row_folder.glob("*.rows")
    orphan = row_folder / "nomoto-killed.rows"
    orphan.write_bytes(path.read_bytes() + b"\0" * 12)  # a row cut after 12 of its 40 bytes
    whole = record.to_log(0, include_spilled=True)
    record.close()
    (recovered, samples), = recover_unsaved(tmp_path, row_folder)
    assert samples == 500 and not orphan.exists()
    log = read_log_csv(recovered.read_bytes())
    np.testing.assert_allclose(log.t, whole.t, rtol=1e-11)
    np.testing.assert_allclose(log.heading, whole.heading, rtol=1e-11, atol=1e-12)


KILLED = """
import sys, time
import numpy as np
from workbench.app import server as workbench
from workbench.app.state.recording_meta import recording_meta
from workbench.data.jsonsafe import dumps
srv = workbench.serve(host="127.0.0.1", port=0, vessel="patrol", block=False, recordings=sys.argv[1],
                      record_samples=2000)
print(f"Nomoto Workbench: http://127.0.0.1:{srv.get_port()}", flush=True)
while not srv.workbench_sessions:
    time.sleep(0.05)
session = next(iter(srv.workbench_sessions.values()))
session.configure(warp=50)  # the patrol boat's 5× would take 24 s to spill this much
while session.live.record.spilled < 4000:
    time.sleep(0.05)
session.pause()  # under the tab's lock: no step is taken from here on
with session.lock:
    log = session.live.record.to_log(0, include_spilled=True)
    np.savez(sys.argv[2], t=log.t, heading=log.heading, rudder=log.rudder, spilled=session.live.record.spilled)
    meta = recording_meta(session.live, session.settings)
with open(sys.argv[2] + ".json", "w") as fh:
    fh.write(dumps(meta))
print("dumped", flush=True)
time.sleep(600)
"""


@pytest.mark.slow
def test_a_killed_servers_spilled_recording_is_recovered_by_the_next_one(tmp_path):
    recordings, dump = tmp_path / "recordings", tmp_path / "tab.npz"
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-c", KILLED, str(recordings), str(dump)], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, env=env, cwd=ROOT, text=True)
    lines = lines_of(proc)
    try:
        port = int(wait_line(lines, r"Nomoto Workbench: http://\S+:(\d+)").group(1))
        client = RawClient(port)
        wait_line(lines, "dumped", 120)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        reap(proc)
    client.close()
    assert not list(recordings.glob("*.csv"))  # killed: it saved nothing itself
    tab = np.load(dump)
    assert tab["spilled"] > 2 * (len(tab["t"]) - tab["spilled"])  # most of it was on disk only

    second = subprocess.Popen([sys.executable, "-m", "workbench", "serve", "--port", "0", "--recordings",
                               str(recordings)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env,
                              cwd=ROOT, text=True)
    said = lines_of(second)
    try:
        told = wait_line(said, r"recovered a recording .*\((\d+) samples\): (\S+)")
        wait_line(said, r"Nomoto Workbench: http://")  # then it serves as usual
        second.send_signal(signal.SIGTERM)
        second.wait(timeout=60)
    finally:
        reap(second)
    (csv,) = recordings.glob("nomoto_recovered_*.csv")
    assert Path(told.group(2)) == csv and int(told.group(1)) == len(tab["t"])
    log = read_log_csv(csv.read_bytes())
    assert len(log) == len(tab["t"]), (len(log), len(tab["t"]))
    np.testing.assert_allclose(log.t, tab["t"], rtol=1e-11)
    np.testing.assert_allclose(log.heading, tab["heading"], rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(log.rudder, tab["rudder"], rtol=1e-11, atol=1e-12)
    assert not list((recordings / "unsaved").glob("*.rows"))
    assert not list((recordings / "unsaved").glob("*.meta.json"))
    # and it says what the tab ran, as a closed tab's CSV does: identify models the same gear
    stated = json.loads(Path(str(dump) + ".json").read_text())
    assert log.meta["source"] != stated["source"] and "recovered" in log.meta["log_source"]
    for key in ("vessel", "gear_limits", "T_m_s", "heading_sigma_deg", "params", "segments"):
        assert log.meta[key] == stated[key], key
