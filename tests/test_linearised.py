"""The hull's own linear steering model (:mod:`workbench.ship.linearised`). Truths: scipy's ss2tf and
python-control's ss2tf on the same state-space; the nonlinear hull's own response to a small rudder
step (solve_ivp at rtol 1e-10); the Mariner's published Nomoto constants (Fossen's handbook, the preset)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

from workbench.ship import hulls
from workbench.ship.linearised import linearise
from workbench.ship.model import yaw_rate_polynomials
from workbench.ship.vessels import MARINER

HULLS = {"mariner": hulls.MarinerHull(), "kvlcc2": hulls.kvlcc2(), "kvlcc2 slow": hulls.kvlcc2(5.0)}


def _monic(num, den):
    return np.asarray(num) / den[0], np.asarray(den) / den[0]


@pytest.mark.parametrize("key", HULLS)
def test_the_nomoto_constants_are_the_state_spaces_transfer_function(key):
    import control

    lin = linearise(HULLS[key])
    num, den = _monic(*yaw_rate_polynomials(lin.K, lin.T1, lin.T2, lin.T3, lin.n1))
    ref_num, ref_den = signal.ss2tf(lin.A, lin.B.reshape(2, 1), [[0.0, 1.0]], [[0.0]])
    ref_num, ref_den = _monic(np.trim_zeros(ref_num[0], "f"), ref_den)
    assert np.allclose(num, ref_num, rtol=1e-9, atol=0) and np.allclose(den, ref_den, rtol=1e-9, atol=1e-18)
    tf = control.ss2tf(control.ss(lin.A, lin.B.reshape(2, 1), [[0.0, 1.0]], [[0.0]]))
    c_num, c_den = _monic(np.trim_zeros(np.ravel(tf.num[0][0]), "f"), np.ravel(tf.den[0][0]))
    assert np.allclose(num, c_num, rtol=1e-9) and np.allclose(den, c_den, rtol=1e-9, atol=1e-18)
    # the poles: −1/T1, −1/T2 for a stable hull, the roots of T1·T2·s² + (T1 + T2)·s − 1 for an unstable one
    nomoto = [-1 / lin.T1, -1 / lin.T2] if lin.n1 == 1 else np.roots([lin.T1 * lin.T2, lin.T1 + lin.T2, -1]).real
    assert np.allclose(sorted(lin.poles.real), sorted(nomoto), rtol=1e-6)


@pytest.mark.parametrize("key", HULLS)
def test_the_surge_does_not_enter_the_small_signal_steering(key):
    """The three-state Jacobian (u, v, r) by its own central differences has the two-state r/δ."""
    hull = HULLS[key]
    steps = (1e-6 * hull.speed, 1e-6 * hull.speed, 1e-6 * hull.speed / hull.length_m, 1e-6)
    columns = []
    for j, h in enumerate(steps):
        x = np.zeros(4)
        x[j] = h
        columns.append((np.array(hull.accelerations(*x)) - np.array(hull.accelerations(*-x))) / (2 * h))
    jac = np.array(columns).T
    num3, den3 = signal.ss2tf(jac[:, :3], jac[:, 3:], [[0.0, 0.0, 1.0]], [[0.0]])
    lin = linearise(hull)
    num2, den2 = signal.ss2tf(lin.A, lin.B.reshape(2, 1), [[0.0, 1.0]], [[0.0]])
    # the surge pole cancels: evaluate both on the steering band, 0.001–1 rad/s
    s = 1j * np.logspace(-3, 0, 40)
    g3, g2 = np.polyval(num3[0], s) / np.polyval(den3, s), np.polyval(num2[0], s) / np.polyval(den2, s)
    assert np.max(np.abs(g3 - g2) / np.abs(g2)) < 1e-5


def _trim(hull):
    """(v, δ) of the hull's straight course (r = 0): the Mariner's asymmetry terms need ~1.1° of rudder."""
    def residual(z):
        acc = hull.accelerations(0.0, z[0], 0.0, z[1])
        return [acc[1], acc[2] * hull.length_m]
    return fsolve(residual, [0.0, 0.0], xtol=1e-14)


def _yaw_rate(hull, delta, t, v0):
    sol = solve_ivp(lambda _, x: hull.accelerations(x[0], x[1], x[2], delta), (0.0, t[-1]), [0.0, v0, 0.0],
                    t_eval=t, method="DOP853", rtol=1e-10, atol=1e-12)
    return sol.y[2]


@pytest.mark.parametrize("key, side, tol", [("mariner", 0, 0.03), ("kvlcc2", 1, 0.01), ("kvlcc2", 0, 0.30)])
def test_a_half_degree_rudder_step_follows_the_linear_model(key, side, tol):
    """From its straight course the hull's r after a 0.5° step (nonlinear, surge free to fall) against the
    linear model's: within 3 % of the response's peak for the Mariner (central slopes), 1 % for the
    KVLCC2 with the one-sided slopes of a starboard turn; its central slopes average the rudder's two
    flow-straightening factors and are ~24 % off a one-sided step (the bound 30 % says that)."""
    hull = HULLS[key]
    lin = linearise(hull, side)
    t = np.linspace(0.0, 300.0, 601)
    v0, trim = _trim(hull)
    step = math.radians(0.5)
    r = _yaw_rate(hull, trim + step, t, v0) - _yaw_rate(hull, trim, t, v0)
    _, r_lin, _ = signal.lsim((lin.A, lin.B.reshape(2, 1), [[0.0, 1.0]], [[0.0]]), np.full_like(t, step), t)
    error = np.max(np.abs(r - r_lin)) / np.max(np.abs(r_lin))
    assert error < tol
    if side == 0 and key == "kvlcc2":
        assert error > 0.1  # the averaged model is not the one-sided step's: the test can tell them apart


def test_the_mariners_linearisation_is_the_presets_nomoto_model():
    """The preset cites Fossen's handbook K 0.185 1/s, T1 118 s, T2 7.8 s, T3 18.5 s; the hull's own
    Jacobian gives 0.18499, 117.98, 7.763, 18.53 (T2 0.5 % below, the rest within 0.2 %)."""
    lin = linearise(HULLS["mariner"])
    assert lin.n1 == 1.0 and lin.stable
    for name, tol in (("K", 2e-3), ("T1", 2e-3), ("T2", 6e-3), ("T3", 2e-3)):
        assert getattr(lin, name) == pytest.approx(getattr(MARINER, name), rel=tol), name


def test_the_kvlcc2_is_directionally_unstable_in_nomotos_form():
    """Its straight-ahead yaw is slightly unstable (an eigenvalue of A > 0): n1 = −1 with T1, T2 > 0; at another speed K′ = K·L/U and T′ = T·U/L hold (the MMG
    coefficients are non-dimensional and the propeller keeps its advance ratio)."""
    fast, slow = linearise(HULLS["kvlcc2"]), linearise(HULLS["kvlcc2 slow"])
    assert fast.n1 == -1.0 and not fast.stable and fast.T1 > 0 and fast.T2 > 0
    ratio = slow.speed / fast.speed
    assert slow.K == pytest.approx(fast.K * ratio, rel=1e-5)
    for name in ("T1", "T2", "T3"):
        assert getattr(slow, name) == pytest.approx(getattr(fast, name) / ratio, rel=1e-5), name
