"""Many logs in one table (workbench.studies.batch, ``identify LOG LOG ...``), in this process.

The independent truth for every row is the single ``identify --json`` of the same file.
"""

import csv
import io
import json

import sys

import pytest

from fleet_logs import write_fleet
from support import run_main
from workbench.studies import batch, cluster


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    """Two good logs (2 min at 10 Hz) and one that cannot be read as a log, in one folder."""
    folder = tmp_path_factory.mktemp("fleet")
    good = write_fleet(folder, 2, minutes=2.0)
    bad = folder / "broken.csv"
    bad.write_text("time_s,heading_deg\n" + "".join(f"{k},{k}\n" for k in range(300)))
    (folder / "notes.txt").write_text("not a log")
    return folder, good, bad


def strip_runtime(obj):
    """``obj`` without its runtimes (the only numbers that differ between two runs)."""
    if isinstance(obj, dict):
        return {k: strip_runtime(v) for k, v in obj.items() if k != "runtime_s"}
    if isinstance(obj, list):
        return [strip_runtime(v) for v in obj]
    return obj


def test_expanding_files_folders_and_patterns(fleet, tmp_path):
    folder, good, bad = fleet
    paths, is_batch = batch.expand_logs([folder])
    assert paths == sorted(str(p) for p in (*good, bad)) and is_batch  # .txt left out, sorted
    assert batch.expand_logs([str(folder / "fleet-*.csv")]) == ([str(p) for p in good], True)
    assert batch.expand_logs([good[0]]) == ([str(good[0])], False)  # one file: a single identify
    # a name that does not exist stays itself (its row says why); so does a pattern matching nothing
    assert batch.expand_logs([good[0], tmp_path / "gone.csv"]) == ([str(good[0]), str(tmp_path / "gone.csv")], True)
    assert batch.expand_logs([str(tmp_path / "x[1].csv")]) == ([str(tmp_path / "x[1].csv")], False)


def test_an_empty_folder_alone_is_one_error_line(tmp_path):
    status, out, err = run_main("identify", str(tmp_path))
    assert status == 2 and out == ""
    assert err.count("\n") == 1 and "is a directory, not a CSV log, and holds no .csv files" in err


def test_every_row_is_the_single_identification_and_a_bad_log_fails_in_its_row(fleet, tmp_path):
    folder, good, bad = fleet
    table = tmp_path / "table.csv"
    status, out, err = run_main("identify", str(folder), "--json", "--out", str(table), "--method", "first-order")
    assert status == 2  # one log failed: the others are there, and the status says so
    assert err.strip().splitlines()[-1] == "error: 1 of 3 logs could not be identified (their rows say why)"
    assert "identify (in process): 3/3 done" in err
    results = json.loads(out)
    by_path = {r["log"]["path"]: r for r in results}
    assert set(by_path) == {str(p) for p in (*good, bad)}
    # the broken log: the reader's own one-line message, nothing else
    status_bad, _, err_bad = run_main("identify", str(bad))
    assert status_bad == 2
    assert "error: " + by_path[str(bad)]["error"] == err_bad.strip()
    assert "missing column rudder_deg" in by_path[str(bad)]["error"]
    # each good log: exactly what `identify LOG --json` prints alone
    for path in good:
        status_one, single, _ = run_main("identify", str(path), "--json", "--method", "first-order")
        assert status_one == 0
        assert strip_runtime(by_path[str(path)]) == strip_runtime(json.loads(single))
    # the CSV table: one row per log, full precision, the same numbers as the JSON
    rows = {r["file"]: r for r in csv.DictReader(table.open(encoding="utf-8"))}
    assert list(next(csv.reader(table.open(encoding="utf-8")))) == batch.columns()
    assert rows[str(bad)]["error"] == by_path[str(bad)]["error"] and rows[str(bad)]["K"] == ""
    for path in good:
        res, row = by_path[str(path)], rows[str(path)]
        assert row["structure"] == "first-order" and row["error"] == "" and row["T2"] == ""
        assert float(row["K"]) == res["K"] and float(row["T_hi"]) == res["ci95"]["T"][1]
        assert float(row["fit_percent"]) == res["metrics"]["heading_fit_percent"]
        assert int(row["warnings"]) == len(res["warnings"])


