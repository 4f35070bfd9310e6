"""The article's linear regression form of the Nomoto model (Eq. 29–31, corrected).

Eq. 1 (corrected, method.md §1) solved for the highest derivative gives the
regression of Eq. 29::

    ψ''' = θ1·ψ'' + θ2·ψ' + θ3·δ' + θ4·δ  (+ b)
    θ = [−(1/T1 + 1/T2), −1/(T1·T2), K·T3/(T1·T2), K/(T1·T2)]

The article's inverse map (Eq. 31) is garbled; the physically consistent one
is (method.md §2)::

    T1·T2 = −1/θ2,  T1 + T2 = θ1/θ2,  K = −θ4/θ2,  T3 = θ3/θ4

with T1 ≥ T2 the roots of s² − (T1+T2)·s + T1·T2. Coefficients that do not
map to a real, stable second-order Nomoto model raise
:class:`~workbench.errors.NotIdentifiableError` naming the reason; NaN is
never returned.
"""

from __future__ import annotations

import numpy as np

from workbench.errors import InvalidParametersError, NotIdentifiableError

#: Names of the regressor columns of Eq. 29, in the order of θ1..θ4.
REGRESSOR_NAMES = ("r_dot", "r", "delta_dot", "delta")


def regressors(r_dot, r, delta_dot, delta) -> np.ndarray:
    """Regressor matrix of Eq. 29, columns ordered as θ1..θ4.

    Parameters
    ----------
    r_dot : ψ'' (rad/s²); r : ψ' (rad/s); delta_dot : δ' (rad/s); delta : δ (rad).
        1-D arrays of equal length n.

    Returns
    -------
    X : (n, 4) array ``[ψ'', ψ', δ', δ]``.
    """
    cols = [np.asarray(c, dtype=float).ravel() for c in (r_dot, r, delta_dot, delta)]
    n = cols[0].size
    for name, c in zip(REGRESSOR_NAMES, cols):
        if c.size != n:
            raise ValueError(f"regressor {name} has {c.size} samples, expected {n}")
    return np.column_stack(cols)


def theta_from_params(K: float, T1: float, T2: float, T3: float) -> np.ndarray:
    """θ of Eq. 29 from the Nomoto parameters (K in 1/s, T1, T2, T3 in s)."""
    for name, value in (("T1", T1), ("T2", T2)):
        if not value > 0:
            raise InvalidParametersError(f"{name} must be a positive time constant, got {value!r}")
    tt = T1 * T2
    return np.array([-(1.0 / T1 + 1.0 / T2), -1.0 / tt, K * T3 / tt, K / tt])


def params_from_theta(theta) -> tuple[float, float, float, float]:
    """(K, T1, T2, T3) from θ of Eq. 29 (corrected Eq. 31), T1 ≥ T2.

    Raises
    ------
    NotIdentifiableError
        θ not finite; θ2 ≥ 0 (no positive T1·T2); θ4 = 0 (no rudder effect,
        T3 undefined); complex T1/T2 (negative discriminant); non-positive
        time constants.
    """
    theta = np.asarray(theta, dtype=float).ravel()
    if theta.size != 4:
        raise ValueError(f"θ must have 4 entries (Eq. 29), got {theta.size}")
    if not np.all(np.isfinite(theta)):
        raise NotIdentifiableError(f"regression coefficients are not finite: θ = {_fmt(theta)}")
    th1, th2, th3, th4 = theta
    if th2 >= 0:
        raise NotIdentifiableError(
            f"θ2 = {th2:.6g} ≥ 0 gives T1·T2 = −1/θ2 ≤ 0: no stable second-order Nomoto "
            f"model fits the data (θ = {_fmt(theta)})"
        )
    if th4 == 0:
        raise NotIdentifiableError(
            f"θ4 = 0: the rudder has no effect on the heading in these data, so K = 0 and "
            f"T3 = θ3/θ4 is undefined (θ = {_fmt(theta)})"
        )
    product = -1.0 / th2
    total = th1 / th2
    disc = total * total - 4.0 * product
    if disc < 0:
        root = np.sqrt(-disc) / 2.0
        raise NotIdentifiableError(
            f"T1, T2 are complex ({total / 2:.6g} ± {root:.6g}j s): T1+T2 = {total:.6g} s and "
            f"T1·T2 = {product:.6g} s² have no real roots, so no real second-order Nomoto "
            f"model fits the data (θ = {_fmt(theta)})"
        )
    sq = np.sqrt(disc)
    T1 = (total + sq) / 2.0
    # the smaller root from the product avoids cancellation when T2 ≪ T1
    T2 = product / T1 if T1 > 0 else (total - sq) / 2.0
    K = -th4 / th2
    T3 = th3 / th4
    for name, value in (("T1", T1), ("T2", T2), ("T3", T3)):
        if not value > 0:
            raise NotIdentifiableError(
                f"identified {name} = {value:.6g} s is not a positive time constant "
                f"(T1 = {T1:.6g}, T2 = {T2:.6g}, T3 = {T3:.6g} s; θ = {_fmt(theta)})"
            )
    return float(K), float(T1), float(T2), float(T3)


def _fmt(theta) -> str:
    return "[" + ", ".join(f"{v:.6g}" for v in theta) + "]"
