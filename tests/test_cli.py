"""The command line as a user runs it: real processes, real files, exit codes and messages."""

import json
import subprocess
import sys

import numpy as np
import pytest

from workbench.vessels import PATROL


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
    proc = run_cli("simulate", "--vessel", "cargo", "--k_p", "50", "--out", str(tmp_path / "x.csv"))
    assert proc.returncode == 2
    assert "unstable" in proc.stderr and "pole" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "x.csv").exists()


def test_every_command_has_help():
    for command in ("serve", "reproduce", "simulate", "identify", "compare", "bench"):
        proc = run_cli(command, "--help", timeout=60)
        assert proc.returncode == 0 and "usage:" in proc.stdout, command
