"""Exact Cramér–Rao bound of K, T1, T2, T3 for the closed-loop experiment with the noise in the loop.

The experiment of method.md §7: the loop of Eq. 1, 3, 5 starts at rest and
is driven by a known set-point ψ_set; the log holds the sampled measured
heading ψ_m = ψ + v and rudder δ_m = δ + w (v, w white, σψ, σδ); the
autopilot is fed by ψ_m, so v enters the loop; T_m and k_p are known.
With the loop discretised exactly as the simulator does it (first-order
hold, :mod:`workbench.simulation.discrete`) the log is Gaussian::

    y = m(θ) + L(θ)·ε,   ε white with unit variance,
    L(z) = [[σψ·S(z), 0], [σψ·Q(z), σδ]],   S: v → ψ_m (the sensitivity),  Q: v → δ

L is block lower-triangular Toeplitz (causal, from rest), so with
A_i = L⁻¹·∂L/∂θ_i (impulse response a_i(l), 2×2 blocks) the Fisher
information F_ij = ∂_i mᵀΣ⁻¹∂_j m + ½·tr(Σ⁻¹∂_iΣ·Σ⁻¹∂_jΣ), Σ = L·Lᵀ, is
exactly, for N samples::

    ½·tr(...) = Σ_l (N − l)·tr(a_i(l)·a_j(l)ᵀ) + N·tr(a_i(0)·a_j(0))
    ∂_i mᵀΣ⁻¹∂_j m = (A_i·s)ᵀ(A_j·s),   s = [ψ_set/σψ, 0]

the second because the set-point enters the autopilot exactly where −v
does (∂m = −∂L·s). Only the first column of A_i is non-zero:
A_i = [[∂_i log S, 0], [(σψ/σδ)·S·∂_i(Q/S), 0]]. Q/S is the autopilot and
gear (ψ_m → δ), which does not depend on K, T1, T2, T3 except between
samples, so the measured rudder adds almost nothing, as method.md §7 says.

Integral action makes S(1) = Q(1) = 0 for every θ; writing
S(z) = −(z − 1)·c_ψ·(zI − Φ)⁻¹·(I − Φ)⁻¹·b_v (and Q alike) keeps the
derivatives accurate near z = 1. The transfer functions are evaluated on a
half-bin-shifted frequency grid (never z = 1) and a_i(l) follows by one
inverse FFT; θ-derivatives are central differences (relative step 1e-5).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.signal

from workbench.ship import autopilot, model
from workbench.simulation.discrete import MAX_MODAL_CONDITION, foh
from workbench.errors import InvalidParametersError
from workbench.simulation.exact import _uniform_step
from workbench.data.records import split_index

NAMES = ("K", "T1", "T2", "T3")
#: Relative step of the central differences in θ.
_STEP = 1e-5
#: Share of |a(l)|² allowed in the second half of the inverse-FFT window (aliased or anti-causal).
_TAIL = 1e-10


def _resolvent_columns(p, h: float, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(s̄, q̄)(z) = c·(zI − Φ)⁻¹·(I − Φ)⁻¹·b_v for the ψ and δ rows, S = −(z − 1)·s̄, Q = −(z − 1)·q̄."""
    sys = model.closed_loop(p)
    a = np.asarray(sys.A)
    b_v = foh(a, np.asarray(sys.B), h).b_xi[:, 1]
    poles, vecs = np.linalg.eig(a)
    if np.linalg.cond(vecs) < MAX_MODAL_CONDITION:
        # modes: z − λ = expm1(jω) − expm1(p·h) and 1 − λ = −expm1(p·h) without cancellation
        zm1 = z - 1.0
        one_minus = -np.expm1(poles * h)
        coef = np.linalg.solve(vecs, b_v.astype(complex)) / one_minus
        inv = 1.0 / (zm1[:, None] + one_minus[None, :])
        return inv @ (vecs[0] * coef), inv @ (vecs[3] * coef)
    # repeated modes: solve per frequency, with I − Φ = −A·∫₀ʰ e^{As} ds (accurate near z = 1)
    n = a.shape[0]
    big = np.zeros((2 * n, 2 * n))
    big[:n, :n] = a * h
    big[:n, n:] = np.eye(n) * h
    one_minus_phi = -a @ scipy.linalg.expm(big)[:n, n:]
    y = np.linalg.solve(one_minus_phi, b_v)
    mats = (z - 1.0)[:, None, None] * np.eye(n) + one_minus_phi
    x = np.linalg.solve(mats, np.broadcast_to(y.astype(complex), (z.size, n))[..., None])[..., 0]
    return x[:, 0], x[:, 3]


