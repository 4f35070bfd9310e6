"""The timed cases of ``bench``: zero-argument callables on one input, each beside its baseline."""

from __future__ import annotations

import io

import numpy as np


def simulation_cases(params=None, duration_s: float = 6000.0, dt: float = 0.02) -> dict:
    """ψ of one closed-loop run, two ways: ``"exact"`` (:func:`~workbench.simulation.exact.simulate_exact`)
    and ``"forced_response"`` (python-control on :func:`~workbench.ship.model.closed_loop`), same inputs
    (default: cargo, article sinusoid, 300 000 samples)."""
    import control

    from workbench.experiments.excitation import article_sinusoid
    from workbench.ship import model
    from workbench.ship.vessels import CARGO
    from workbench.simulation.exact import simulate_exact

    p = CARGO if params is None else params
    t = np.arange(int(round(duration_s / dt))) * dt
    psi_set = article_sinusoid(p).setpoint(t)
    u = np.vstack([psi_set, np.zeros_like(t), np.zeros_like(t)])
    sys = model.closed_loop(p)
    return {"exact": lambda: simulate_exact(p, t, psi_set).psi,
            "forced_response": lambda: control.forced_response(sys, T=t, U=u).outputs[0]}


def observer_cases(n: int = 300_000, dt: float = 0.02) -> dict:
    """Each observer and filter over one n-sample cargo log (the cargo preset under the default
    multisine, σψ = 0.05°, σδ = 0.1°; 300 000 samples = the article's 6000 s run)."""
    from workbench.experiments.excitation import default_excitation
    from workbench.observers.ekf import ekf_estimate
    from workbench.observers.eso import eso_estimate, rudder_rate
    from workbench.observers.svf import state_variable_filter
    from workbench.ship.vessels import CARGO
    from workbench.simulation import run as simulation

    sensor = simulation.SensorModel(heading_sigma_deg=0.05, rudder_sigma_deg=0.1, seed=0)
    _, log = simulation.run(CARGO, default_excitation(CARGO), n * dt, dt=dt, sensor=sensor)
    return {
        "eso_tustin": lambda: eso_estimate(log.heading, dt, 45.0, "tustin"),
        "eso_euler": lambda: eso_estimate(log.heading, dt, 45.0, "euler"),
        "rudder_rate": lambda: rudder_rate(log.rudder, dt, delta_cmd=log.rudder_cmd, T_m=CARGO.T_m),
        "svf_spline": lambda: state_variable_filter(log.heading, dt, 1.0),
        "svf_tustin": lambda: state_variable_filter(log.heading, dt, 1.0, discretisation="tustin"),
        "ekf_steady_state": lambda: ekf_estimate(log, CARGO),
    }


def read_log_cases(log) -> dict:
    """Reading ``log``'s CSV file held in memory: :func:`~workbench.data.logio.read_log_csv` and, as
    its baseline, a bare ``np.loadtxt`` of the same bytes (no checks, no line numbers)."""
    from workbench.data.logio import log_to_csv_bytes, read_log_csv

    data = log_to_csv_bytes(log, wrap_heading=True)
    return {
        "read_log_csv": lambda: read_log_csv(data),
        "np.loadtxt": lambda: np.loadtxt(io.BytesIO(data), delimiter=",", skiprows=1),
        "bytes": len(data),
    }
