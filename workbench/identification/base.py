"""The shared interface of every identifier: one registry, one result type.

An identifier is a function ``fit(log, options) -> IdentificationResult``
registered under a name with :func:`register`. The CLI (``identify``,
``reproduce``, ``compare``) and the app look methods up by that name, so
they treat the article's LS-SVR / RW-LSSVR and this project's estimators
alike.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..errors import NotIdentifiableError
from ..records import Log


@dataclass(frozen=True)
class IdentifyOptions:
    """Settings shared by all identifiers.

    Attributes
    ----------
    train_fraction : first fraction of samples used to fit (article Step 4: 0.6)
    eso_omega0 : ESO bandwidth, rad/s, for the ESO-based methods (article: 45)
    eso_discretisation : ``"tustin"`` (default) or ``"euler"`` (the article's Eq. 11)
    T_m : steering-gear time constant, s, when known (used to form δ' from δ_c)
    seed : random seed for stochastic parts (artificial bee colony, multistarts)
    abc : run the artificial bee colony to tune C (article); else leave-one-out only
    extra : method-specific settings
    """

    train_fraction: float = 0.6
    eso_omega0: float = 45.0
    eso_discretisation: str = "tustin"
    T_m: float | None = None
    seed: int = 0
    abc: bool = True
    extra: dict = field(default_factory=dict)


@dataclass
class IdentificationResult:
    """What an identifier found.

    Attributes
    ----------
    method : registry name
    K : 1/s; T1, T2, T3 : s (T1 ≥ T2)
    bias : intercept b of Eq. 23 (rad/s³), or the rudder offset (rad) for
        output-error methods; see ``settings["bias_unit"]``
    theta : regression coefficients of Eq. 29 where the method has them
    settings : what was used (C, ω0, iterations, outliers removed, ...)
    metrics : validation metrics (``rmse_r_ddot``, ``r2_r_ddot``,
        ``heading_fit_percent``, ...)
    stderr, ci95 : standard errors and 95 % intervals per parameter
        (``{"K": (lo, hi), ...}``), where the method provides them
    warnings : human-readable caveats (e.g. T2/T3 not identifiable)
    series : arrays for plots (``t_val``, ``r_ddot_target``, ``r_ddot_pred``,
        ``heading_val``, ``heading_sim``), SI units
    runtime_s : wall time of the fit
    """

    method: str
    K: float
    T1: float
    T2: float
    T3: float
    bias: float = 0.0
    theta: np.ndarray | None = None
    settings: dict = field(default_factory=dict)
    metrics: dict = field(default_factory=dict)
    stderr: dict | None = None
    ci95: dict | None = None
    warnings: list = field(default_factory=list)
    series: dict = field(default_factory=dict)
    runtime_s: float = 0.0

    @property
    def T(self) -> float:
        """First-order Nomoto time constant T1 + T2 − T3, s."""
        return self.T1 + self.T2 - self.T3

    def params(self) -> dict:
        return {"K": self.K, "T1": self.T1, "T2": self.T2, "T3": self.T3}

    def to_json(self) -> dict:
        """JSON-ready dict; K, T1, T2, T3 at the top level."""
        def clean(v):
            if isinstance(v, np.ndarray):
                return v.tolist()
            if isinstance(v, (np.floating, np.integer)):
                return v.item()
            if isinstance(v, dict):
                return {k: clean(x) for k, x in v.items()}
            if isinstance(v, (list, tuple)):
                return [clean(x) for x in v]
            return v
        return {
            "method": self.method, "K": self.K, "T1": self.T1, "T2": self.T2, "T3": self.T3,
            "T": self.T, "bias": self.bias,
            "theta": clean(self.theta) if self.theta is not None else None,
            "settings": clean(self.settings), "metrics": clean(self.metrics),
            "stderr": clean(self.stderr), "ci95": clean(self.ci95),
            "warnings": list(self.warnings), "runtime_s": self.runtime_s,
        }


Identifier = Callable[[Log, IdentifyOptions], IdentificationResult]

_REGISTRY: dict[str, tuple[Identifier, str]] = {}


def register(name: str, summary: str):
    """Decorator: make ``fit`` selectable as ``--method name``."""
    def wrap(fit: Identifier) -> Identifier:
        _REGISTRY[name] = (fit, summary)
        return fit
    return wrap


def methods() -> dict[str, str]:
    """Registered method names and one-line summaries."""
    from . import _load_all  # noqa: F401  (imports every identifier module)
    return {k: v[1] for k, v in _REGISTRY.items()}


def get(name: str) -> Identifier:
    from . import _load_all  # noqa: F401
    try:
        return _REGISTRY[name][0]
    except KeyError:
        raise NotIdentifiableError(
            f"unknown identification method {name!r}; choose one of {', '.join(_REGISTRY)}"
        ) from None


def log_arrays(log: Log, min_samples: int = 100) -> tuple[np.ndarray, np.ndarray, float]:
    """(heading, rudder, Δt) of a log every identifier can use, or a specific NotIdentifiableError.

    Checks what all methods need: enough samples, finite values, a uniform
    time grid (:func:`workbench.logio.read_log_csv` resamples jittered logs)
    and a rudder that moves.
    """
    psi = np.asarray(log.heading, dtype=float)
    delta = np.asarray(log.rudder, dtype=float)
    if psi.size < min_samples:
        raise NotIdentifiableError(f"the log has {psi.size} samples; at least {min_samples} are needed")
    if not (np.all(np.isfinite(psi)) and np.all(np.isfinite(delta))):
        raise NotIdentifiableError("heading or rudder contains NaN or infinite values")
    steps = np.diff(np.asarray(log.t, dtype=float))
    h = float(np.median(steps))
    if not h > 0 or np.max(np.abs(steps - h)) > 1e-6 * h + 1e-9:
        raise NotIdentifiableError("identification needs a uniform time grid (resample the log)")
    if np.ptp(delta) == 0:
        raise NotIdentifiableError("the rudder never moves: nothing excites the heading dynamics")
    return psi, delta, h
