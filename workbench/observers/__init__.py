"""State estimation from heading and rudder logs.

``eso``: the article's extended state observer (Eq. 7–9, 18–20), the rudder
channel and a state-variable filter; ``ekf``: the Kalman estimate the
article compares it with (Table 4).
"""

from .ekf import EkfEstimate, HeadingEKF, ekf_estimate, kalman_model, steady_state_gain
from .eso import (EsoEstimate, ExtendedStateObserver, RudderRateEstimate, bandwidth_poles,
                  eso_estimate, eso_gains, rudder_rate, state_variable_filter)

__all__ = ["EkfEstimate", "HeadingEKF", "ekf_estimate", "kalman_model", "steady_state_gain",
           "EsoEstimate", "ExtendedStateObserver", "RudderRateEstimate", "bandwidth_poles",
           "eso_estimate", "eso_gains", "rudder_rate", "state_variable_filter"]