def _impulse_responses(params, h: float, sigma_ratio: float, m: int) -> np.ndarray:
    """a_i(l) for l < m: array (4 parameters, 2 rows [∂log S, (σψ/σδ)·S·∂(Q/S)], m lags)."""
    omega = 2 * np.pi * (np.arange(m // 2) + 0.5) / m
    z = np.exp(1j * omega)
    s0, q0 = _resolvent_columns(params, h, z)
    out = np.empty((len(NAMES), 2, m))
    for i, name in enumerate(NAMES):
        v = getattr(params, name)
        step = _STEP * abs(v)
        sp, qp = _resolvent_columns(params.with_(**{name: v + step}), h, z)
        sm, qm = _resolvent_columns(params.with_(**{name: v - step}), h, z)
        ds, dq = (sp - sm) / (2 * step), (qp - qm) / (2 * step)
        half = np.vstack([ds / s0, -sigma_ratio * (z - 1.0) * (dq - q0 * ds / s0)])
        # real impulse responses: the upper half of the grid holds the conjugates, mirrored
        full = np.concatenate([half, np.conj(half[:, ::-1])], axis=1)
        out[i] = (np.exp(1j * np.pi * np.arange(m) / m) * np.fft.ifft(full, axis=1)).real
    return out


def _window(params, h: float, n: int) -> int:
    """FFT length: a power of two ≥ 4·n and ≥ 64 time constants of the slowest closed-loop or plant pole."""
    rates = np.abs(np.concatenate([autopilot.closed_loop_poles(params).real,
                                   [1.0 / params.T1, 1.0 / params.T2, 1.0 / params.T_m]]))
    slowest = 1.0 / max(np.min(rates), 1e-12)
    need = max(4 * n, 64 * slowest / h, 4096)
    if need > 2 ** 24:
        raise InvalidParametersError(f"the closed loop is too slow for an exact bound on this grid: its slowest "
                                     f"time constant is {slowest:.3g} s at a step of {h:.3g} s")
    return 1 << int(np.ceil(np.log2(need)))


def fisher_closed_loop(params, h: float, psi_set, sigma_heading: float, sigma_rudder: float) -> np.ndarray:
    """4×4 Fisher information of K, T1, T2, T3 from N = len(psi_set) samples (module docstring)."""
    if not (sigma_heading > 0 and sigma_rudder > 0):
        raise InvalidParametersError(f"the closed-loop bound needs heading and rudder noise σ > 0, got "
                                     f"{sigma_heading!r} and {sigma_rudder!r} rad")
    autopilot.require_stable(params)
    s = np.asarray(psi_set, dtype=float) / sigma_heading
    n = s.size
    m = _window(params, h, n)
    for _ in range(3):
        a = _impulse_responses(params, h, sigma_heading / sigma_rudder, m)
        energy = np.sum(a ** 2, axis=(1, 2))
        if np.all(np.sum(a[:, :, m // 2:] ** 2, axis=(1, 2)) <= _TAIL * np.maximum(energy, 1e-300)):
            break
        m *= 2
    else:
        raise InvalidParametersError("the closed-loop bound did not converge: the noise responses do not decay")
    lags = a[:, :, :min(n, m // 2)]
    weights = n - np.arange(lags.shape[2])
    noise = np.einsum("ikl,jkl,l->ij", lags, lags, weights) + n * np.outer(a[:, 0, 0], a[:, 0, 0])
    mean_part = np.array([[scipy.signal.fftconvolve(lags[i, k], s)[:n] for k in range(2)] for i in range(4)])
    signal = np.einsum("ikn,jkn->ij", mean_part, mean_part)
    return signal + noise


def crb_closed_loop_exact(params, t, psi_set, sigma_heading: float, sigma_rudder: float,
                          train_fraction: float = 0.6) -> dict:
    """Cramér–Rao std of K, T1, T2, T3 (their units) for the first ``train_fraction`` of the closed-loop
    run on the uniform grid ``t`` driven by ``psi_set`` (rad), the autopilot fed by the noisy heading."""
    t, h = _uniform_step(t)
    if not 0 < train_fraction <= 1:
        raise InvalidParametersError(f"train_fraction must be in (0, 1], got {train_fraction!r}")
    n = split_index(t.size, train_fraction)
    if n < 2:
        raise InvalidParametersError(f"need at least 2 training samples for a bound, got {n}")
    F = fisher_closed_loop(params, h, np.asarray(psi_set, dtype=float)[:n], sigma_heading, sigma_rudder)
    scale = np.sqrt(np.diag(F))
    cov = np.linalg.pinv(F / np.outer(scale, scale)) / np.outer(scale, scale)
    return {k: float(np.sqrt(max(cov[i, i], 0.0))) for i, k in enumerate(NAMES)}
