"""Structures fitted to logs with a known answer, and the selection between them (``auto``, the default).

Truths: the parameters that generated each log (the vessel presets through
the exact closed-loop simulator, a first-order model through python-control,
and :mod:`workbench.studies.synthetic`'s nonlinear ship, linearised at
r = 0 at its mean training speed). Where the data cannot show a value the
tool must say so: "the truth is inside the interval, or there is a warning".
"""

from pathlib import Path

import control
import numpy as np
import pytest

from workbench.experiments import excitation
from workbench.simulation import run as simulation
from workbench.errors import NotIdentifiableError
from workbench.identification import identify
from workbench.identification.quality.verdict import interval_caveats
from workbench.studies.synthetic import NonlinearShip, zigzag_log
from workbench.data.records import Log
from workbench.ship.vessels import PATROL

MEASURED = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "measured-zigzags"


def open_loop_log(g, a, duration=300.0, h=0.1, seed=0, noise_deg=0.05):
    """Heading of r' = g·δ − a·r under a 10° rudder zigzag in time, by python-control, with noise."""
    t = np.arange(int(duration / h)) * h
    delta = np.deg2rad(10.0) * np.sign(np.sin(2 * np.pi * t / 40.0) + 1e-9)
    psi = control.forced_response(control.tf([g], [1.0, a, 0.0]), t, delta).outputs
    rng = np.random.default_rng(seed)
    return Log(t, psi + np.deg2rad(noise_deg) * rng.standard_normal(t.size), delta)


def test_default_selects_second_order_on_a_second_order_ship_and_is_exact():
    _, log = simulation.run(PATROL, excitation.from_name("multisine", PATROL), 320.0, 0.02)
    r = identify(log)
    assert r.method == "auto" and r.structure == "second-order", r.selection["why"]
    for k in ("K", "T1", "T2", "T3"):
        assert getattr(r, k) == pytest.approx(getattr(PATROL, k), rel=1e-3)
    assert [row["structure"] for row in r.selection["rows"]][:3] == ["first-order", "nonlinear", "second-order"]


def test_first_order_fit_of_a_first_order_ship():
    log = open_loop_log(0.004, 0.05)
    r = identify(log, "first-order")
    assert r.K_over_T == pytest.approx(0.004, rel=0.01) and 1 / r.T1 == pytest.approx(0.05, rel=0.02)
    for name, truth in (("K/T1", 0.004), ("K", 0.08), ("T1", 20.0)):
        lo, hi = r.ci95[name]
        # inside, or the result says this parameter is not determined (a warning naming it)
        assert lo <= truth <= hi or any(name in w and "not determined" in w for w in r.warnings), \
            (name, r.ci95[name], r.warnings)


@pytest.mark.parametrize("guess_factor", [1.0, 1.4, 0.05, 40.0])
def test_first_order_search_from_a_guess_finds_the_whole_range_answer(guess_factor):
    """Started near a guess (right, a little off, or far off so the fallback must search the whole
    range), the fit lands on the same a = 1/T as the search over the whole range."""
    from workbench.identification.heading.first_order import fit_first_order

    log = open_loop_log(0.004, 0.05, noise_deg=0.2, seed=3)
    psi, delta = np.asarray(log.heading), np.asarray(log.rudder)
    whole = fit_first_order(psi, delta, 0.1, (0.0, 0.0))
    near = fit_first_order(psi, delta, 0.1, (0.0, 0.0), a_guess=guess_factor * whole.model.inv_T)
    assert near.model.inv_T == pytest.approx(whole.model.inv_T, rel=1e-6)
    assert near.model.K_over_T == pytest.approx(whole.model.K_over_T, rel=1e-6)


def test_integrator_limit_reports_only_k_over_t():
    # T = 10⁴ s on 300 s of data: only K/T is determined; say so, and its interval must hold the truth
    r = identify(open_loop_log(0.004, 1e-4, seed=1), "first-order")
    assert r.determined == ("K/T1",)
    assert any("only K/T is determined" in w for w in r.warnings)
    lo, hi = r.ci95["K/T1"]
    assert lo <= 0.004 <= hi and hi - lo < 0.05 * 0.004
    second = identify(open_loop_log(0.004, 1e-4, seed=1), "output-error")
    assert "T1" not in second.determined or second.T1 < 300.0


def test_directionally_unstable_ship_is_found_and_said():
    r = identify(open_loop_log(0.004, -0.01, duration=200.0, seed=2), "first-order")
    assert r.T1 == pytest.approx(-100.0, rel=0.05) and r.K_over_T == pytest.approx(0.004, rel=0.02)
    assert any("directionally unstable" in w for w in r.warnings)


def test_white_noise_rudder_gives_no_confident_model():
    rng = np.random.default_rng(0)
    t = np.arange(6000) * 0.1
    log = Log(t, np.cumsum(rng.standard_normal(t.size)) * 1e-3, np.deg2rad(10) * rng.standard_normal(t.size))
    r = identify(log)
    assert any("not determined" in w or "worse than its mean" in w or "noise floor" in w for w in r.warnings)


