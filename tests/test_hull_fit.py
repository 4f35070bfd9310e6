"""A Nomoto fit of the 3-DOF hull: the identified model against the hull it was fitted to.

Truth: the hull's own heading on the held-out part of its zigzag, and its own
speed record (the identifier must say that the speed fell).
"""

from __future__ import annotations

import numpy as np

from workbench.studies import hull_fit


def test_a_nomoto_model_of_the_tanker_follows_its_held_out_heading_and_says_the_speed_fell():
    fit = hull_fit.fit_hull(amplitude_deg=10.0, duration_s=120.0, dt=0.05)
    result = fit.result
    assert result.K > 0 and np.isfinite(fit.K_prime) and 1.0 < fit.K_prime < 4.0
    # The whole run (start and rudder offset fitted over the record) follows the hull closely; the
    # held-out part is scored on the run continued from the training part's start, so the constant-speed
    # model's drift while the hull slows counts against it (79 % here, 67 % on the default 10/10 run).
    assert result.metrics["heading_fit_whole_percent"] >= 85.0
    assert result.metrics["heading_fit_percent"] >= 70.0
    assert fit.speed_ratio_min < 0.9
    assert any("speed fell" in w for w in result.warnings)
