"""The default ``auto`` on long noisy closed-loop logs: decimation, selection, intervals, zigzag detection.

Truths: the vessel presets that generated each log through the closed-loop
simulator (rudder and rate limits on, sensor noise), analytic sinusoids for
the anti-alias filter, and the excitation that made each log for the zigzag
detector.
"""

import numpy as np
import pytest

from workbench.ship import autopilot
from workbench.experiments import excitation
from workbench.simulation import run as simulation
from workbench.identification import identify
from workbench.identification.heading.decimate import MAX_SAMPLES, MIN_SAMPLES, decimate_log, decimation_factor
from workbench.identification.quality.manoeuvre import is_zigzag
from workbench.studies.synthetic import NonlinearShip, zigzag_log
from workbench.data.records import Log
from workbench.ship.gear import RudderLimits
from workbench.ship.vessels import CARGO, PATROL
from workbench.ship.fleet import vessel_named


def closed_loop_log(params, duration_s, noise_deg, amplitude_deg=None, seed=0, kind="multisine"):
    part = vessel_named(params.name).particulars
    limits = RudderLimits(float(np.rad2deg(part.rudder_limit)), float(np.rad2deg(part.rudder_rate_limit)))
    exc = excitation.from_name(kind, params, amplitude_deg=amplitude_deg, seed=seed)
    sensor = simulation.SensorModel(heading_sigma_deg=noise_deg, rudder_sigma_deg=0.1, seed=seed)
    _, log = simulation.run(params, exc, duration_s, dt=0.02, sensor=sensor, limits=limits,
                            autopilot=autopilot.suggested(params, "P"), speed=part.speed_mps)
    return log


@pytest.mark.parametrize("params, duration, noise, amplitude", [(CARGO, 600.0, 0.2, 30.0), (PATROL, 900.0, 0.1, None)])
def test_auto_selects_second_order_with_intervals_covering_the_truth(params, duration, noise, amplitude):
    log = closed_loop_log(params, duration, noise, amplitude)
    r = identify(log)
    assert r.structure == "second-order", r.selection["why"]
    assert r.settings["decimation"]["factor"] > 1  # long enough to be fitted decimated
    for k in ("K", "T1", "T2", "T3"):
        lo, hi = r.ci95[k]
        assert lo <= getattr(params, k) <= hi, (k, lo, hi)
    lo, hi = r.ci95["T"]
    assert lo <= params.T1 + params.T2 - params.T3 <= hi
    assert "zigzag" not in r.metrics  # a multisine is no zigzag: no overshoots measured
    # The article's ESO (45 rad/s) cannot run on the decimated grid: no jerk overlay is drawn from it.
    assert r.overlay.r_ddot_target is None and "decimated" in str(r.settings.get("r_ddot_validation"))


def test_decimation_keeps_the_band_and_removes_what_would_alias():
    h, q = 0.02, 10
    t = np.arange(30_000) * h
    slow = np.sin(2 * np.pi * 0.05 * t + 0.3)           # far below the new Nyquist 2.5 Hz
    fast = np.sin(2 * np.pi * 4.0 * t)                 # above it: would alias to 1 Hz
    log = Log(t, slow + fast, slow.copy())
    d = decimate_log(log, q)
    assert np.allclose(d.t, t[::q])
    inner = slice(50, -50)  # away from the filter's edge transients
    assert np.max(np.abs(d.heading[inner] - slow[::q][inner])) < 1e-3  # slow kept in amplitude and phase
    assert np.max(np.abs(d.rudder[inner] - slow[::q][inner])) < 1e-3


def test_decimation_factor_follows_the_first_order_time_constant_within_sample_bounds():
    log = closed_loop_log(CARGO, 600.0, 0.2, 30.0)
    q, T = decimation_factor(log, 0.6)
    assert T == pytest.approx(CARGO.T1 + CARGO.T2 - CARGO.T3, rel=0.15)  # first-order T ≈ T1 + T2 − T3
    assert MIN_SAMPLES <= len(log) // q <= MAX_SAMPLES
    short = log.slice(0, 2 * MIN_SAMPLES - 1)
    assert decimation_factor(short, 0.6)[0] == 1  # short logs are fitted at their own rate


def test_zigzag_detected_only_on_zigzags():
    for angle in (10.0, 20.0):
        for n1 in (1, -1):
            log, _ = zigzag_log(NonlinearShip(n1=n1), angle, duration_s=500.0, seed=2)
            assert is_zigzag(log.heading, log.rudder), (angle, n1)
    for kind in ("multisine", "sinusoid", "steps", "rudder-steps"):
        log = closed_loop_log(CARGO, 900.0, 0.1, kind=kind)
        assert not is_zigzag(log.heading, log.rudder), kind
    log, _ = zigzag_log(NonlinearShip(), 20.0, duration_s=400.0, seed=1)
    assert identify(log).metrics["zigzag"]["measured"]
