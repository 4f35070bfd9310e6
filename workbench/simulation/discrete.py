"""Discrete-time linear systems: zero/first-order hold, Van Loan, and the modal recursion.

The one home of the discretisation behind the exact simulation of Eq. 1, 3, 5
(:mod:`workbench.simulation.run`, the per-sample steps of
:mod:`workbench.simulation.stepping`), the Kalman filter's process model
(:mod:`workbench.observers.ekf`) and the wave-yaw model
(:mod:`workbench.ship.environment`).

* :func:`zoh` — ``x[k+1] = Φ·x[k] + Γ·u[k]`` for an input held over each step.
* :func:`van_loan` — Φ and the discrete covariance Qd of white process noise.

* :func:`foh` — exact discretisation of ``x' = A·x + B·u`` for an input linear
  between samples (first-order hold, as ``control.forced_response``)::

      x[k+1] = Φ·x[k] + Γ0·u[k] + Γ1·u[k+1],   Φ = e^{A·h}

  from one matrix exponential of the block matrix ``[[A·h, B·h, 0], [0, 0, I],
  [0, 0, 0]]``. With ξ = x − Γ1·u the recursion needs only past inputs:
  ``ξ[k+1] = Φ·ξ[k] + Bξ·u[k]``, ``Bξ = Γ0 + Φ·Γ1``.
* :func:`recursion` — ``ξ[k+1] = M·ξ[k] + B·u[k]`` over N samples without a
  Python loop: M is diagonalised and each mode (a real pole, or one of a
  conjugate pair) is one first-order IIR filter (``scipy.signal.lfilter``).
  Modes keep the gain of poles at z ≈ 1 − 2e-4 exact to rounding (a
  second-order-section cascade from ``ss2zpk`` had a DC gain of 1.00095 on
  the cargo loop). When the eigenvector matrix is worse conditioned than
  :data:`MAX_MODAL_CONDITION` (a double pole, e.g. T1 = T2) the recursion is
  block-lifted instead: :data:`BLOCK` samples per matrix product.
* :func:`lift` / :func:`run_lifted` — the block-lifted recursion with its
  matrices computed once, for many short runs of the same system (the
  vectorised stretches of :mod:`workbench.simulation.stretch`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.signal

#: Above this condition number of the eigenvector matrix the modal filters are not trusted
#: (rounding in V⁻¹ grows with it); the block-lifted recursion is used instead.
MAX_MODAL_CONDITION = 1e6
#: Block length of the block-lifted recursion.
BLOCK = 32


@dataclass(frozen=True)
class Modes:
    """Eigen-decomposition M = V·diag(λ)·V⁻¹ and the modal input matrix V⁻¹·B, with what
    :func:`run` needs of them laid out once (it runs 15 times a second per streaming tab).

    One first-order filter runs per real pole and per conjugate pair (the pair's other mode
    is the conjugate: it contributes 2·Re(v·η)). Their outputs are stacked as real rows
    [η | Re η, Im η]: ``forcing`` maps the inputs to those rows' forcing, ``back`` the rows
    to states; ``filters`` lists (row, λ, mode index) per filter.
    """

    lam: np.ndarray
    vecs: np.ndarray
    b_modal: np.ndarray
    inv: np.ndarray
    forcing: np.ndarray
    back: np.ndarray
    filters: tuple

    @classmethod
    def of(cls, lam: np.ndarray, vecs: np.ndarray, b: np.ndarray) -> "Modes":
        b_modal = np.linalg.solve(vecs, b.astype(complex))
        forcing, back, filters = [], [], []
        for i, pole in enumerate(lam):
            if pole.imag < 0:
                continue
            filters.append((len(forcing), complex(pole), i))
            if pole.imag == 0:
                forcing.append(b_modal[i].real)
                back.append(vecs[:, i].real)
            else:
                forcing += [b_modal[i].real, b_modal[i].imag]
                back += [2 * vecs[:, i].real, -2 * vecs[:, i].imag]
        return cls(lam, vecs, b_modal, np.linalg.inv(vecs), np.array(forcing), np.column_stack(back),
                   tuple(filters))


@dataclass(frozen=True)
class Recursion:
    """ξ[k+1] = M·ξ[k] + B·u[k], with the modes of M when they are well conditioned."""

    m: np.ndarray
    b: np.ndarray
    modes: Modes | None


@dataclass(frozen=True)
class FOH:
    """x[k+1] = Φ·x[k] + Γ0·u[k] + Γ1·u[k+1]; with ξ = x − Γ1·u: ξ[k+1] = Φ·ξ[k] + Bξ·u[k]."""

    phi: np.ndarray
    gamma0: np.ndarray
    gamma1: np.ndarray
    b_xi: np.ndarray
    recursion: Recursion


def mix(coef: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """coef @ rows for a few long rows, by einsum's own loop: BLAS threads on
    such skinny products are slower and, on a busy machine, far slower."""
    return np.einsum("ij,jn->in" if coef.ndim == 2 else "j,jn->n", coef, rows)


def make_recursion(m: np.ndarray, b: np.ndarray, generator: np.ndarray | None = None) -> Recursion:
    """The recursion ξ[k+1] = M·ξ[k] + B·u[k], diagonalised when that is well conditioned.

    ``generator`` = A·h when M = e^{A·h}: the modes are then taken as e^{eig(A)·h}
    (relative accuracy near z = 1, where eig(M) would lose digits of 1 − λ).
    """
    m = np.asarray(m, dtype=float)
    b = np.asarray(b, dtype=float).reshape(m.shape[0], -1)
    if generator is None:
        lam, vecs = np.linalg.eig(m)
    else:
        poles, vecs = np.linalg.eig(generator)
        lam = np.exp(poles)
    if np.linalg.cond(vecs) < MAX_MODAL_CONDITION:
        return Recursion(m, b, Modes.of(lam, vecs, b))
    return Recursion(m, b, None)


def zoh(a: np.ndarray, b: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation (Φ, Γ) of ``x' = A·x + B·u``, u held over each step ``h``."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float).reshape(a.shape[0], -1)
    n, m = b.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n] = a * h
    big[:n, n:] = b * h
    e = scipy.linalg.expm(big)
    return e[:n, :n], e[:n, n:]


def van_loan(a: np.ndarray, q: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(Φ, Qd) of ``x' = A·x + w``, w white with intensity ``q`` (n×n), over a step ``h`` (Van Loan 1978).

    expm([[−A, Q], [0, Aᵀ]]·h) holds Φ⁻¹·Qd in its upper right block and Φᵀ in
    its lower right; Qd = ∫0^h e^{Aτ}·Q·e^{Aᵀτ} dτ is returned symmetrised.
    """
    a = np.asarray(a, dtype=float)
    n = a.shape[0]
    big = np.zeros((2 * n, 2 * n))
    big[:n, :n] = -a * h
    big[:n, n:] = np.asarray(q, dtype=float) * h
    big[n:, n:] = a.T * h
    e = scipy.linalg.expm(big)
    phi = e[n:, n:].T
    qd = phi @ e[:n, n:]
    return phi, (qd + qd.T) / 2


