"""The article's experiment end to end (patrol: 45 000 samples), against the nominal parameters.

Truths: the preset parameters that generated the data; the JSON shape the
CLI promises; and method.md §7's measured behaviour of the article's
regression on ESO states (biased by the observer lag).
"""

import json
import subprocess
import sys

import pytest

from workbench.ship.vessels import PATROL


@pytest.fixture(scope="module")
def patrol():
    proc = subprocess.run(
        [sys.executable, "-m", "workbench", "reproduce", "--vessel", "patrol", "--json", "--no-abc"],
        capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)["vessels"]["patrol"]


def test_json_shape_and_settings(patrol):
    assert patrol["samples"] == 45_000 and patrol["dt_s"] == 0.02
    assert len(patrol["closed_loop_poles"]) == 4
    assert all(re < 0 for re, _ in patrol["closed_loop_poles"])
    assert patrol["eso"]["gains"] == [180.0, 12150.0, 364500.0, 4100625.0]
    assert {"rw-lssvr", "lssvr", "ls", "output-error"} <= set(patrol["methods"])
    assert "amplitude" in patrol["excitation"] and "period" in patrol["excitation"]


def test_consistent_methods_are_exact_on_noise_free_data(patrol):
    # Issue target: the default method within 0.01 % on all four parameters.
    for method in ("output-error", "svf-ls"):
        errors = patrol["methods"][method]["relative_error_percent"]
        assert max(abs(e) for e in errors.values()) < 0.01, (method, errors)
        assert patrol["methods"][method]["K"] == pytest.approx(PATROL.K, rel=1e-4)


def test_article_regression_shows_the_observer_lag_bias(patrol):
    # The ESO's lag biases T2/T3 of the article's regression (method.md §7); K and T1 stay close.
    # Both fit on this log (a failure is a failure of this test, not a pass).
    for method in ("ls", "lssvr"):
        r = patrol["methods"][method]
        assert "error" not in r, r.get("error")
        err = r["relative_error_percent"]
        assert abs(err["K"]) < 1.0 and abs(err["T1"]) < 5.0
        assert abs(err["T3"]) > 1.0


def test_observers_track_heading_and_rate(patrol):
    eso = patrol["states"]["eso"]
    assert eso["psi"]["r2"] > 0.9999 and eso["r"]["r2"] > 0.999
    assert patrol["states"]["ekf"]["psi"]["rmse"] < 1e-4
