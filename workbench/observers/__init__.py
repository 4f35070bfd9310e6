"""State estimation from heading and rudder logs.

``eso``: the article's extended state observer (Eq. 7–9, 18–20), the rudder
channel and a state-variable filter; ``ekf``: the Kalman estimate the
article compares it with (Table 4).
"""

from .eso import (EsoEstimate, ExtendedStateObserver, RudderRateEstimate, bandwidth_poles,
                  eso_estimate, eso_gains, rudder_rate, state_variable_filter)

__all__ = ["EsoEstimate", "ExtendedStateObserver", "RudderRateEstimate", "bandwidth_poles",
           "eso_estimate", "eso_gains", "rudder_rate", "state_variable_filter"]
