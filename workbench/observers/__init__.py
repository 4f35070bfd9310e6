"""State estimation from heading and rudder logs.

``eso``: the article's extended state observer (Eq. 7–9, 18–20) and the
rudder channel; ``svf``: the state-variable filter of the consistent regression; ``ekf``: the Kalman estimate the
article compares it with (Table 4).
"""

from workbench.observers.ekf import EkfEstimate, HeadingEKF, ekf_estimate, kalman_model, steady_state_gain
from workbench.observers.eso import (EsoEstimate, ExtendedStateObserver, RudderRateEstimate, bandwidth_poles, eso_estimate, eso_gains, rudder_rate)
from workbench.observers.svf import state_variable_filter

__all__ = ["EkfEstimate", "HeadingEKF", "ekf_estimate", "kalman_model", "steady_state_gain",
           "EsoEstimate", "ExtendedStateObserver", "RudderRateEstimate", "bandwidth_poles",
           "eso_estimate", "eso_gains", "rudder_rate", "state_variable_filter", "bench_cases"]


def bench_cases(n: int = 300_000, dt: float = 0.02) -> dict:
    """Zero-argument callables running each observer over one n-sample cargo log, to time.

    The log is the cargo preset under the default multisine with σψ = 0.05°,
    σδ = 0.1° sensors (300 000 samples = the article's 6000 s run).
    """
    from workbench.simulation import run as simulation
    from workbench.experiments.excitation import default_excitation
    from workbench.ship.vessels import CARGO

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
