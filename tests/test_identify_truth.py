"""The default ``identify`` on the workbench's own ships: exact without noise, the true structure under noise.

Truths: the parameters that generated each log through the closed-loop
simulator (the vessel presets; a cargo ship with T2 = T3, whose pole and zero
cancel, as a true first-order ship). Noise-free logs are identified to
0.01 % with and without the steering gear's rate limit acting; under the
page's demo noise the likelihood selects the structure that made the log.
"""

import numpy as np
import pytest

from workbench.experiments import excitation
from workbench.identification import identify
from workbench.ship.gear import gear_params, RudderLimits
from workbench.ship.sensors import SensorModel
from workbench.ship.vessels import CARGO, PATROL
from workbench.simulation import run as simulation
from workbench.ship.fleet import vessel_named

NAMES = ("K", "T1", "T2", "T3")


def _log(params, duration, limits=None, amplitude=None, sigma_psi=0.0, sigma_delta=0.0, seed=0, dt=0.02):
    exc = excitation.from_name("multisine", params, amplitude_deg=amplitude, seed=seed)
    sensor = SensorModel(heading_sigma_deg=sigma_psi, rudder_sigma_deg=sigma_delta, seed=seed)
    return simulation.run(params, exc, duration, dt=dt, sensor=sensor, limits=limits)


@pytest.mark.parametrize("params, duration, limits, amplitude, rate_limited", [
    (PATROL, 320.0, None, None, False),
    (PATROL, 320.0, RudderLimits(35.0, 3.0), None, True),
    (CARGO, 1500.0, None, None, False),
    (CARGO, 1500.0, RudderLimits(35.0, 0.2), 30.0, True),  # 30° multisine: 0.24°/s at most
])
def test_noise_free_default_is_exact_with_and_without_active_rate_limits(params, duration, limits, amplitude,
                                                                          rate_limited):
    traj, log = _log(params, duration, limits, amplitude)
    assert bool(np.any(traj.rate_limited)) == rate_limited  # the case is what it says
    r = identify(log)
    assert r.structure == "second-order", r.selection["why"]
    assert r.settings["input"].startswith("measured rudder")  # the exact channel, no gear model in between
    for k in NAMES:
        assert getattr(r, k) == pytest.approx(getattr(params, k), rel=1e-4), k  # 0.01 %
    assert "a noise-free log: the estimate is exact" in r.settings["verdict"]


def test_the_command_drives_the_model_when_the_rudder_indicator_is_noisy():
    """The rudder noise's heading random walk (|K|·σδ·√(Δt·D)) is larger than the heading noise
    allows: the command through the gear, fitted at the full rate, drives the model."""
    limits = vessel_named("cargo").gear
    _, log = _log(CARGO, 1200.0, limits, 30.0, 0.2, 0.1, seed=3)
    r = identify(log)
    assert r.settings["input"].startswith("rudder_cmd through gear")
    # the gear the simulator ran: the SOLAS servo's lag stands in for the article's T_m
    assert r.settings["gear"]["T_m"] == pytest.approx(gear_params(CARGO, limits).T_m, rel=0.05)


@pytest.mark.parametrize("seed", [0, 8])
def test_demo_case_selects_second_order_and_the_intervals_cover_the_truth(seed):
    # seeds 0 and 8 are those the earlier fixed-margin rule lost to first-order
    _, log = _log(CARGO, 1200.0, vessel_named("cargo").gear, 30.0, 0.2, 0.1, seed=seed)
    r = identify(log)
    assert r.structure == "second-order", r.selection["why"]
    rows = {row["structure"]: row for row in r.selection["rows"]}
    assert rows["second-order"]["bic"] < rows["first-order"]["bic"] - 6.0
    for k in NAMES:
        lo, hi = r.ci95[k]
        assert lo <= getattr(CARGO, k) <= hi, (k, r.ci95[k])
    # one verdict, and no warning beside it that tells the user to prefer another structure
    assert r.selection["verdict"].startswith("second-order model, chosen by likelihood")
    assert not any("prefer the first-order" in w for w in r.warnings)


def test_true_first_order_ship_keeps_first_order():
    ship = CARGO.with_(T2=6.0, T3=6.0, name="cargo")  # pole and zero cancel: T·r' + r = K·δ with T = T1
    _, log = _log(ship, 1200.0, vessel_named("cargo").gear, 30.0, 0.2, 0.1, seed=1)
    r = identify(log)
    assert r.structure == "first-order", r.selection["why"]
    assert r.K == pytest.approx(ship.K, rel=0.02) and r.T1 == pytest.approx(ship.T1, rel=0.05)
    lo, hi = r.ci95["K"]
    assert lo <= ship.K <= hi


def test_nonlinear_mariner_selects_second_order_norrbin_and_its_linearisation():
    """The Mariner preset with a cubic yaw damping n3 = 2500 s² under ±1° open-loop rudder steps: the
    steady turn 3·n3·r² is up to 7 % of the linear damping, so the linear fits are a few per cent off;
    the second-order Norrbin structure recovers the linearisation (K, T1, T2, T3 at r = 0)."""
    from workbench.ship.vessels import MARINER

    ship = MARINER.with_(n3=2500.0, name="mariner")
    exc = excitation.from_name("rudder-steps", ship, amplitude_deg=1.0, seed=0)
    sensor = SensorModel(heading_sigma_deg=0.01, rudder_sigma_deg=0.005, seed=1)
    _, log = simulation.run(ship, exc, 3000.0, dt=0.2, sensor=sensor, limits=vessel_named("mariner").gear)
    r = identify(log)
    assert r.structure == "nonlinear-second-order", r.selection["why"]
    for k in ("K", "T1"):
        assert getattr(r, k) == pytest.approx(getattr(ship, k), rel=0.01), k  # issue target 4 %, aim 1 %
        lo, hi = r.ci95[k]
        assert lo <= getattr(ship, k) <= hi, (k, r.ci95[k])
    assert r.model.n3 == pytest.approx(2500.0, rel=0.1)
    linear = identify(log, "output-error")
    assert abs(linear.K / ship.K - 1) > 0.01  # the linear structure is measurably off on this log
