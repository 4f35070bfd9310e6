"""Linear extended state observer on the heading chain (article Eq. 7–9, 18–20).

The observer estimates the heading and its first three derivatives from the
measured heading alone (method.md §3)::

    z1' = z2 + l1·e,  z2' = z3 + l2·e,  z3' = z4 + l3·e,  z4' = l4·e,   e = ψ_meas − z1

so ``z = [ψ, ψ', ψ'', ψ''']`` and z4 is the extended state f = ψ''', the
target of the regression Eq. 29. The gains place the roots of
``s⁴ + l1 s³ + l2 s² + l3 s + l4`` (Eq. 19–20); with all four at −ω0 (the
bandwidth form) ω0 = 45 rad/s gives the article's Table 3 gains.

Each estimate is a linear filter of the measurement,
``z_i = l_i·s^(i−1)·(s^(4−i) + ...)/P(s)·ψ_meas``, discretised either by the
trapezoidal rule (``"tustin"``, default) or by forward Euler (``"euler"``,
the article's Eq. 11–13) and run as second-order sections, so a 300 000
sample log costs a few milliseconds and a live stream can continue chunk by
chunk from the filter state.

Also here: :func:`rudder_rate` (δ' for Eq. 29, from the gear model Eq. 3 or
a second-order observer on measured δ). The consistent alternative to the
observer, one common filter on ψ and δ, is :mod:`workbench.observers.svf`.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import numpy as np
from scipy import signal

from workbench.errors import InvalidParametersError, LogFormatError

try:  # the C loop that signal.sosfilt runs once it has checked and reshaped its inputs
    from scipy.signal._sosfilt import _sosfilt as _sos_kernel
except ImportError:  # another SciPy layout: the public function does the same, checks included
    _sos_kernel = None
from workbench.observers import DISCRETISATIONS
from workbench.data.checks import finite_series, positive

_REJECTED = {
    "zoh": "zero-order hold treats the measured heading as a staircase; at ω0 = 45 rad/s, "
           "Δt = 0.02 s its ψ''' estimate has a relative RMSE of about 5e4 (useless)",
    "foh": "first-order hold gave a relative ψ''' RMSE of about 3 at ω0 = 45 rad/s, Δt = 0.02 s",
}


# ----------------------------------------------------------------------------- gains

def bandwidth_poles(omega0: float) -> np.ndarray:
    """Four observer poles at −ω0 (the bandwidth parametrisation), 1/s."""
    omega0 = positive("omega0", omega0)
    return np.full(4, -omega0)


def eso_gains(poles) -> np.ndarray:
    """Gains ``[l1, l2, l3, l4]`` whose characteristic polynomial has roots ``poles`` (Eq. 20).

    ``s⁴ + l1 s³ + l2 s² + l3 s + l4 = Π(s − λi)``. The poles must be finite,
    have negative real parts, and complex ones must come in conjugate pairs
    (so the gains are real).

    Examples
    --------
    >>> eso_gains(bandwidth_poles(45.0))   # article Table 3
    array([    180.,   12150.,  364500., 4100625.])
    """
    return _gains_from_poles(poles, order=4)


def _gains_from_poles(poles, order: int) -> np.ndarray:
    lam = np.atleast_1d(np.asarray(poles, dtype=complex))
    if lam.shape != (order,):
        raise InvalidParametersError(f"an order-{order} observer needs {order} poles, got {lam.size}")
    if not np.all(np.isfinite(lam)):
        raise InvalidParametersError(f"observer poles must be finite, got {lam}")
    if np.any(lam.real >= 0):
        raise InvalidParametersError(
            f"observer poles must have negative real parts (Eq. 20), got {_fmt(lam[lam.real >= 0])}")
    coeffs = np.poly(lam)
    scale = np.abs(coeffs).max()
    if np.abs(coeffs.imag).max() > 1e-9 * scale:
        raise InvalidParametersError(
            f"complex observer poles must come in conjugate pairs, got {_fmt(lam)}")
    return coeffs.real[1:].copy()


def _poles_from_gains(gains: np.ndarray) -> np.ndarray:
    """Roots of ``s^n + l1 s^(n-1) + ...``; exact for the bandwidth form.

    Root finding loses half the digits on a repeated root, so gains of the
    form binom(n, i)·ω0^i are recognised and given their exact poles.
    """
    n = gains.size
    omega0 = gains[0] / n
    bandwidth = np.array([comb(n, i) * omega0 ** i for i in range(1, n + 1)])
    if omega0 > 0 and np.allclose(gains, bandwidth, rtol=1e-12, atol=0):
        return np.full(n, -omega0)
    return np.roots(np.concatenate([[1.0], gains]))


def _observer_gains(gains, order: int) -> tuple[np.ndarray, np.ndarray]:
    """(gains, poles) from a bandwidth ω0 (scalar) or an explicit gain vector."""
    g = np.asarray(gains, dtype=float)
    if g.ndim == 0:
        poles = np.full(order, -positive("omega0", float(g)))
        return _gains_from_poles(poles, order), poles
    if g.shape != (order,) or not np.all(np.isfinite(g)):
        raise InvalidParametersError(
            f"observer gains must be a bandwidth ω0 or {order} finite numbers, got {gains!r}")
    poles = _poles_from_gains(g)
    if np.any(poles.real >= 0):
        raise InvalidParametersError(
            f"gains {g.tolist()} put observer poles at {_fmt(poles)}: not all in the left half plane")
    return g, poles


# ----------------------------------------------------------------------------- discretisation

def _check_discretisation(name: str) -> str:
    key = str(name).lower()
    if key in _REJECTED:
        raise InvalidParametersError(
            f"{key!r} discretisation is not offered: {_REJECTED[key]}; use 'tustin' or 'euler'")
    if key not in DISCRETISATIONS:
        raise InvalidParametersError(f"unknown discretisation {name!r}; choose 'tustin' or 'euler'")
    return key


def _discrete_poles(poles: np.ndarray, dt: float, method: str) -> np.ndarray:
    if method == "euler":
        return 1.0 + poles * dt
    return (1.0 + poles * dt / 2) / (1.0 - poles * dt / 2)


def _require_discrete_stable(poles: np.ndarray, dt: float, method: str):
    """Forward Euler maps λ to 1 + λΔt: stable only inside the circle |1 + λΔt| < 1."""
    rho = np.abs(_discrete_poles(poles, dt, method))
    if np.any(rho >= 1.0):
        worst = poles[np.argmax(rho)]
        raise InvalidParametersError(
            f"forward Euler observer is unstable at Δt = {dt:g} s: pole {_fmt([worst])} maps to "
            f"|1 + λΔt| = {rho.max():.3g} ≥ 1. Every pole needs |1 + λΔt| < 1, i.e. ω0·Δt < 2 "
            f"for the bandwidth form (here max |λ|·Δt = {np.abs(poles).max() * dt:.3g}); "
            f"use 'tustin' or a smaller Δt")


def _chain_sections(gains: np.ndarray, poles: np.ndarray, dt: float, method: str) -> list:
    """Second-order sections of ψ_meas → z_i for each state of the observer chain.

    z_i = l_i·s^(i−1)·(s^(n−i) + l_(i+1)/l_i·s^(n−i−1) + ... )/P(s), mapped
    pole by pole and zero by zero (well conditioned even for poles close
    to z = 1, unlike expanding the polynomials).
    """
    n = gains.size
    out = []
    for i in range(n):
        tail = gains[i:]                       # l_(i+1) .. l_n, 0-based i
        zeros = np.concatenate([np.roots(tail), np.zeros(i)])
        k = tail[0]
        if method == "tustin":
            zd, pd, kd = signal.bilinear_zpk(zeros, poles, k, fs=1.0 / dt)
        else:
            zd, pd, kd = 1.0 + zeros * dt, 1.0 + poles * dt, k * dt ** (n - zeros.size)
        out.append(signal.zpk2sos(zd, pd, np.real(kd), pairing="nearest"))
    return out


def _chain_matrices(gains: np.ndarray, dt: float, method: str) -> np.ndarray:
    """Transition matrix Φ of the discrete observer's homogeneous part z[k+1] = Φ·z[k]."""
    n = gains.size
    f = np.diag(np.ones(n - 1), 1)
    f[:, 0] -= gains
    if method == "euler":
        return np.eye(n) + dt * f
    h = dt / 2
    return np.linalg.solve(np.eye(n) - h * f, np.eye(n) + h * f)


