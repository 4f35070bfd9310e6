"""The identified model in the frequency domain: its Bode curve and poles with their 95 % spread.

The rudder → yaw-rate transfer function of Eq. 1, r/δ = K·(1 + T3·s)/((1 + T1·s)(1 + T2·s)),
comes from its one home, :func:`workbench.ship.model.yaw_rate_polynomials`, for the
identified model and for the true ship alike. The band is propagated by sampling:
parameter draws from N(θ̂, Σ) with a fixed seed, each draw's |G(jω)|, ∠G(jω), poles
and zero, and the 2.5 / 97.5 % quantiles over the draws. Σ is the diagonal of the
result's standard errors (an identification result carries no cross-covariances), or,
without them, the 95 % intervals read as ±1.96 σ; a result without intervals has no band.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from workbench.identification.quality.uncertainty import Z95
from workbench.identification.result import PARAMETER_NAMES
from workbench.ship.model import yaw_rate_polynomials

#: Parameter draws of the band and their seed (fixed: the same result gives the same band).
DRAWS = 400
SEED = 20_240


@dataclass(frozen=True)
class FrequencyEvidence:
    """Bode and pole–zero data of one model, with the 95 % band where there is one.

    ``magnitude`` is |r/δ| (1/s), ``phase_deg`` the phase unwrapped along ω from its
    low-frequency value; ``*_band`` are (lo, hi) arrays or None. ``poles`` sorted by real
    part, ``zeros`` (none when T3 = 0); ``*_spread`` (lo, hi) 95 % quantiles of each
    pole's real and imaginary part over the draws, as complex arrays lo.real+1j·lo.imag.
    ``source`` says where Σ came from ("stderr", "ci95") or why there is no band.
    """

    params: dict
    omega: np.ndarray
    magnitude: np.ndarray
    phase_deg: np.ndarray
    poles: np.ndarray
    zeros: np.ndarray
    source: str
    magnitude_band: tuple | None = None
    phase_band: tuple | None = None
    pole_spread: tuple | None = None
    zero_spread: tuple | None = None
    draws: int = 0


def polynomials(params: dict):
    """(num, den) of r/δ for {"K", "T1", "T2", "T3"} and optionally "n1" (the model module's, leading zeros
    removed)."""
    num, den = yaw_rate_polynomials(*(float(params[k]) for k in PARAMETER_NAMES), float(params.get("n1", 1.0)))
    return np.trim_zeros(num, "f"), np.trim_zeros(den, "f")


def response(params: dict, omega) -> np.ndarray:
    """G(jω) of r/δ on ``omega`` (rad/s)."""
    num, den = polynomials(params)
    s = 1j * np.asarray(omega, dtype=float)
    return np.polyval(num, s) / np.polyval(den, s)


def phase_deg(g: np.ndarray) -> np.ndarray:
    """∠G in degrees, unwrapped along the ω grid (a draw's phase stays on one branch)."""
    return np.rad2deg(np.unwrap(np.angle(g), axis=-1))


def roots(params: dict) -> tuple[np.ndarray, np.ndarray]:
    """(poles sorted by real part, zeros) of r/δ."""
    num, den = polynomials(params)
    poles = np.roots(den).astype(complex)
    return poles[np.argsort(poles.real)], np.roots(num).astype(complex)


def omega_grid(*param_sets: dict, points: int = 200) -> np.ndarray:
    """Log-spaced ω two decades either side of every corner 1/|T| of the models given."""
    corners = [1.0 / abs(float(p[k])) for p in param_sets for k in ("T1", "T2", "T3")
               if math.isfinite(float(p[k])) and float(p[k]) != 0.0]
    lo, hi = (min(corners), max(corners)) if corners else (0.1, 0.1)
    return np.logspace(math.log10(lo) - 2.0, math.log10(hi) + 2.0, points)


def parameter_sigma(result) -> tuple[np.ndarray | None, str]:
    """(σ of K, T1, T2, T3, where Σ came from): the standard errors, else the 95 % intervals / (2·1.96).

    A parameter the result gives no uncertainty for is held at its estimate (σ = 0).
    """
    for source, table, scale in (("stderr", result.stderr, 1.0), ("ci95", result.ci95, 0.5 / Z95)):
        if table:
            sigma = []
            for name in PARAMETER_NAMES:
                value = table.get(name)
                if value is None:
                    sigma.append(0.0)
                elif source == "stderr":
                    sigma.append(float(value))
                else:
                    sigma.append(scale * (float(value[1]) - float(value[0])))
            sigma = np.array(sigma)
            if not np.all(np.isfinite(sigma)):
                return None, "no band: an interval is unbounded (the data do not determine every parameter)"
            return sigma, source
    return None, "no band: the method gives no intervals"


def frequency_evidence(result, omega=None, covariance=None, draws: int = DRAWS, seed: int = SEED,
                       source: str | None = None) -> FrequencyEvidence:
    """The identified model's Bode data, poles and zeros with their 95 % spread.

    ``covariance`` (4×4, of K, T1, T2, T3) replaces the one read from the result
    (:func:`parameter_sigma`) when given.
    """
    params = {k: float(v) for k, v in result.model.params().items() if k in PARAMETER_NAMES}
    return evidence_of(params, covariance if covariance is not None else _result_covariance(result),
                       omega, draws, seed, source or parameter_sigma(result)[1])


def _result_covariance(result):
    sigma, _ = parameter_sigma(result)
    return None if sigma is None else np.diag(sigma ** 2)


def evidence_of(params: dict, covariance, omega=None, draws: int = DRAWS, seed: int = SEED,
                source: str = "covariance") -> FrequencyEvidence:
    """:class:`FrequencyEvidence` of ``params`` with the band of N(params, ``covariance``) (None: no band)."""
    omega = omega_grid(params) if omega is None else np.asarray(omega, dtype=float)
    n1 = float(params.get("n1", 1.0))
    if not all(math.isfinite(v) for v in params.values()):
        raise ValueError("the model has a parameter that is not finite: it has no transfer function to draw")
    g = response(params, omega)
    poles, zeros = roots(params)
    out = dict(params=params, omega=omega, magnitude=np.abs(g), phase_deg=phase_deg(g), poles=poles, zeros=zeros,
               source=source)
    if covariance is None:
        return FrequencyEvidence(**out)
    mean = np.array([params[k] for k in PARAMETER_NAMES])
    rng = np.random.default_rng(seed)
    samples = rng.multivariate_normal(mean, np.asarray(covariance, dtype=float), size=draws, method="eigh")
    mags, phases, pole_draws, zero_draws = [], [], [], []
    for theta in samples:
        p = dict(zip(PARAMETER_NAMES, theta), n1=n1)
        gi = response(p, omega)
        mags.append(np.abs(gi))
        phases.append(phase_deg(gi))
        pi, zi = roots(p)
        if pi.size == poles.size:
            pole_draws.append(pi)
        if zi.size == zeros.size:
            zero_draws.append(zi)
    out.update(magnitude_band=_quantiles(np.array(mags)), phase_band=_quantiles(np.array(phases)),
               pole_spread=_complex_quantiles(pole_draws), zero_spread=_complex_quantiles(zero_draws),
               draws=draws)
    return FrequencyEvidence(**out)


def _quantiles(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = np.quantile(values, [0.025, 0.975], axis=0)
    return lo, hi


def _complex_quantiles(draws: list) -> tuple[np.ndarray, np.ndarray] | None:
    if not draws or np.asarray(draws).shape[1] == 0:
        return None
    z = np.asarray(draws)
    re, im = _quantiles(z.real), _quantiles(z.imag)
    return re[0] + 1j * im[0], re[1] + 1j * im[1]
