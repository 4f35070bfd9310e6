"""State-variable filter: one common low-pass on every signal of Eq. 29 (method.md §7).

The article's regression takes ψ', ψ'' and ψ''' from the ESO and δ' from the
rudder channel; their different lags bias T2 and T3. Passing the heading and
the rudder through the *same* filter F(s) = ω0ⁿ/(s+ω0)ⁿ, and reading the
derivatives off the filter's states, keeps Eq. 29 exact on the filtered
signals at any ω0 (the filter commutes with the plant): the classical
state-variable-filter approach to continuous-time identification.
"""

from __future__ import annotations

from math import comb

import numpy as np
from scipy import linalg, signal
from scipy.interpolate import CubicSpline

from workbench.errors import InvalidParametersError
from workbench.data.checks import finite_series, positive


#: Discretisations of the state-variable filter.
SVF_DISCRETISATIONS = ("spline", "foh", "tustin")


def state_variable_filter(x, dt: float, omega0: float, order: int = 4, derivatives: int = 3,
                          discretisation: str = "spline") -> np.ndarray:
    """x through F(s) = ω0ⁿ/(s+ω0)ⁿ, with the filtered signal's derivatives.

    The filter is a chain of n identical sections ``x_j' = ω0·(x_(j−1) − x_j)``
    (x_0 = input); the output is x_n and its k-th derivative is the state
    combination ``ω0^k·Σ_j (−1)^j·C(k, j)·x_(n−k+j)`` (k < n), an identity
    in s that survives each discretisation. The filter starts at rest at
    x[0]; the whole run is n calls of ``lfilter``.

    Applying the same filter to ψ and δ keeps Eq. 29 on the filtered signals
    (the filter commutes with the plant) up to how the discretisation fills
    in between samples. RMS residual of Eq. 29 over RMS filtered ψ''',
    noise-free 800 s multisine runs at Δt = 0.02 s, ω0 = 0.2 / 1 / 5 / 45 rad/s:

    ==========  ========================  ========================
    method      cargo                     patrol
    ==========  ========================  ========================
    spline      2e-12, 2e-11, 1e-9, 6e-7  4e-9, 4e-9, 5e-8, 3e-6
    foh         9e-8, 3e-7, 2e-5, 0.8     2e-5, 4e-6, 5e-6, 0.14
    tustin      2e-6, 3e-6, 4e-6, 8e-5    8e-5, 2e-4, 5e-4, 7e-4
    ==========  ========================  ========================

    * ``"spline"`` (default): exact response to the not-a-knot cubic spline
      through the samples (matrix exponential of the chain driven by a
      cubic; Φ is lower triangular, so each state is a first-order
      recursion driven by the states before it). Not causal: each spline
      piece depends on its neighbours (weights fall ~3.7× per sample), so
      it is for whole logs, not streams.
    * ``"foh"``: exact for the piecewise-linear interpolant; its kinks leak
      in as ω0·Δt grows.
    * ``"tustin"``: each section by the trapezoidal rule (causal); the error
      is the frequency warping ~(ω·Δt)²/12 at the signal's frequency ω.

    Returns
    -------
    (len(x), derivatives + 1) array: column k is the k-th derivative of the
    filtered signal (units of x per s^k).
    """
    x = finite_series("signal", x)
    dt = positive("dt", dt)
    omega0 = positive("omega0", omega0)
    if int(order) != order or order < 1:
        raise InvalidParametersError(f"order must be a positive integer, got {order!r}")
    if int(derivatives) != derivatives or not 0 <= derivatives < order:
        raise InvalidParametersError(
            f"derivatives must be an integer in 0..order−1 = {order - 1}, got {derivatives!r}")
    method = str(discretisation).lower()
    if method not in SVF_DISCRETISATIONS:
        raise InvalidParametersError(
            f"unknown state-variable filter discretisation {discretisation!r}; "
            f"choose one of {', '.join(SVF_DISCRETISATIONS)}")
    order, derivatives = int(order), int(derivatives)
    n = x.size
    if n == 0:
        return np.zeros((0, derivatives + 1))
    # Shifting by x[0] keeps the state differences (the derivatives) free of cancellation.
    offset = x[0]
    u = x - offset
    if method == "tustin":
        states = _svf_tustin(u, dt, omega0, order)
    else:
        states = _svf_hold(u, dt, omega0, order, method)
    out = np.empty((n, derivatives + 1))
    for k in range(derivatives + 1):
        column = np.zeros(n)
        for i in range(k + 1):
            column += (-1) ** i * comb(k, i) * states[order - 1 - k + i]
        out[:, k] = omega0 ** k * column
    out[:, 0] += offset
    return out


def _svf_tustin(u: np.ndarray, dt: float, omega0: float, order: int) -> np.ndarray:
    """States of the chain, each section ω0/(s+ω0) by the bilinear transform, from rest at 0."""
    c = omega0 * dt / 2
    b, a = [c / (1 + c), c / (1 + c)], [1.0, -(1 - c) / (1 + c)]
    states = np.empty((order, u.size))
    previous = u
    for j in range(order):
        previous = states[j] = signal.lfilter(b, a, previous)
    return states


def _svf_hold(u: np.ndarray, dt: float, omega0: float, order: int, method: str) -> np.ndarray:
    """States of the chain, exact for a piecewise-polynomial input through the samples, from rest.

    On each interval u(τ) = Σ_m α_m·τ^m/m!; the response to τ^m/m! comes from
    one matrix exponential (the input generated by an integrator chain), so
    x[k+1] = Φ·x[k] + Σ_m Γ_m·α_m[k]. ``"foh"``: the linear interpolant;
    ``"spline"``: the not-a-knot cubic spline (scipy's CubicSpline).
    """
    n = u.size
    if method == "foh" or n < 4:
        alpha = np.vstack([u[:-1], np.diff(u) / dt])
    else:
        c = CubicSpline(np.arange(n) * dt, u).c             # highest power first
        alpha = np.vstack([c[3], c[2], 2 * c[1], 6 * c[0]])
    degree = alpha.shape[0] - 1
    big = np.zeros((order + degree + 1, order + degree + 1))
    big[:order, :order] = np.diag(np.full(order, -omega0)) + np.diag(np.full(order - 1, omega0), -1)
    big[0, order] = omega0
    for m in range(degree):
        big[order + m, order + m + 1] = 1.0
    e = linalg.expm(big * dt)
    phi, gamma = e[:order, :order], e[:order, order:]
    p = np.exp(-omega0 * dt)
    states = np.zeros((order, n))
    for j in range(order):
        forcing = np.einsum("m,mn->n", gamma[j], alpha)   # skinny: no BLAS threads
        for i in range(j):
            forcing += phi[j, i] * states[i, :-1]
        states[j] = signal.lfilter([1.0], [1.0, -p], np.concatenate([[0.0], forcing]))
    return states