def _free_response(phi: np.ndarray, d0: np.ndarray, n: int, block: int = 256):
    """Rows Φ^k·d0 for k = 0..n−1 and the state Φ^n·d0, without a per-sample loop."""
    m = d0.size
    powers = np.empty((block, m, m))
    powers[0] = np.eye(m)
    for k in range(1, block):
        powers[k] = phi @ powers[k - 1]
    step = phi @ powers[-1]
    out = np.zeros((n, m))
    tol = 1e-18 * max(np.abs(d0).max(), 1e-300)
    d = d0.astype(float)
    for start in range(0, n, block):
        stop = min(start + block, n)
        out[start:stop] = (powers[: stop - start] @ d)
        d = step @ d if stop - start == block else np.linalg.matrix_power(phi, stop - start) @ d
        if np.abs(out[start:stop]).max() < tol and np.abs(d).max() < tol:
            return out, np.zeros(m)
    return out, d


# ----------------------------------------------------------------------------- observer

class ChainObserver:
    """Linear observer of an n-integrator chain with an extended state, run as a filter.

    Parameters
    ----------
    gains : float or array of n floats
        Bandwidth ω0 (rad/s, all poles at −ω0) or the gains ``[l1, ..., ln]``.
    dt : float
        Sample interval, s.
    discretisation : ``"tustin"`` (default) or ``"euler"``
    order : int
        Chain length n (4 for the heading ESO, 2 for the rudder observer).
    """

    def __init__(self, gains, dt: float, discretisation: str = "tustin", order: int = 4):
        self.dt = positive("dt", dt)
        self.discretisation = _check_discretisation(discretisation)
        self.gains, self.poles = _observer_gains(gains, order)
        if self.discretisation == "euler":
            _require_discrete_stable(self.poles, self.dt, "euler")
        self.order = order
        # Forward Euler is strictly causal: z[k] sees y up to k−1. zpk2sos pads the missing
        # zero at the origin (a one-sample advance), so that filter is fed y[k−1].
        self._delay = self.discretisation == "euler"
        self._sos = _chain_sections(self.gains, self.poles, self.dt, self.discretisation)
        self._zi_unit = [signal.sosfilt_zi(s) for s in self._sos]
        self._phi = _chain_matrices(self.gains, self.dt, self.discretisation)
        self.reset()

    def reset(self, psi0: float | None = None, z0=None):
        """Restart the observer.

        With neither argument it initialises itself at the first measurement
        of the next :meth:`run` (z1 = y[0], higher states 0: no start-up
        spike). ``psi0`` starts it at rest at that value, as if it had been
        measured forever; ``z0`` (n values) sets the estimate at the first
        sample of the next run exactly and takes precedence over ``psi0``.
        """
        self._zi, self._last, self._pending = None, None, None
        self._pending_z0 = None
        if z0 is not None:
            z0 = np.asarray(z0, dtype=float).reshape(-1)
            if z0.shape != (self.order,) or not np.all(np.isfinite(z0)):
                raise InvalidParametersError(f"z0 must hold {self.order} finite numbers, got {z0!r}")
            self._pending_z0 = z0
        if psi0 is not None and z0 is None:
            self._start_at_rest(float(psi0))
        self.z = None

    def _start_at_rest(self, value: float):
        """Filter states as after a constant input ``value`` forever; z0 as a free response on top."""
        self._zi = [zi * value for zi in self._zi_unit]
        self._last = value
        if self._pending_z0 is not None:
            rest = np.zeros(self.order)
            rest[0] = value
            self._pending = self._pending_z0 - rest
            self._pending_z0 = None

    def run(self, y) -> np.ndarray:
        """Estimates for the chunk ``y`` as an (n, order) array, continuing from the last call."""
        y = finite_series("measurement", y)
        if y.size == 0:
            return np.zeros((0, self.order))
        if self._zi is None:
            self._start_at_rest(y[0])
        feed = y
        if self._delay:
            feed = np.concatenate([[self._last], y[:-1]])
            self._last = y[-1]
        z = np.empty((y.size, self.order))
        for i, sos in enumerate(self._sos):
            z[:, i], self._zi[i] = _sosfilt_chunk(sos, feed, self._zi[i])
        if self._pending is not None:
            free, self._pending = _free_response(self._phi, self._pending, y.size)
            z += free
            if not np.any(self._pending):
                self._pending = None
        self.z = z[-1].copy()
        return z