def test_the_text_table_names_each_log_and_its_interval(fleet):
    folder, good, bad = fleet
    status, out, _ = run_main("identify", str(good[0]), str(bad), "--method", "first-order")
    assert status == 2
    lines = out.splitlines()
    assert lines[0].split()[:3] == ["file", "structure", "K"]
    row = next(line for line in lines if line.startswith(str(good[0])))
    single = batch.identify_log(good[0], "first-order", batch_options())
    k_lo, k_hi = single["ci95"]["K"]
    assert f"{single['K']:.4g} [{k_lo:.4g}, {k_hi:.4g}]" in row and "first-order" in row
    assert next(line for line in lines if line.startswith(str(bad))).split(None, 1)[1].startswith(
        "error: line 1: missing column rudder_deg")
    assert lines[-1] == "1 of 2 logs identified, 1 failed"


def batch_options():
    from workbench.identification import IdentifyOptions

    return IdentifyOptions()


def test_a_single_log_prints_what_it_always_printed(fleet):
    _, good, _ = fleet
    from workbench.cli.studies import format_identification

    status, out, err = run_main("identify", str(good[0]), "--method", "first-order")
    assert status == 0 and err == ""  # no table, no progress line
    expected = format_identification(batch.identify_log(good[0], "first-order", batch_options()))
    strip = lambda text: [line for line in text.splitlines() if "runtime" not in line]  # noqa: E731
    assert strip(out) == strip(expected) and out.startswith("method first-order, model first-order")


def test_a_bug_in_one_log_is_its_row_not_the_end(fleet, monkeypatch):
    from workbench import identification

    _, good, _ = fleet
    real = identification.identify

    def broken_for_the_first(log, method, options):
        calls.append(1)
        if len(calls) == 1:
            raise ValueError("a bug\nover two lines")
        return real(log, method, options)

    calls = []
    monkeypatch.setattr(identification, "identify", broken_for_the_first)
    results = batch.identify_logs(good, "first-order", batch_options())
    assert results[0]["error"] == r"internal error, please report it: ValueError: a bug\nover two lines"
    assert results[1]["structure"] == "first-order" and "error" not in results[1]


def test_progress_line_counts_and_estimates():
    now = [0.0]
    stream = io.StringIO()
    line = cluster.ProgressLine("identify", stream=stream, every_s=10.0, clock=lambda: now[0])
    for done, t in ((1, 30.0), (2, 35.0), (3, 60.0), (4, 80.0)):
        now[0] = t
        line(done, 4)
    shown = stream.getvalue().splitlines()
    # the first at once, the second held back (5 s after it), then every 10 s, and always the last
    assert shown == ["identify: 1/4 done, 30 s elapsed, about 1 min 30 s left",
                     "identify: 3/4 done, 1 min 00 s elapsed, about 20 s left",
                     "identify: 4/4 done, 1 min 20 s elapsed"]


@pytest.mark.parametrize("argv, message", [
    (("--workers", "0"), "argument --workers: must be at least 1, got '0'"),
    (("--workers", "two"), "argument --workers: not a whole number: 'two'"),
    (("--scheduler", "localhost:8786"), "argument --scheduler: a Dask scheduler address looks like tcp://HOST:PORT"),
    (("--workers", "2", "--scheduler", "tcp://127.0.0.1:8786"), "not allowed with argument"),
])
def test_cluster_options_are_checked_before_any_work(fleet, argv, message):
    _, good, _ = fleet
    for command in (("identify", str(good[0])), ("compare", "--quick")):
        status, out, err = run_main(*command, *argv)
        assert status == 2 and out == "" and err.count("\n") == 1 and message in err, (command, err)


def test_without_the_extra_the_options_say_how_to_install_it(fleet, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed now raises ImportError
    for command in (("identify", str(fleet[1][0])), ("compare", "--quick")):
        status, out, err = run_main(*command, "--workers", "2")
        assert status == 2 and out == "" and err.count("\n") == 1, err
        assert err.startswith("error: --workers and --scheduler need Dask") and "pip install -e '.[distributed]'" in err


def test_an_out_file_that_cannot_be_written_is_refused_before_the_work(fleet, tmp_path):
    _, good, _ = fleet
    for out, message in ((tmp_path, "is a directory; give a file name"),
                         (tmp_path / "no" / "t.csv", "its folder does not exist")):
        status, stdout, err = run_main("identify", str(good[0]), "--out", str(out))
        assert status == 2 and stdout == "" and err.count("\n") == 1 and message in err, err
