"""What a Nomoto fit makes of a real hull: zigzag the 3-DOF KVLCC2, identify K, T1, T2, T3, compare.

The 3-DOF model (:mod:`workbench.ship.mmg`) loses speed, drifts and is
nonlinear; the identifiers see only its heading and rudder, as they would
see a ship's log. :func:`fit_hull` runs one zigzag, hands its log to an
identifier and reports the model it found beside the hull's own measures:
the held-out free-run fit of the identified model, the speed the hull lost
(which no constant-speed Nomoto model has), and K′ = K·L/U, T′ = T·U/L at
the approach speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.data.records import Log
from workbench.experiments import hull_manoeuvres
from workbench.ship import mmg


@dataclass(frozen=True)
class HullFit:
    """One zigzag of the hull and the Nomoto model identified from it."""

    log: Log
    result: object            # the IdentificationResult
    speed_ratio_min: float    # lowest speed / approach speed during the run
    K_prime: float            # K·L/U at the approach speed
    T_prime: float            # T·U/L (T = T1 + T2 − T3, or the first-order T)


def zigzag_log(ship: mmg.MMGShip, amplitude_deg: float, speed: float, duration_s: float,
               dt: float = 0.02) -> tuple[Log, hull_manoeuvres.Zigzag3DOF]:
    """The zigzag's log as a ship would record it: heading, rudder, rudder order, speed (no sensor noise)."""
    zz = hull_manoeuvres.zigzag(ship, amplitude_deg, speed, duration_s=duration_s, dt=dt)
    run = zz.run
    log = Log(t=run.t, heading=run.psi, rudder=run.delta, rudder_cmd=zz.order, speed=run.speed,
              meta={"source": f"{ship.name}, 3-DOF MMG, {amplitude_deg:g}/{amplitude_deg:g} zigzag",
                    "vessel": ship.name, "heading_sigma_deg": 0.0})
    return log, zz


def fit_hull(ship: mmg.MMGShip = mmg.KVLCC2_MODEL, amplitude_deg: float = 10.0, speed: float = 1.179,
             duration_s: float = 160.0, method: str = "auto", dt: float = 0.02) -> HullFit:
    """Zigzag ``ship``, identify its log with ``method``, and scale the result by the approach speed."""
    from workbench.identification import IdentifyOptions, identify

    log, _ = zigzag_log(ship, amplitude_deg, speed, duration_s, dt)
    result = identify(log, method, IdentifyOptions(ship_length_m=ship.L))
    T = result.T if np.isfinite(result.T) else result.T1
    return HullFit(log, result, float(np.min(log.speed) / speed), float(result.K * ship.L / speed),
                   float(T * speed / ship.L))