def foh(a: np.ndarray, b: np.ndarray, h: float, extra_zoh: np.ndarray | None = None) -> FOH:
    """Exact FOH discretisation of ``x' = A·x + B·u`` with step ``h``.

    ``extra_zoh`` (n×m) is an input matrix driven by u' (piecewise constant
    under FOH: (u[k+1] − u[k])/h), used for the δ' term of Eq. 1.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float).reshape(a.shape[0], -1)
    n, m = b.shape
    big = np.zeros((n + 2 * m, n + 2 * m))
    big[:n, :n] = a * h
    big[:n, n:n + m] = b * h
    big[n:n + m, n + m:] = np.eye(m)
    e = scipy.linalg.expm(big)
    phi = e[:n, :n]
    gamma_a = e[:n, n:n + m]
    gamma1 = e[:n, n + m:]
    gamma0 = gamma_a - gamma1
    if extra_zoh is not None:
        gamma_z = zoh(a, extra_zoh, h)[1]
        gamma0 = gamma0 - gamma_z / h
        gamma1 = gamma1 + gamma_z / h
    b_xi = gamma0 + phi @ gamma1
    return FOH(phi, gamma0, gamma1, b_xi, make_recursion(phi, b_xi, generator=a * h))


def run(rec: Recursion, u: np.ndarray, xi0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """ξ[0..N−1] (n×N) from ξ[0] = ``xi0`` for inputs u (m×N), and ξ[N]."""
    u = np.asarray(u, dtype=float)
    if rec.modes is None:
        xi, xi_end = _block_recursion(rec.m, mix(rec.b, u).T, np.asarray(xi0, dtype=float))
        return xi.T, xi_end
    modes = rec.modes
    eta0 = modes.inv @ np.asarray(xi0, dtype=complex)
    forcing = mix(modes.forcing, u)  # one row per real pole, two (re, im) per conjugate pair
    rows = np.empty_like(forcing)
    after = np.empty(len(rows))  # the rows one sample past the end: ξ[N] = back·after
    for r, lam, i in modes.filters:
        if lam.imag == 0:
            f = forcing[r]
            rows[r] = scipy.signal.lfilter([0.0, 1.0], [1.0, -lam.real], f, zi=[eta0[i].real])[0]
            after[r] = lam.real * rows[r, -1] + f[-1]
        else:
            f = forcing[r] + 1j * forcing[r + 1]
            eta = scipy.signal.lfilter([0.0, 1.0], [1.0, -lam], f, zi=[eta0[i]])[0]
            rows[r], rows[r + 1] = eta.real, eta.imag
            nxt = lam * eta[-1] + f[-1]
            after[r], after[r + 1] = nxt.real, nxt.imag
    return mix(modes.back, rows), modes.back @ after


def propagate(d: FOH, u: np.ndarray, xi0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """States x[0..N−1] (n×N) for inputs u (m×N) from ξ[0] = ``xi0``, and ξ[N]."""
    xi, xi_end = run(d.recursion, u, xi0)
    return xi + mix(d.gamma1, u), xi_end


@dataclass(frozen=True)
class Lifted:
    """The block-lifted form of ξ[k+1] = Φ·ξ[k] + w[k] over blocks of ``block`` samples."""

    block: int
    powers: np.ndarray    # block×n×n: Φ^j
    inside: np.ndarray    # (block·n)²: the forced response within a block
    to_end: np.ndarray    # n×(block·n): the forced response at the block's end
    phi: np.ndarray
    phi_block: np.ndarray
    b: np.ndarray         # n×m input matrix folded in (the identity when none was)


def lift(phi: np.ndarray, block: int = BLOCK, b: np.ndarray | None = None) -> Lifted:
    """The matrices of :func:`run_lifted` for Φ (computed once, used for many runs); with ``b``
    (n×m) the recursion is ξ[k+1] = Φ·ξ[k] + B·u[k] and :func:`run_lifted` takes u (N×m)."""
    n = phi.shape[0]
    powers = [np.eye(n)]
    for _ in range(block):
        powers.append(phi @ powers[-1])
    # Within a block: ξ[j] = Φ^j·ξ[0] + Σ_{i<j} Φ^{j−1−i}·w[i].
    inside = np.zeros((block * n, block * n))
    for j in range(1, block):
        for i in range(j):
            inside[j * n:(j + 1) * n, i * n:(i + 1) * n] = powers[j - 1 - i]
    to_end = np.hstack([powers[block - 1 - i] for i in range(block)])
    b_last = np.eye(n)
    if b is not None:  # fold B into the block matrices: one product fewer per run
        spread = np.kron(np.eye(block), b)
        inside, to_end, b_last = inside @ spread, to_end @ spread, b
    return Lifted(block, np.array(powers[:block]), inside, to_end, phi, powers[block], b_last)


def run_lifted(lifted: Lifted, w: np.ndarray, xi0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """ξ[0..N−1] (N×n) and ξ[N] of ξ[k+1] = Φ·ξ[k] + B·w[k] for w (N×m): a few matrix products per
    block instead of a Python step per sample."""
    block = lifted.block
    n_steps, m = w.shape
    n = lifted.phi.shape[0]
    n_blocks = -(-n_steps // block)
    wb = np.zeros((n_blocks * block, m))
    wb[:n_steps] = w
    wb = wb.reshape(n_blocks, block * m)
    forced = (wb @ lifted.inside.T).reshape(n_blocks, block, n)
    ends = wb @ lifted.to_end.T
    starts = np.empty((n_blocks + 1, n))
    starts[0] = xi0
    phi_block = lifted.phi_block
    for b in range(n_blocks):
        starts[b + 1] = phi_block @ starts[b] + ends[b]
    free = np.einsum("jkl,bl->bjk", lifted.powers, starts[:-1])
    xi = (free + forced).reshape(-1, n)
    if n_steps == n_blocks * block:
        return xi, starts[-1]
    return xi[:n_steps], lifted.phi @ xi[n_steps - 1] + lifted.b @ w[-1]


def _block_recursion(phi: np.ndarray, w: np.ndarray, xi0: np.ndarray):
    """ξ[k+1] = Φ·ξ[k] + w[k] without eigenvectors, BLOCK samples per matrix product."""
    return run_lifted(lift(phi), w, xi0)
