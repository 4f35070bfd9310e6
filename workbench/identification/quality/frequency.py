"""The identified model in the frequency domain: its Bode curve and poles with their 95 % spread.

The rudder → yaw-rate transfer function of Eq. 1, r/δ = K·(1 + T3·s)/((1 + T1·s)(1 + T2·s)),
comes from its one home, :func:`workbench.ship.model.yaw_rate_polynomials`, for the
identified model and for the true ship alike.

Σ is the result's covariance of (K, T1, T2, T3) — the same Gauss–Newton / HAC
computation its standard errors come from, cross-covariances included — or, for a
method that gives only standard errors, their diagonal (the 95 % intervals read as
±1.96 σ without those); a result without intervals has no band. The cross terms
matter: T2 and T3 (a near-cancelling pole–zero pair) and K and T1 are strongly
correlated, so a diagonal Σ makes the band far wider than the data allow.

The Bode band is the delta method on ln G(jω) = ln|G| + j∠G: with the gradient
g(ω) = ∂ln G/∂(K, T1, T2, T3) (closed form, :func:`log_response_gradient`), the
standard deviations of ln|G| and ∠G are √(Re gᵀ Σ Re g) and √(Im gᵀ Σ Im g), and
the band is |G|·exp(±1.96 σ), ∠G ± 1.96 σ. The poles and zero, nonlinear in the
parameters, get their spread by sampling: draws from N(θ̂, Σ) with a fixed seed and
the 2.5 / 97.5 % quantiles over the draws (the draws' Bode quantiles are kept as
the sampled check of the delta-method band).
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
    ``source`` says where Σ came from ("covariance", "stderr", "ci95") or why there is no band;
    ``magnitude_band``/``phase_band`` are the delta-method band, ``sampled_*_band`` the same
    quantiles over the parameter draws.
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
    sampled_magnitude_band: tuple | None = None
    sampled_phase_band: tuple | None = None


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


def log_response_gradient(params: dict, omega) -> np.ndarray:
    """∂ ln G(jω)/∂(K, T1, T2, T3), shape (4, len(ω)), of r/δ = K(1 + T3 s)/(T1T2 s² + (T1+T2) s + n1)."""
    K, T1, T2, T3 = (float(params[k]) for k in PARAMETER_NAMES)
    s = 1j * np.asarray(omega, dtype=float)
    den = T1 * T2 * s ** 2 + (T1 + T2) * s + float(params.get("n1", 1.0))
    return np.array([np.full_like(s, 1.0 / K), -(T2 * s ** 2 + s) / den, -(T1 * s ** 2 + s) / den,
                     s / (1.0 + T3 * s)])


def linearised_band(params: dict, covariance, omega, z: float = Z95) -> tuple[tuple, tuple]:
    """((|G| lo, hi), (∠G° lo, hi)): the delta-method band of ln G with the full ``covariance``,
    ±``z`` standard deviations (1.96: the 95 % band)."""
    omega = np.asarray(omega, dtype=float)
    cov = np.asarray(covariance, dtype=float)
    grad = log_response_gradient(params, omega)
    g = response(params, omega)
    sd_log = np.sqrt(np.maximum(np.einsum("iw,ij,jw->w", grad.real, cov, grad.real), 0.0))
    sd_phase = np.rad2deg(np.sqrt(np.maximum(np.einsum("iw,ij,jw->w", grad.imag, cov, grad.imag), 0.0)))
    mag, ph = np.abs(g), phase_deg(g)
    return (mag * np.exp(-z * sd_log), mag * np.exp(z * sd_log)), (ph - z * sd_phase, ph + z * sd_phase)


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
    """(σ of K, T1, T2, T3, where it came from): the standard errors, else the 95 % intervals / (2·1.96).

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


def parameter_covariance(result) -> tuple[np.ndarray | None, str]:
    """(Σ of K, T1, T2, T3, where it came from): the result's covariance, else diag(σ²) of
    :func:`parameter_sigma` (the parameters then taken as independent)."""
    sigma, source = parameter_sigma(result)
    cov = getattr(result, "covariance", None)
    if cov is not None and sigma is not None:
        cov = np.asarray(cov, dtype=float)
        if np.all(np.isfinite(cov)):
            return cov, "covariance"
    return (None if sigma is None else np.diag(sigma ** 2)), source


def frequency_evidence(result, omega=None, covariance=None, draws: int = DRAWS, seed: int = SEED,
                       source: str | None = None) -> FrequencyEvidence:
    """The identified model's Bode data, poles and zeros with their 95 % spread.

    ``covariance`` (4×4, of K, T1, T2, T3) replaces the one read from the result
    (:func:`parameter_covariance`) when given.
    """
    params = {k: float(v) for k, v in result.model.params().items() if k in PARAMETER_NAMES}
    cov, found = parameter_covariance(result)
    if covariance is not None:
        cov, found = covariance, "covariance"
    return evidence_of(params, cov, omega, draws, seed, source or found)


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
    K, T1, T2, T3 = samples.T
    jw = 1j * omega
    g_draws = (K * (1.0 + T3 * jw[:, None]) / (T1 * T2 * jw[:, None] ** 2 + (T1 + T2) * jw[:, None] + n1)).T
    mags, phases = np.abs(g_draws), phase_deg(g_draws)
    pole_draws, zero_draws = _drawn_roots(poles.size, zeros.size, K, T1, T2, T3, n1)
    magnitude_band, phase_band = linearised_band(params, covariance, omega)
    out.update(magnitude_band=magnitude_band, phase_band=phase_band,
               sampled_magnitude_band=_quantiles(np.array(mags)), sampled_phase_band=_quantiles(np.array(phases)),
               pole_spread=_complex_quantiles(pole_draws), zero_spread=_complex_quantiles(zero_draws),
               draws=draws)
    return FrequencyEvidence(**out)


def _drawn_roots(n_poles: int, n_zeros: int, K, T1, T2, T3, n1):
    """(poles sorted by real part, zeros) of every draw with as many of each as the estimate has
    (as :func:`roots` per draw: the eigenvalues of the companion matrix, all draws at once)."""
    a, b = T1 * T2, T1 + T2
    if n_poles == 2:
        keep = a != 0.0
        comp = np.zeros((int(keep.sum()), 2, 2))
        comp[:, 0, 0], comp[:, 0, 1], comp[:, 1, 0] = -b[keep] / a[keep], -n1 / a[keep], 1.0
        p = np.linalg.eigvals(comp).astype(complex)
        p = np.take_along_axis(p, np.argsort(p.real, axis=1), axis=1)
    elif n_poles == 1:
        keep = (a == 0.0) & (b != 0.0)
        p = (-n1 / b[keep]).astype(complex)[:, None]
    else:
        p = np.zeros((0, n_poles), dtype=complex)
    if n_zeros == 1:
        keep = K * T3 != 0.0
        z = (-1.0 / T3[keep]).astype(complex)[:, None]
    else:
        z = np.zeros((0, n_zeros), dtype=complex)
    return list(p), list(z)


def _quantiles(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = np.quantile(values, [0.025, 0.975], axis=0)
    return lo, hi


def _complex_quantiles(draws: list) -> tuple[np.ndarray, np.ndarray] | None:
    if not draws or np.asarray(draws).shape[1] == 0:
        return None
    z = np.asarray(draws)
    re, im = _quantiles(z.real), _quantiles(z.imag)
    return re[0] + 1j * im[0], re[1] + 1j * im[1]
