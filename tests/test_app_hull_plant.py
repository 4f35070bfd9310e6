"""With the 3-DOF hull as the true ship the page's linear loop is the hull's own (real viser server,
no browser): the Loop tab's poles, the ESO's true disturbance and the Kalman filter read the hull's
linearisation at the tab's speed. Truths: the hull's Jacobian (:func:`workbench.ship.linearised.linearise`)
scaled by K′ = K·L/U, T′ = T·U/L (independent of the page's speed code), and the hull's own yaw: on
half-degree rudder steps its linear model leaves almost nothing unexplained."""

from __future__ import annotations

import math

import numpy as np
import pytest

from workbench.ship import autopilot as ap
from workbench.ship import hulls
from workbench.ship.linearised import linearise
from workbench.ship.model import format_poles, unexplained_yaw
from workbench.ship.speed import at_speed
from workbench.ship.vessels import PARTICULARS

KNOT = 1852.0 / 3600.0


def _hull_tab(session, **changes):
    session.set_preset("mariner")
    session.configure(true_ship="3-DOF hull", **changes)
    return session.live


def test_the_loop_tab_shows_the_hulls_own_linear_loop(session):
    live = _hull_tab(session, speed_kn=10.0)
    plant = live.plant
    # truth: the Jacobian at the service speed, carried to 10 kn by K′, T′ (the hull is non-dimensional)
    service = linearise(hulls.MarinerHull())
    scaled = at_speed(service.nomoto(1.0, 0.1, "mariner"), 10.0 * KNOT, PARTICULARS["mariner"]).params
    for name in ("K", "T1", "T2", "T3"):
        assert getattr(plant, name) == pytest.approx(getattr(scaled, name), rel=1e-5), name
    assert plant.T_m == session.settings.limits().servo_lag_s or plant.T_m == live.params.T_m
    assert plant.k_p == live.params.k_p
    # not the preset's constants: Fossen's T2 7.8 s is the hull's 7.763 s only to 0.5 %
    assert abs(plant.T2 - live.params.T2) > 1e-3 * live.params.T2
    # what the Loop tab draws (poles text, root locus and margins read the same plant)
    shown, _, _ = session.page._teach
    assert shown == plant
    assert format_poles(ap.closed_loop_poles(plant, session.settings.autopilot())) in session.controls.poles.content
    assert np.allclose(np.sort_complex(live.sim.poles), np.sort_complex(ap.closed_loop_poles(plant, ap.P)))


def test_the_nomoto_ship_keeps_the_presets_loop(session):
    session.set_preset("mariner")
    shown, _, _ = session.page._teach
    assert shown.T2 == 7.8 and session.live.plant.T2 == 7.8


def _straight_rudder(hull):
    """The rudder of the hull's straight course (r = 0), by its own root-finding: the Mariner's asymmetry
    terms (Y, N at δ = 0) need about −1.1°."""
    from scipy.optimize import fsolve

    def residual(z):
        acc = hull.accelerations(0.0, z[0], 0.0, z[1])
        return [acc[1], acc[2] * hull.length_m]
    return float(fsolve(residual, [0.0, 0.0], xtol=1e-14)[1])


def test_the_true_disturbance_is_read_with_the_hulls_model(session):
    """Rudder steps of ±0.5° open loop about the straight course (a wind offset of the straight-course
    rudder cancels the Mariner's asymmetry): the hull's r''' is what its linear model predicts from
    r, r', δ, δ' (the wind offset and the asymmetry cancel) to within 25 % of the rudder term θ4·0.5°,
    whatever the sliders' K says; the frame hands the ESO view that same plant."""
    trim = _straight_rudder(hulls.MarinerHull())
    live = _hull_tab(session, excitation="rudder-steps", amplitude_deg=0.5, period_s=200.0,
                     disturbance_deg=math.degrees(trim))
    session.controls.vessel["K"].value = 1.5 * session.params.K  # the sliders' K: the hull keeps its own
    session._apply_vessel_sliders()
    assert live.params.K == pytest.approx(1.5 * 0.185) and live.plant.K == pytest.approx(0.18499, rel=1e-4)
    session.advance(int(400.0 / session.dt))
    h = live.history
    n = int(350.0 / session.dt)
    columns = {k: h.column(k)[-n:].astype(float) for k in ("r_ddot", "r_dot", "r", "delta", "delta_dot", "disturbance")}
    plant = live.plant
    expected = unexplained_yaw(plant, columns["r_ddot"], columns["r_dot"], columns["r"], columns["delta"],
                               columns["delta_dot"])
    scale = abs(plant.theta[3]) * math.radians(0.5)
    # the recorded one is the same (to the float32 history's rounding of r, r', δ)
    assert np.max(np.abs(columns["disturbance"] - expected)) < 1e-3 * scale
    quiet = np.abs(columns["delta_dot"]) < 1e-6  # away from the rudder's moves (r'' is differenced there)
    assert quiet.mean() > 0.5
    # the hull's nonlinearity: at r′ ≈ 0.03 its r after a step is 3 % off the linear model's
    # (tests/test_linearised.py); r''' here, at the end of 350 s of steps, is up to 19 % off
    assert np.max(np.abs(expected[quiet])) < 0.25 * scale
    # the sliders' K (1.5 times the hull's) is not the hull's: read with it the residual is several times larger
    sliders = unexplained_yaw(live.params, columns["r_ddot"], columns["r_dot"], columns["r"], columns["delta"],
                              columns["delta_dot"])
    assert np.max(np.abs(sliders[quiet])) > 2 * np.max(np.abs(expected[quiet]))
    from workbench.app.state.frames import build_frame

    with session.lock:
        session.urgent = True
        session.stale.add("observer")
        assert build_frame(session, session.settings).params == plant


def test_the_kalman_filter_runs_on_the_hulls_model(session, monkeypatch):
    from workbench.app.state import live as live_module

    live = _hull_tab(session, excitation="zigzag", amplitude_deg=10.0)
    session.advance(2000)
    seen = []
    real = live_module.ekf_estimate
    monkeypatch.setattr(live_module, "ekf_estimate", lambda log, params, **kw: seen.append(params) or real(log, params, **kw))
    assert live.ekf_columns(1500, tick=0, every=1)
    assert seen == [live.plant] and seen[0].name.startswith("Mariner")
