"""The hull at the tab's speed: the sliders' K, T1, T2, T3 (valid at the preset's service speed)
rescaled through K′ = K·L/U and T′ = T·U/L (:func:`workbench.ship.speed.at_speed`), and the path
speed that goes with them.

The page's speed is in knots (``Settings.speed_kn``; None is the preset's service speed). A
slider cannot hold a service speed such as 7.7175 m/s = 15.002 kn exactly, so a speed within
half a slider step of it *is* the service speed: the preset then runs with its own constants,
unscaled.
"""

from __future__ import annotations

from workbench.ship.speed import SpeedScaling, at_speed
from workbench.ship.fleet import Vessel
from workbench.ship.vessels import NomotoParams

#: One knot, m/s (1852 m per hour).
KNOT_MPS = 1852.0 / 3600.0
#: Step of the page's speed slider, kn; half of it snaps to the service speed.
SPEED_STEP_KN = 0.1


def service_speed_kn(vessel: Vessel) -> float:
    """The vessel's service speed in knots."""
    return vessel.particulars.speed_mps / KNOT_MPS


def speed_mps(speed_kn: float | None, vessel: Vessel) -> float:
    """The forward speed the tab sails at, m/s."""
    service = service_speed_kn(vessel)
    if speed_kn is None or abs(speed_kn - service) < SPEED_STEP_KN / 2:
        return vessel.particulars.speed_mps
    return float(speed_kn) * KNOT_MPS


def scaling(params: NomotoParams, vessel: Vessel, speed_kn: float | None) -> SpeedScaling:
    """``params`` (at the service speed of ``vessel``) taken to the tab's speed."""
    return at_speed(params, speed_mps(speed_kn, vessel), vessel.particulars)


def sailing(params: NomotoParams, vessel: Vessel, speed_kn: float | None) -> NomotoParams:
    """The vessel the simulator integrates at the tab's speed (``params`` itself at the service speed)."""
    return scaling(params, vessel, speed_kn).params


def speed_markdown(params: NomotoParams, vessel: Vessel, speed_kn: float | None) -> str:
    """The Vessel tab's readout: U and L, the constants K′, T′ held, and the K, T they give at U."""
    scaled = scaling(params, vessel, speed_kn)
    b, p, length = scaled.base, scaled.params, scaled.length_m
    k_nd = b.K * length / scaled.base_speed_mps
    t_nd = b.T_first_order * scaled.base_speed_mps / length
    service = scaled.base_speed_mps / KNOT_MPS
    at = "the service speed" if scaled.ratio == 1.0 else f"U/U0 = {scaled.ratio:.4g}"
    return (f"**Speed** U = {scaled.speed_mps / KNOT_MPS:.3g} kn = {scaled.speed_mps:.4g} m/s ({at}; "
            f"service {service:.3g} kn), L = {length:.5g} m. Held: K′ = K·L/U = **{k_nd:.3g}**, "
            f"T′ = T·U/L = **{t_nd:.3g}**. At U: K = K′·U/L = **{p.K:.4g}** 1/s (slider {b.K:.4g}), "
            f"T1 = {p.T1:.4g} s, T2 = {p.T2:.4g} s, T3 = {p.T3:.4g} s, "
            f"T = T′·L/U = **{p.T_first_order:.4g}** s (slider {b.T_first_order:.4g})"
            + (f", n3 = {p.n3:.4g} s²" if p.n3 else "")
            + "; the ship's path runs at U. The gear and k_p are machinery: unchanged.")