def test_constant_heading_with_a_moving_rudder_is_refused():
    t = np.arange(2000) * 0.1
    with pytest.raises(NotIdentifiableError, match="heading never changes"):
        identify(Log(t, np.full(t.size, 0.3), 0.1 * np.sin(t)))


@pytest.mark.parametrize("n1, angle", [(0.2, 10), (0.2, 20), (-0.3, 20), (1.0, 20)])
def test_nonlinear_zigzag_at_constant_speed_recovers_the_linearised_ship(n1, angle):
    # issue target: K/T and T of the linearised ship within 5 %, or the tool says T is not determined
    log, truth = zigzag_log(NonlinearShip(n1=n1, speed_loss=0.0), angle, duration_s=600, seed=2, wave_deg=0.0)
    r = identify(log)
    assert r.structure == "nonlinear", r.selection["why"]
    assert r.K_over_T == pytest.approx(truth["K_over_T"], rel=0.05)
    if "T1" in r.determined:
        assert r.model.n1_over_T == pytest.approx(truth["n1_over_T"], rel=0.05)
    else:
        assert any("not distinguishable from 0" in w for w in r.warnings)
    if n1 < 0:
        assert any("directionally unstable" in w for w in r.warnings)


def test_interval_covers_the_truth_or_there_is_a_warning():
    # random ships and zigzags with rate limit, speed loss, waves, 0.1° quantisation, 10 Hz
    rng = np.random.default_rng(7)
    misses, speed_warnings = [], 0
    for case in range(8):
        ship = NonlinearShip(K_prime=rng.uniform(1.5, 3.0), T_prime=rng.uniform(1.5, 3.5),
                             n1=float(rng.choice([-0.3, 0.1, 0.3, 1.0])), n3_prime=rng.uniform(3.0, 10.0),
                             speed_loss=rng.uniform(0.0, 3.0))
        log, truth = zigzag_log(ship, float(rng.choice([10.0, 20.0])), duration_s=500.0, seed=case,
                                wave_deg=rng.uniform(0.0, 0.4))
        r = identify(log)
        lo, hi = r.ci95["K/T1"]
        # a miss must come with a caveat on the intervals themselves (the verdict's), or the speed drop
        doubted = interval_caveats(r) or any("speed fell" in w for w in r.warnings)
        if not (lo <= truth["K_over_T"] <= hi) and not doubted:
            misses.append((case, r.structure, r.K_over_T, truth["K_over_T"]))
        speed_warnings += any("speed fell" in w for w in r.warnings) == (truth["speed_drop"] > 0.1)
    assert not misses, misses
    assert speed_warnings == 8  # the speed-drop warning appears exactly when the drop exceeds 10 %


@pytest.mark.skipif(not MEASURED.is_dir(), reason=f"measured zigzags not found at {MEASURED} "
                    "(they live beside the project, in ../shared/data)")
def test_measured_zigzags_default_at_least_as_good_as_first_order_with_the_right_sign():
    from workbench.data.logio import read_log_csv

    for path in sorted(MEASURED.glob("*.csv")):
        log = read_log_csv(path)
        r = identify(log)
        first = identify(log, "first-order")
        assert r.metrics["heading_fit_whole_percent"] >= first.metrics["heading_fit_whole_percent"] - 1e-9, path
        assert r.K_over_T > 0, path  # the README's rudder sign: positive rudder turns to starboard


def test_speed_column_gives_nondimensional_k_t_and_the_speed_drop(tmp_path):
    from workbench.data.logio import read_log_csv, write_log_csv

    log, truth = zigzag_log(NonlinearShip(speed_loss=3.0), 20.0, duration_s=400.0, seed=3)
    path = tmp_path / "zz.csv"
    write_log_csv(log, path)
    text = path.read_text().splitlines()
    header = [i for i, line in enumerate(text) if line.startswith("time_s")][0]
    text[header] += ",speed_mps"
    for i in range(header + 1, header + 1 + len(log.t)):  # the rows (the metadata line after them stays)
        text[i] += f",{log.speed[i - header - 1]:.4f}"
    path.write_text("\n".join(text) + "\n")
    back = read_log_csv(path)
    assert np.allclose(back.speed, log.speed, atol=1e-4)
    from workbench.identification import IdentifyOptions

    r = identify(back, options=IdentifyOptions(ship_length_m=100.0))
    s = r.metrics["speed"]
    assert s["speed_drop"] == pytest.approx(truth["speed_drop"], abs=0.02)
    assert s["K_prime"] == pytest.approx(r.K * 100.0 / s["speed_mean_mps"])
    assert (truth["speed_drop"] > 0.1) == any("speed fell" in w for w in r.warnings)
