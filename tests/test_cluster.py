"""The batch and the Monte Carlo grid as Dask tasks (workbench.studies.cluster): a real ``LocalCluster``
of worker processes, and a ``dask scheduler`` with two ``dask worker`` processes started here.

The truth is the same work run in this process: equal to 1e-9 relative, runtimes aside.
"""

import csv
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("distributed", reason="the optional extra is not installed: pip install -e '.[distributed]'")

from fleet_logs import write_fleet  # noqa: E402
from workbench.identification import IdentifyOptions  # noqa: E402
from workbench.studies import batch, cluster, compare  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
RTOL = 1e-9
PERCENT_ATOL = 1e-9


def assert_same(a, b, where="result"):
    """Equal structure and strings; numbers equal to RTOL relative; ``runtime_s`` not compared."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), (where, set(a) ^ set(b))
        for k in a:
            if k != "runtime_s":
                assert_same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, (list, tuple)):
        assert isinstance(b, (list, tuple)) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{where}[{i}]")
    elif isinstance(a, float) and not isinstance(b, bool):
        # Dask's workers run BLAS on one thread, this process on several: a sum taken in another
        # order. That moves a noise-free bias of ~1e-8 % in its fifth digit — rounding of the
        # parameter at 1e-13 — so percentages also pass within 1e-9 percentage points.
        floor = PERCENT_ATOL if "_percent" in where else 1e-300
        assert isinstance(b, (int, float)) and math.isclose(a, b, rel_tol=RTOL, abs_tol=floor), (where, a, b)
    else:
        assert a == b, (where, a, b)


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fleet")
    paths = write_fleet(folder, 3, minutes=2.0)
    (folder / "broken.csv").write_text("time_s,heading_deg,rudder_deg\n1,2,3\n")
    return folder, paths


@pytest.fixture(scope="module")
def local_cluster():
    with cluster.runner(workers=2) as run:
        yield run


def test_a_local_cluster_gives_the_in_process_table(fleet, local_cluster):
    folder, _ = fleet
    paths, _ = batch.expand_logs([folder])
    options = IdentifyOptions(seed=3)
    here = batch.identify_logs(paths, "auto", options)
    done = []
    there = batch.identify_logs(paths, "auto", options, runner=local_cluster,
                                progress=lambda d, n: done.append((d, n)))
    assert local_cluster.description == "a local Dask cluster of 2 worker processes"
    assert done[-1] == (4, 4) and [d for d, _ in done] == [1, 2, 3, 4]
    assert [r["log"]["path"] for r in there] == paths  # in the order given, whoever finished first
    assert "data rows; at least 200 are needed" in there[0]["error"] and there[0]["error"] == here[0]["error"]
    assert all("error" not in r for r in there[1:])
    assert_same(here, there)


def test_the_compare_grid_on_a_local_cluster_gives_the_same_numbers(local_cluster):
    grid = dict(vessels=("patrol",), noise_deg=(0.0, 0.1), excitations=("multisine",), seeds=[0, 5],
                methods=("svf-ls", "output-error"), outliers=(0.0,), duration_scale=0.1)
    here = compare.run_comparison(**grid)
    shown = []
    there = compare.run_comparison(**grid, runner=local_cluster, progress=lambda d, n: shown.append((d, n)))
    assert shown[-1] == (4, 4)  # two cases × two seeds
    assert here["cases"][1]["methods"]["output-error"]["n"] == 2 and here["cases"][1]["crb_percent"]["K"] > 0
    assert_same(here, there)


def test_a_worker_lost_mid_run_costs_a_retry_not_the_table(fleet, local_cluster, tmp_path):
    _, paths = fleet
    marker = tmp_path / "killed-once"
    victim = str(paths[1])

    def dies_the_first_time(path, *rest):  # defined here: shipped to the workers by value
        if path == victim and not os.path.exists(marker):
            open(marker, "w").close()
            os._exit(1)  # the worker process dies with the task
        return batch.identify_row(path, *rest)

    options = IdentifyOptions()
    items = [(str(p), "first-order", options, None, None) for p in paths]
    there = local_cluster.map(dies_the_first_time, items)
    assert marker.exists()  # a worker did die
    here = batch.identify_logs(paths, "first-order", options)
    assert_same(here, there)


def test_a_scheduler_nobody_listens_on_is_one_error_line(fleet, monkeypatch):
    import socket

    from support import run_main

    with socket.socket() as s:  # a port that was free a moment ago
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT_S", 2)
    status, out, err = run_main("identify", str(fleet[1][0]), "--scheduler", f"tcp://127.0.0.1:{port}")
    assert status == 2 and out == "" and err.count("\n") == 1, err
    assert err.startswith(f"error: cannot reach the Dask scheduler at tcp://127.0.0.1:{port}")


def _wait_for(condition, what, timeout_s=120.0):
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.1)


@pytest.mark.slow
def test_identify_on_a_scheduler_and_two_workers_started_as_processes(fleet, tmp_path):
    from distributed import Client

    from support import run_main

    folder, _ = fleet
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, (str(REPO), os.environ.get("PYTHONPATH"))))}
    scheduler_file = tmp_path / "scheduler.json"
    dask = [sys.executable, "-m", "dask"]
    started = [subprocess.Popen([*dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                 "--scheduler-file", str(scheduler_file)], env=env, cwd=tmp_path,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        _wait_for(lambda: scheduler_file.exists() and scheduler_file.stat().st_size > 0, "the scheduler file")
        for k in range(2):
            started.append(subprocess.Popen(
                [*dask, "worker", "--scheduler-file", str(scheduler_file), "--nthreads", "1", "--host", "127.0.0.1",
                 "--no-dashboard", "--local-directory", str(tmp_path / f"worker-{k}")], env=env, cwd=tmp_path,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with Client(scheduler_file=str(scheduler_file), timeout=60) as client:
            client.wait_for_workers(2, timeout=120)
            address = client.scheduler.address
        assert address.startswith("tcp://127.0.0.1:")
        tables = {}
        for where, extra in (("here", ()), ("there", ("--scheduler", address))):
            tables[where] = tmp_path / f"{where}.csv"
            status, out, err = run_main("identify", str(folder), "--out", str(tables[where]), *extra)
            assert status == 2 and "1 of 4 logs could not be identified" in err, err  # broken.csv
        assert f"the Dask scheduler at {address} (2 workers)" in err
        here, there = (list(csv.DictReader(tables[w].open(encoding="utf-8"))) for w in ("here", "there"))
        assert len(here) == len(there) == 4
        for a, b in zip(here, there):
            for column in batch.columns():
                if column == "runtime_s":
                    continue
                try:
                    assert math.isclose(float(a[column]), float(b[column]), rel_tol=RTOL), (column, a, b)
                except ValueError:  # text, or an empty cell
                    assert a[column] == b[column], (column, a[column], b[column])
    finally:
        for proc in reversed(started):
            proc.terminate()
        for proc in started:
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


@pytest.mark.slow
def test_compare_quick_on_two_workers_prints_the_in_process_numbers():
    import json

    from support import run_main

    runs = {}
    for where, extra in (("here", ()), ("there", ("--workers", "2"))):
        status, out, err = run_main("compare", "--quick", "--seeds", "1", "--json", *extra)
        assert status == 0, err
        runs[where] = (json.loads(out), err)
    assert "compare (in process): 2/2 done" in runs["here"][1]
    assert "compare (a local Dask cluster of 2 worker processes): 2/2 done" in runs["there"][1]
    assert_same(runs["here"][0], runs["there"][0])
