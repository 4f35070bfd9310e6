"""The steering loop's equations: Eq. 1 for r'' and its linear python-control systems (Eq. 1, 3, 5).

State ``x = [ψ, r, r', δ]`` (rad, rad/s, rad/s², rad), with the Nomoto plant
(Eq. 1, corrected, method.md §1, with the optional Norrbin/Bech manoeuvring
term H)::

    T1·T2·r'' + (T1+T2)·r' + H(r) = K·(δ + δ0 + T3·δ'),    H(r) = n1·r + n3·r³

H(r) = r (n1 = 1, n3 = 0) is the article's linear model. This is Norrbin's
normalisation; Bech's form writes K·H_B(r) with H_B = H/K, the inverse of
the steady spiral curve δ = H(r)/K. :func:`r_ddot` is the one place Eq. 1 is
solved for r''; the linear systems below linearise H about r = 0 (slope n1),
which is exact for the linear model. Then the steering gear (Eq. 3)
``T_m·δ' = δ_c − δ`` and, in closed loop, the autopilot (Eq. 5) ``δ_c = sign(K)·k_p·(ψ_set − (ψ + n_ψ))``.

This module is the one home of the plant's transfer function
(:func:`yaw_rate_polynomials`, :func:`rudder_to_yaw_rate`, :func:`first_order_approximation`)
and state space; the closed loop's poles and stability limit, for every
autopilot, are in :mod:`workbench.ship.autopilot`.

Closed-loop inputs ``u = [ψ_set, n_ψ, δ0]``: the heading set-point, the
heading-sensor error the autopilot sees, and a rudder bias (a constant yaw
moment expressed as an equivalent rudder angle). Outputs ``OUTPUTS``: the
state, then ψ''' (= r''), δ' and δ_c.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from workbench.ship.vessels import NomotoParams

if TYPE_CHECKING:  # python-control (and the matplotlib it loads) only where a system is built
    import control

#: Names of the state vector entries.
STATES = ("psi", "r", "r_dot", "delta")
#: Names of the closed-loop inputs.
CLOSED_LOOP_INPUTS = ("psi_set", "psi_noise", "delta_bias")
#: Names of the outputs of :func:`closed_loop` and :func:`open_loop`.
OUTPUTS = ("psi", "r", "r_dot", "delta", "r_ddot", "delta_dot", "delta_cmd")


def manoeuvring_term(p: NomotoParams, r):
    """H(r) = n1·r + n3·r³, rad/s (Norrbin; H(r) = r for the linear model)."""
    return p.n1 * r + p.n3 * r * r * r


def r_ddot(p: NomotoParams, r, r_dot, delta, delta_dot, delta_bias=0.0):
    """Eq. 1 solved for r'' (= ψ'''), rad/s³, for scalars or arrays.

    r'' = [K·(δ + δ0 + T3·δ') − H(r) − (T1+T2)·r'] / (T1·T2), with δ0 the
    rudder-equivalent disturbance (a yaw moment divided by the rudder's).
    """
    return (p.K * (delta + delta_bias + p.T3 * delta_dot) - manoeuvring_term(p, r)
            - (p.T1 + p.T2) * r_dot) / (p.T1 * p.T2)


def plant_matrices(p: NomotoParams):
    """Rows of the plant+gear dynamics, as functions of (x, δ_c, δ0).

    Returned as (A_x, b_cmd, b_bias): ``x' = A_x·x + b_cmd·δ_c + b_bias·δ0``,
    H linearised about r = 0 (H'(0) = n1).
    """
    tt = p.T1 * p.T2
    a = np.zeros((4, 4))
    a[0, 1] = 1.0
    a[1, 2] = 1.0
    # r'' = [K·δ + K·T3·(δ_c − δ)/T_m + K·δ0 − n1·r − (T1+T2)·r'] / (T1·T2)
    a[2, 1] = -p.n1 / tt
    a[2, 2] = -(p.T1 + p.T2) / tt
    a[2, 3] = p.K * (1.0 - p.T3 / p.T_m) / tt
    a[3, 3] = -1.0 / p.T_m
    b_cmd = np.array([0.0, 0.0, p.K * p.T3 / (p.T_m * tt), 1.0 / p.T_m])
    b_bias = np.array([0.0, 0.0, p.K / tt, 0.0])
    return a, b_cmd, b_bias


def system_name(p: NomotoParams, what: str) -> str:
    """A python-control system name for ``p`` (which refuses '.': a vessel at 5.144 m/s is named
    ``… 5,144 m/s``)."""
    return f"{p.name.replace('.', ',')}_{what}"


def open_loop(p: NomotoParams) -> control.StateSpace:
    """Plant + steering gear, inputs ``[δ_c, δ0]``, outputs ``OUTPUTS``.

    The autopilot is absent, so ``delta_cmd`` is the input itself.
    """
    a, b_cmd, b_bias = plant_matrices(p)
    b = np.column_stack([b_cmd, b_bias])
    c = np.vstack([np.eye(4), a[2], a[3], np.zeros(4)])
    d = np.zeros((7, 2))
    d[4] = b[2]
    d[5] = b[3]
    d[6, 0] = 1.0
    import control

    return control.ss(a, b, c, d, inputs=["delta_cmd", "delta_bias"], outputs=list(OUTPUTS),
                      states=list(STATES), name=system_name(p, "open_loop"))


def closed_loop(p: NomotoParams) -> control.StateSpace:
    """Plant + gear + P autopilot, inputs ``CLOSED_LOOP_INPUTS``, outputs ``OUTPUTS``."""
    a, b_cmd, b_bias = plant_matrices(p)
    g = p.loop_gain
    # δ_c = g·(ψ_set − ψ − n_ψ)
    k_cmd = np.array([-g, 0.0, 0.0, 0.0])
    a_cl = a + np.outer(b_cmd, k_cmd)
    b_cl = np.column_stack([g * b_cmd, -g * b_cmd, b_bias])
    c = np.vstack([np.eye(4), a_cl[2], a_cl[3], k_cmd])
    d = np.zeros((7, 3))
    d[4] = b_cl[2]
    d[5] = b_cl[3]
    d[6] = [g, -g, 0.0]
    import control

    return control.ss(a_cl, b_cl, c, d, inputs=list(CLOSED_LOOP_INPUTS), outputs=list(OUTPUTS),
                      states=list(STATES), name=system_name(p, "closed_loop"))


def yaw_rate_polynomials(K: float, T1: float, T2: float, T3: float, n1: float = 1.0):
    """(numerator, denominator) of r/δ = K·(1 + T3·s) / (T1·T2·s² + (T1+T2)·s + n1), highest power first.

    Eq. 1 with H linearised about r = 0 (slope n1); for the linear model (n1 = 1)
    the denominator is (1 + T1·s)(1 + T2·s). n1 < 0 is a directionally
    unstable ship: one pole in the right half-plane.
    """
    return np.array([K * T3, K]), np.array([T1 * T2, T1 + T2, n1])


def rudder_to_yaw_rate(p: NomotoParams) -> control.TransferFunction:
    """Eq. 1 as a python-control transfer function r/δ (:func:`yaw_rate_polynomials`)."""
    import control

    num, den = yaw_rate_polynomials(p.K, p.T1, p.T2, p.T3, p.n1)
    return control.tf(num, den, inputs="delta", outputs="r", name=system_name(p, "nomoto"))


def plant_poles(p: NomotoParams) -> np.ndarray:
    """Poles of r/δ, 1/s, sorted by real part (the ship alone, without gear or autopilot)."""
    poles = np.roots(yaw_rate_polynomials(p.K, p.T1, p.T2, p.T3, p.n1)[1]).astype(complex)
    return poles[np.argsort(poles.real)]


def first_order_approximation(p: NomotoParams) -> tuple[float, float]:
    """(K, T) of Nomoto's first-order r/δ ≈ K/(1 + T·s): the low-frequency expansion of Eq. 1.

    K(1 + T3·s)/(n1·(1 + (T1+T2)/n1·s + …)) ≈ (K/n1)/(1 + ((T1+T2)/n1 − T3)·s): for
    the linear model that is the familiar T = T1 + T2 − T3. T < 0 (n1 < 0, or T3
    beyond T1 + T2) is a first-order pole in the right half-plane.
    """
    return p.K / p.n1, (p.T1 + p.T2) / p.n1 - p.T3


def format_poles(poles) -> str:
    """Poles as ``-0.206, -0.011±0.011j`` (one entry per conjugate pair)."""
    out = []
    for z in poles:
        if abs(z.imag) < 1e-12:
            out.append(f"{z.real:.4g}")
        elif z.imag > 0:
            out.append(f"{z.real:.4g}±{z.imag:.4g}j")
    return ", ".join(out)


def unexplained_yaw(p: NomotoParams, r_ddot_value, r_dot, r, delta, delta_dot):
    """ψ''' − (θ1·r' + θ2·r + θ3·δ' + θ4·δ): what the linear rudder model of Eq. 29 leaves over, rad/s³.

    On the true states this is the lumped disturbance [K·δ_e + r − H(r)]/(T1·T2)
    (a yaw disturbance δ_e and the nonlinear manoeuvring term); on an ESO's
    [z4, z3, z2] and the rudder it is the observer's estimate of it.
    """
    th = p.theta
    return r_ddot_value - (th[0] * r_dot + th[1] * r + th[2] * delta_dot + th[3] * delta)



def lumped_disturbance(p: NomotoParams, r, delta_env):
    """The true lumped disturbance [K·δ_e + r − H(r)]/(T1·T2), rad/s³, from the yaw rate and the
    rudder-equivalent disturbance δ_e (equal to :func:`unexplained_yaw` on the true states)."""
    return (p.K * delta_env + r - manoeuvring_term(p, r)) / (p.T1 * p.T2)