def _sosfilt_chunk(sos: np.ndarray, x: np.ndarray, zi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``signal.sosfilt(sos, x, zi=zi)`` for one float signal whose sections were checked when the
    observer was made: the same C loop without its per-call checks, which cost a live tab's
    short chunks ten times the filtering itself."""
    if _sos_kernel is None:
        return signal.sosfilt(sos, x, zi=zi)
    out = np.array(x, dtype=np.float64, order="C").reshape(1, -1)
    state = np.array(zi, dtype=np.float64, order="C").reshape(1, -1, 2)
    _sos_kernel(np.ascontiguousarray(sos, dtype=np.float64), out, state)
    return out[0], state[0]


class ExtendedStateObserver(ChainObserver):
    """The heading ESO (Eq. 8 reduced to the ψ chain): z = [ψ, ψ', ψ'', ψ'''].

    >>> eso = ExtendedStateObserver(45.0, dt=0.02)        # Table 3 gains, Tustin
    >>> z = eso.run(psi_chunk_1); z = eso.run(psi_chunk_2)  # doctest: +SKIP
    """

    def __init__(self, gains, dt: float, discretisation: str = "tustin"):
        super().__init__(gains, dt, discretisation, order=4)


@dataclass(frozen=True)
class EsoEstimate:
    """ESO estimates on the log's time grid: ψ (rad), r = ψ' (rad/s), ψ'' (rad/s²), ψ''' (rad/s³)."""

    psi: np.ndarray
    r: np.ndarray
    r_dot: np.ndarray
    r_ddot: np.ndarray

    @property
    def z(self) -> np.ndarray:
        """The states as an (n, 4) array ``[z1, z2, z3, z4]``."""
        return np.column_stack([self.psi, self.r, self.r_dot, self.r_ddot])


def eso_estimate(psi_meas, dt: float, gains=45.0, discretisation: str = "tustin",
                 z0=None) -> EsoEstimate:
    """Run the heading ESO over a whole log.

    Parameters
    ----------
    psi_meas : measured heading, rad (unwrapped), uniform grid
    dt : sample interval, s
    gains : bandwidth ω0 in rad/s (article: 45) or ``[l1, l2, l3, l4]``
    discretisation : ``"tustin"`` (default) or ``"euler"`` (article Eq. 11)
    z0 : estimate at the first sample; default ``[ψ_meas[0], 0, 0, 0]``
    """
    eso = ExtendedStateObserver(gains, dt, discretisation)
    eso.reset(z0=z0)
    z = eso.run(psi_meas)
    return EsoEstimate(z[:, 0], z[:, 1], z[:, 2], z[:, 3])


# ----------------------------------------------------------------------------- rudder

@dataclass(frozen=True)
class RudderRateEstimate:
    """Rudder angle and rate for Eq. 29.

    Attributes
    ----------
    delta, delta_dot : δ̂ (rad) and δ̂' (rad/s) from a second-order observer
        on measured δ, poles at −ω_δ
    delta_dot_gear : (δ_c − δ_meas)/T_m from the gear model (Eq. 3), rad/s,
        or None when δ_c or T_m is not known
    omega_delta : observer bandwidth, rad/s
    """

    delta: np.ndarray
    delta_dot: np.ndarray
    delta_dot_gear: np.ndarray | None
    omega_delta: float


def rudder_rate(delta_meas, dt: float, *, delta_cmd=None, T_m: float | None = None,
                omega_delta: float = 10.0, discretisation: str = "tustin") -> RudderRateEstimate:
    """δ̂ and δ̂' from measured rudder, and δ' from the steering gear when δ_c is logged.

    The gear form uses the measured δ, not δ̂: it is unbiased (no observer
    lag) at the price of the rudder noise divided by T_m.
    """
    delta_meas = finite_series("delta_meas", delta_meas)
    obs = ChainObserver(omega_delta, dt, discretisation, order=2)
    z = obs.run(delta_meas)
    gear = None
    if delta_cmd is not None and T_m is not None:
        delta_cmd = finite_series("delta_cmd", delta_cmd)
        if delta_cmd.shape != delta_meas.shape:
            raise LogFormatError(
                f"delta_cmd has {delta_cmd.size} samples but delta_meas has {delta_meas.size}")
        gear = (delta_cmd - delta_meas) / positive("T_m", T_m)
    return RudderRateEstimate(z[:, 0], z[:, 1], gear, float(-obs.poles[0].real))


# ----------------------------------------------------------------------------- helpers

def _fmt(poles) -> str:
    return ", ".join(f"{complex(z).real:.4g}{complex(z).imag:+.4g}j" if abs(complex(z).imag) > 0
                     else f"{complex(z).real:.4g}" for z in poles)
