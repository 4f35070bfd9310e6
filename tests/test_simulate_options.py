"""`simulate` with the physics options: limits by default, manoeuvres with IMO criteria, truth columns."""

import numpy as np
import pytest

from workbench.cli.commands import main
from workbench.data.logio import read_log_csv


def _simulate(tmp_path, capsys, *args):
    out = tmp_path / "log.csv"
    code = main(["simulate", "--out", str(out), *args])
    return code, out, capsys.readouterr().err


def test_zigzag_manoeuvre_prints_its_measures_and_the_truth_columns_read_back(tmp_path, capsys):
    code, out, err = _simulate(tmp_path, capsys, "--vessel", "cargo", "--manoeuvre", "zigzag10", "--extra-columns",
                               "--duration", "300",
                               "--dt", "0.05")
    assert code == 0, err
    assert "10/10 zigzag: first overshoot" in err and "IMO ≤ 14.7 °" in err
    header = out.read_text().splitlines()[0].split(",")
    for name in ("true_heading_deg", "disturbance_deg_s3", "wave_heading_deg", "north_m", "east_m",
                 "saturated", "rate_limited"):
        assert name in header
    log = read_log_csv(out)  # the reader ignores the extra columns
    table = np.genfromtxt(out, delimiter=",", names=True)
    # Truth: no sensor noise, no waves, so the logged heading is the true one.
    np.testing.assert_allclose(np.rad2deg(log.heading), table["true_heading_deg"], atol=1e-9)
    # Limits are on by default: the cargo gear never exceeds 65°/28 s.
    assert np.max(np.abs(table["true_rudder_rate_deg_s"])) <= 65 / 28 + 1e-9
    assert table["rate_limited"].max() == 1.0


def test_no_limits_is_the_article_gear(tmp_path, capsys):
    code, out, err = _simulate(tmp_path, capsys, "--vessel", "cargo", "--manoeuvre", "zigzag20", "--no-limits",
                               "--extra-columns", "--duration", "200")
    assert code == 0, err
    assert "unlimited rudder" in err
    table = np.genfromtxt(out, delimiter=",", names=True)
    assert np.max(np.abs(table["true_rudder_rate_deg_s"])) > 3.0  # 20°/T_m = 4°/s at the first step
    assert table["rate_limited"].max() == 0.0


def test_environment_controller_and_nonlinear_options_reach_the_log(tmp_path, capsys):
    code, out, err = _simulate(tmp_path, capsys, "--vessel", "cargo", "--duration", "300", "--controller", "pid",
                               "--disturbance", "3", "--gusts", "1", "--waves", "0.5", "--nonlinear=0.5,200",
                               "--extra-columns")
    assert code == 0, err
    assert "PID autopilot" in err and "wave yaw" in err
    table = np.genfromtxt(out, delimiter=",", names=True)
    assert np.std(table["wave_heading_deg"]) > 0.2
    assert np.mean(table["delta_env_deg"]) == pytest.approx(3.0, abs=1.0)


@pytest.mark.parametrize("args, message", [
    (("--nonlinear", "1"), "--nonlinear takes n1,n3"),
    (("--k_p", "10", "--gear", "article"), "P autopilot is unstable"),  # the 5 s lag: unstable at k_p 10
    (("--k_p", "100"), "P autopilot is unstable"),  # the 0.5 s servo: stable at 50, not at 100
    (("--waves", "-1"), "wave_std_deg"),
])
def test_bad_options_give_one_line(tmp_path, capsys, args, message):
    code, _, err = _simulate(tmp_path, capsys, "--duration", "100", *args)
    assert code == 2
    assert message in err and err.count("\n") == 1


def test_unstable_loop_runs_when_allowed(tmp_path, capsys):
    code, out, err = _simulate(tmp_path, capsys, "--k_p", "10", "--allow-unstable", "--duration", "1500", "--dt", "0.1",
                               "--extra-columns")
    assert code == 0, err
    table = np.genfromtxt(out, delimiter=",", names=True)
    assert np.all(np.isfinite(table["true_heading_deg"]))
    assert np.max(np.abs(table["true_rudder_deg"])) <= 35.0 + 1e-9
    assert np.max(np.abs(table["true_rudder_deg"])) > 30.0  # the growing oscillation reaches the stops


@pytest.mark.parametrize("args, message", [
    (("--dt", "1e-300"), "dt must be 1e-05–10 s"),
    (("--dt", "60"), "dt must be 1e-05–10 s"),
    (("--duration", "1e300"), "more than the 10,000,000 samples a run may have"),
    (("--duration", "200001", "--dt", "0.02"), "more than the 10,000,000 samples a run may have"),
    (("--duration", "0.01", "--dt", "0.02"), "duration must be finite and at least 2·dt"),
])
def test_a_grid_beyond_the_limits_is_refused_in_one_line(tmp_path, capsys, args, message):
    code, out, err = _simulate(tmp_path, capsys, "--vessel", "cargo", *args)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], err
    assert not out.exists()


def test_the_largest_grid_allowed_is_counted_not_refused():
    """Truth: exactly MAX_SAMPLES samples pass the check, one more does not (no arrays are built)."""
    from workbench.errors import InvalidParametersError
    from workbench.simulation.run import MAX_SAMPLES, check_grid

    assert check_grid(MAX_SAMPLES * 0.02, 0.02) == MAX_SAMPLES
    with pytest.raises(InvalidParametersError, match="more than"):
        check_grid((MAX_SAMPLES + 1) * 0.02, 0.02)


def test_gear_option_picks_the_servo_or_the_articles_lag(tmp_path, capsys):
    rates = {}
    for gear in ("servo", "article"):
        code, out, err = _simulate(tmp_path, capsys, "--vessel", "cargo", "--manoeuvre", "zigzag10", "--gear", gear,
                                   "--extra-columns", "--duration", "60", "--dt", "0.05")
        assert code == 0, err
        assert ("servo lag 0.5 s" in err) == (gear == "servo")
        table = np.genfromtxt(out, delimiter=",", names=True)
        # Time for the 10° order to reach 9°: the servo ramps at 65°/28 s, the 5 s lag does not.
        rates[gear] = np.interp(9.0, table["true_rudder_deg"][:400], table["time_s"][:400])
    assert rates["servo"] == pytest.approx(9 / (65 / 28), abs=0.1)
    assert rates["article"] == pytest.approx(5 * np.log(10), abs=0.05)
