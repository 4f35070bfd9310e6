"""The command line as a user runs it: real processes, real files, exit codes and messages."""

import json
import subprocess
import sys

import numpy as np
import pytest

from workbench.ship.vessels import PATROL


def run_cli(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "workbench", *args], capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def patrol_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("logs") / "patrol.csv"
    proc = run_cli("simulate", "--vessel", "patrol", "--duration", "300", "--excitation", "multisine",
                   "--seed", "3", "--wrap", "--out", str(path))
    assert proc.returncode == 0, proc.stderr
    return path


def test_simulate_then_identify_round_trip(patrol_log):
    # Truth: the preset that generated the log. Noise-free data, so the default
    # method must land within 0.1 % (the identification-accuracy target is 0.01 %
    # on the article's longer runs).
    proc = run_cli("identify", str(patrol_log), "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    for name in ("K", "T1", "T2", "T3"):
        assert out[name] == pytest.approx(getattr(PATROL, name), rel=1e-3), name
    assert out["log"]["samples"] == 15000  # round(300 s / 0.02 s)


def test_identify_text_output_lists_parameters(patrol_log):
    proc = run_cli("identify", str(patrol_log), "--method", "ls")
    assert proc.returncode == 0, proc.stderr
    assert "K " in proc.stdout and "T1" in proc.stdout and "method ls" in proc.stdout


@pytest.mark.parametrize("content, message", [
    ("time_s,heading_deg\n" + "\n".join(f"{k},{k}" for k in range(300)), "missing column rudder_deg"),
    ("time_s,heading_deg,rudder_deg\n" + "\n".join(f"{k},{'x' if k == 7 else k},0" for k in range(300)),
     "line 9, column heading_deg is not a number"),
    ("time_s,heading_deg,rudder_deg\n" + "\n".join(f"{k},{k},{'nan' if k == 3 else 0}" for k in range(300)),
     "line 5, column rudder_deg is 'nan'"),
    ("time_s,heading_deg,rudder_deg\n" + "\n".join(f"{k % 100},{k},0" for k in range(300)), "does not increase"),
    ("time_s,heading_deg,rudder_deg\n" + "\n".join(f"{k},{k},0" for k in range(20)), "at least 200"),
])
def test_bad_csv_exits_with_one_clear_message(tmp_path, content, message):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    proc = run_cli("identify", str(path))
    assert proc.returncode == 2
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr and proc.stderr.count("\n") == 1


def test_log_without_excitation_is_not_identifiable(tmp_path):
    t = np.arange(3000) * 0.02
    path = tmp_path / "still.csv"
    path.write_text("time_s,heading_deg,rudder_deg\n" + "\n".join(f"{x:.2f},45,0" for x in t))
    for method in ("output-error", "rw-lssvr"):
        proc = run_cli("identify", str(path), "--method", method)
        assert proc.returncode == 2, (method, proc.stdout)
        assert proc.stderr.startswith("error: ") and "Traceback" not in proc.stderr


def test_unstable_parameter_set_is_reported_with_poles(tmp_path):
    # the article's 5 s gear lag: with it the P loop of the cargo ship is unstable well below k_p = 50
    proc = run_cli("simulate", "--vessel", "cargo", "--k_p", "50", "--gear", "article", "--out",
                   str(tmp_path / "x.csv"))
    assert proc.returncode == 2
    assert "unstable" in proc.stderr and "pole" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "x.csv").exists()


def test_every_command_has_help():
    for command in ("serve", "reproduce", "simulate", "identify", "compare", "bench"):
        proc = run_cli(command, "--help", timeout=60)
        assert proc.returncode == 0 and "usage:" in proc.stdout, command


# --- in process: cli.main with argv, stdout and stderr captured --------------------------------

def run_main(*argv, monkeypatch=None):
    """(status, stdout, stderr) of cli.main(argv) in this process."""
    import contextlib
    import io

    from workbench.cli import commands as cli

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = cli.main(list(argv))
        except SystemExit as exc:
            status = exc.code
    return status, out.getvalue(), err.getvalue()


def assert_one_error_line(err, *fragments):
    assert err.startswith("error: ") and err.count("\n") == 1, repr(err)
    line = err.rstrip("\n")
    assert line.isprintable() and len(line) <= 300, repr(line)
    for fragment in fragments:
        assert fragment in line, (fragment, line)


@pytest.mark.parametrize("value, message", [
    ("0", "must be between 0 and 1"), ("1", "must be between 0 and 1"), ("1.5", "must be between 0 and 1"),
    ("-0.5", "must be between 0 and 1"), ("nan", "must be a finite number"), ("inf", "must be a finite number"),
    ("0.6x", "not a number: '0.6x'"),
])
def test_train_fraction_outside_the_open_unit_interval_is_refused(patrol_log, value, message):
    status, out, err = run_main("identify", str(patrol_log), "--train-fraction", value)
    assert status == 2 and out == ""
    assert_one_error_line(err, "argument --train-fraction", message)


@pytest.mark.parametrize("value", ["0.001", "0.999"])
def test_train_fraction_must_leave_room_to_fit_and_to_validate(patrol_log, value):
    status, _, err = run_main("identify", str(patrol_log), "--train-fraction", value, "--method", "ls")
    assert status == 2
    assert_one_error_line(err, f"--train-fraction {value} splits the log's 15000 samples", "at least 100 to fit")


