"""Autopilots: closed-loop poles and the digital loop against python-control interconnections."""

import math

import control
import numpy as np
import pytest

from workbench.ship import autopilot as ap
from workbench.ship import model
from workbench.errors import InvalidParametersError, UnstableParametersError
from workbench.ship.gear import RudderLimits
from workbench.simulation.streaming import StepSimulator
from workbench.ship.vessels import CARGO, MARINER, PATROL


def _plant(p):
    """Rudder command → heading of plant + gear, from the python-control open loop."""
    return model.open_loop(p)[0, 0]


def _controllers(p, a):
    """(reference path, feedback path) of the controller as transfer functions, loop sign included."""
    s = control.tf("s")
    sign = math.copysign(1.0, p.K)
    ref = p.k_p + (a.k_i / s if a.has_integral else 0)
    fb = ref + (a.k_d * s / (a.T_f * s + 1) if a.has_derivative else 0)
    return sign * ref, sign * fb


@pytest.mark.parametrize("p", [CARGO, PATROL, MARINER], ids=lambda p: p.name)
def test_p_poles_are_the_models(p):
    """Truth: the poles of model.closed_loop, the P loop of Eq. 5 built as its own state space."""
    np.testing.assert_allclose(np.sort_complex(ap.closed_loop_poles(p)),
                               np.sort_complex(model.closed_loop(p).poles()), rtol=1e-10)


@pytest.mark.parametrize("p", [CARGO, PATROL, MARINER], ids=lambda p: p.name)
@pytest.mark.parametrize("kind", ["pd", "pid"])
@pytest.mark.filterwarnings("ignore:Badly conditioned filter coefficients")
def test_pd_pid_poles_match_a_feedback_interconnection(p, kind):
    """Truth: poles of control.feedback(C·G, 1), C the textbook PID with filtered derivative."""
    a = ap.suggested(p, kind)
    if a.k_d == 0:
        a = ap.Autopilot(kind, k_d=0.5 * p.T2, k_i=a.k_i, T_f=a.T_f)
    _, fb = _controllers(p, a)
    loop = control.feedback(fb * _plant(p), 1)
    ours = np.sort_complex(ap.closed_loop_poles(p, a))
    theirs = np.sort_complex(loop.poles())
    assert ours.size == theirs.size
    np.testing.assert_allclose(ours, theirs, rtol=1e-6, atol=1e-9)
    assert ap.is_stable(p, a)


def test_digital_pid_converges_to_the_continuous_loop_at_first_order():
    """Truth: forced_response of G·Cr/(1 + G·Cy) (derivative on the measurement); the digital
    loop (command held, backward-Euler filter) has an O(Δt) error, so halving Δt halves it."""
    p = PATROL
    a = ap.Autopilot("pid", k_d=0.15, k_i=0.05, T_f=0.1)
    ref, fb = _controllers(p, a)
    closed = control.feedback(_plant(p), fb) * ref
    t_end, step = 20.0, np.deg2rad(10.0)
    errors = []
    for dt in (0.02, 0.01):
        t = np.arange(int(round(t_end / dt)) + 1) * dt
        truth = control.forced_response(closed, T=t, U=np.full(t.size, step)).outputs
        sim = StepSimulator(p, dt, autopilot=a)
        psi = sim.step(t.size, psi_set=np.full(t.size, step)).psi
        errors.append(np.max(np.abs(psi - truth)))
    assert errors[0] < 0.02 * step
    assert 1.6 < errors[0] / errors[1] < 2.5


def test_anti_windup_cuts_the_overshoot_after_saturation():
    """Truth: the same PID without back-calculation (T_t = ∞) overshoots more after a 60° step
    that saturates a 3° rudder (Åström & Hägglund's windup example)."""
    p = CARGO
    base = ap.suggested(p, "pid")
    strong = ap.Autopilot("pid", k_d=base.k_d, k_i=0.0005, T_f=base.T_f)
    limits = RudderLimits(3.0, 2.3)
    overshoot = {}
    for name, a in (("aw", strong), ("none", ap.Autopilot("pid", strong.k_d, strong.k_i, strong.T_f, math.inf))):
        sim = StepSimulator(p, 0.1, limits=limits, autopilot=a)
        traj = sim.step(15000, psi_set=np.full(15000, np.deg2rad(60.0)))
        assert traj.saturated.any()
        overshoot[name] = np.rad2deg(traj.psi.max()) - 60.0
    assert overshoot["aw"] < 5.0 < 25.0 < overshoot["none"]


def test_unstable_controller_is_named_and_bad_gains_rejected():
    a = ap.Autopilot("pd", k_d=0.0)
    with pytest.raises(UnstableParametersError, match="PD autopilot is unstable"):
        ap.require_stable(CARGO.with_(k_p=30.0), a)
    with pytest.raises(InvalidParametersError, match="unknown controller"):
        ap.Autopilot("lqr")
    with pytest.raises(InvalidParametersError, match="k_i"):
        ap.Autopilot("pid", k_i=-1.0)