@pytest.mark.parametrize("value", ["1e-9", "0", "-5", "nan", "1e9"])
def test_omega0_outside_its_range_is_refused(patrol_log, value):
    status, _, err = run_main("identify", str(patrol_log), "--omega0", value, "--method", "rw-lssvr")
    assert status == 2
    assert_one_error_line(err, "argument --omega0")


def test_identify_on_a_directory_a_missing_file_or_a_hostile_name(tmp_path, monkeypatch):
    # Names relative to tmp_path: the message quotes at most 80 characters of a path, so under a
    # long temporary folder (pytest's basetemp) an absolute path's file name is cut off.
    monkeypatch.chdir(tmp_path)
    (tmp_path / "logs").mkdir()
    for path, message in (("logs", "is a directory, not a CSV log"),
                          ("nope.csv", "nope.csv: cannot read it: no such file"),
                          ("a\nb\x1b[2J.csv", r"a\nb\x1b[2J.csv': cannot read it: no such file")):
        status, _, err = run_main("identify", path)
        assert status == 2
        assert_one_error_line(err, message)


def test_simulate_into_a_directory_is_refused(tmp_path):
    status, _, err = run_main("simulate", "--vessel", "patrol", "--duration", "10", "--out", str(tmp_path))
    assert status == 2
    assert_one_error_line(err, "is a directory; give a file name")


def test_usage_errors_are_one_line_too():
    status, _, err = run_main("identify")
    assert status == 2
    assert_one_error_line(err, "the following arguments are required: log", "identify --help")
    status, _, err = run_main("reproduce", "--vessel", "\x1b[31mred")
    assert status == 2
    assert_one_error_line(err, r"'\x1b[31mred'")


def test_a_long_hostile_header_gives_a_short_error(tmp_path):
    path = tmp_path / "wide.csv"
    path.write_text("time_s,heading_deg,\x1b]0;pwned\x07" + "r" * 9_000_000 + "\n" + "1,2,3\n" * 300)
    status, _, err = run_main("identify", str(path))
    assert status == 2
    assert_one_error_line(err, "line 1")


class _FakeResult:
    """What an identifier returns, with the non-finite values a degenerate log produces."""

    def to_dict(self):
        return {"method": "fake", "K": 0.09, "T1": 45.0, "T2": float("inf"), "T3": float("nan"), "T": float("nan"),
                "bias": 0.0, "ci95": {"K": (0.08, float("inf"))}, "metrics": {"heading_fit_percent": float("nan")},
                "warnings": [], "settings": {}}


def test_identify_json_is_strict_with_null_and_the_reason(patrol_log, monkeypatch):
    from workbench import identification

    monkeypatch.setattr(identification, "identify", lambda log, method, options: _FakeResult())
    status, out, err = run_main("identify", str(patrol_log), "--json")
    assert status == 0, err

    def refuse(constant):
        raise AssertionError(f"{constant} in the JSON output")

    back = json.loads(out, parse_constant=refuse)
    assert back["T2"] is None and back["ci95"]["K"] == [0.08, None]
    assert back["non_finite"]["T2"] == "Infinity" and back["non_finite"]["metrics.heading_fit_percent"] == "NaN"


def test_a_bug_is_reported_in_one_line_with_its_own_status(patrol_log, monkeypatch):
    from workbench import identification

    def broken(log, method, options):
        raise ValueError("Residuals are not finite in the initial point\nsecond line")

    monkeypatch.setattr(identification, "identify", broken)
    status, _, err = run_main("identify", str(patrol_log))
    assert status == 1
    assert_one_error_line(err, "internal error, please report it: ValueError: Residuals are not finite",
                          r"\nsecond line")


def test_a_closed_pipe_ends_quietly_in_process(patrol_log, monkeypatch):
    import io

    class ClosedPipe(io.StringIO):
        def write(self, text):
            raise BrokenPipeError(32, "Broken pipe")

    import contextlib

    from workbench.cli import commands as cli

    err = io.StringIO()
    with contextlib.redirect_stdout(ClosedPipe()), contextlib.redirect_stderr(err):
        status = cli.main(["methods"])
    assert status == 141 and err.getvalue() == ""


def test_json_into_a_closed_pipe_ends_quietly(patrol_log):
    # `identify --json | head -1` with the reader gone before the first write
    proc = subprocess.Popen([sys.executable, "-m", "workbench", "identify", str(patrol_log), "--json",
                             "--method", "ls"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 141 and err == b"", err


@pytest.mark.parametrize("args, message", [
    (("--port", "99999"), "argument --port: a port is 0–65535, got '99999'"),  # was a traceback in a thread
    (("--port", "x"), "argument --port: not a port number: 'x'"),
    (("--host", "256.1.1.1"), "argument --host: not an address or a known host name: '256.1.1.1'"),
])
def test_serve_refuses_a_bad_address_before_starting(args, message):
    status, _, err = run_main(*args)  # no command: serve
    assert status == 2
    assert_one_error_line(err, message)
