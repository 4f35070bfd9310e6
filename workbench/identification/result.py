"""What an identifier returns: one frozen result, one meaning per field, JSON-safe on request.

The model is one of :mod:`workbench.identification.models.structures`; K, T1, T2,
T3 (and T) are the second-order parameters it is equivalent to. The rudder
offset δ0 (rad, a constant yaw moment as an equivalent rudder angle) and
the intercept b of Eq. 29 (rad/s³) are separate fields: each method fills
the one it estimates and leaves the other None.

A result is never changed once made. The steps of an identifier return typed
parts — the :class:`Estimate` (method and model), :class:`Findings` (metrics,
settings, caveats), :class:`Intervals` and :class:`Validation` (with its
:class:`Overlay`) — and :func:`workbench.identification.assembly.finish`
builds the result from them in one step. Its dicts are :class:`FrozenDict`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from workbench.data.jsonsafe import NON_FINITE_KEY, to_jsonable

from workbench.identification.models.structures import NomotoModel, SecondOrderModel
from workbench.ship.vessels import first_order_T

PARAMETER_NAMES = ("K", "T1", "T2", "T3")


class FrozenDict(dict):
    """A dict that cannot be changed (JSON, ``dict(...)``, ``==`` and pickling work as for a dict)."""

    def _frozen(self, *args, **kwargs):
        raise TypeError("an identification result is frozen: assembly.finish builds a new one")

    __setitem__ = __delitem__ = clear = pop = popitem = setdefault = update = __ior__ = _frozen

    def __reduce__(self):
        return FrozenDict, (dict(self),)

    def __hash__(self):
        return id(self)


def freeze(value):
    """``value`` with every dict in it (through lists and tuples) a :class:`FrozenDict`."""
    if isinstance(value, dict):
        return FrozenDict({k: freeze(v) for k, v in value.items()})
    if isinstance(value, list):
        return [freeze(v) for v in value]
    if isinstance(value, tuple):
        return tuple(freeze(v) for v in value)
    return value


@dataclass(frozen=True)
class Overlay:
    """The series the workbench draws over the measured data (SI units, whole log).

    ``heading_predicted`` is the model's free run from the initial state
    estimated from the first seconds of the log, driven by the rudder the
    model saw; ``r_ddot_*`` (ψ''', rad/s³) only where the method's target is
    meaningful, from ``r_ddot_start`` on.
    """

    t: np.ndarray
    heading_measured: np.ndarray
    heading_predicted: np.ndarray
    heading_label: str
    validation_start: int
    r_ddot_target: np.ndarray | None = None
    r_ddot_predicted: np.ndarray | None = None
    r_ddot_label: str | None = None
    r_ddot_start: int = 0

    def validation_series(self) -> dict:
        """The overlay on the validation part: ``t_val``, ``heading_val``, ``heading_sim`` and, where
        the method has a meaningful ψ''' target, ``r_ddot_target``, ``r_ddot_pred``."""
        v = slice(self.validation_start, None)
        out = {"t_val": self.t[v], "heading_val": self.heading_measured[v], "heading_sim": self.heading_predicted[v]}
        if self.r_ddot_target is not None:
            k = max(self.validation_start - self.r_ddot_start, 0)
            out.update(r_ddot_target=self.r_ddot_target[k:], r_ddot_pred=self.r_ddot_predicted[k:])
        return out


@dataclass(frozen=True)
class Estimate:
    """What a fit found, the core of a result: the method and the model (δ0 in
    ``rudder_offset`` for fits of the heading from the rudder; the intercept b of Eq. 29,
    rad/s³, and θ for the regressions)."""

    method: str
    model: NomotoModel
    rudder_offset: float | None = None
    intercept: float | None = None
    theta: np.ndarray | None = None


@dataclass(frozen=True)
class Findings:
    """What one step adds to a result: numbers, what it used, caveats.

    ``warnings`` follow those before; ``leading`` ones (a disagreeing sign of K,
    instruments that are not noise-free) go before all others; ``determined``, when
    not None, the parameter names the data determine after this step.
    """

    metrics: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)
    warnings: tuple = ()
    leading: tuple = ()
    determined: tuple | None = None


@dataclass(frozen=True)
class Intervals(Findings):
    """Standard errors and 95 % intervals (``{"K": [lo, hi], ...}``), joining any earlier ones.

    ``covariance``, when given, is the 4×4 covariance of (K, T1, T2, T3) the standard
    errors of those four come from (its diagonal is their square).
    """

    stderr: dict = field(default_factory=dict)
    ci95: dict = field(default_factory=dict)
    covariance: np.ndarray | None = None


@dataclass(frozen=True)
class Validation(Findings):
    """The held-out checks (:mod:`~workbench.identification.quality.validation`): metrics, the
    overlay and, when the record turns out to determine less, what it determines."""

    overlay: Overlay | None = None


@dataclass(frozen=True)
class IdentificationResult:
    """What an identifier found; frozen, built by :func:`~workbench.identification.assembly.finish`.

    Attributes
    ----------
    method : registry name
    model : the identified :data:`~workbench.identification.models.structures.NomotoModel`
    rudder_offset : δ0, rad, for methods that fit the heading from the rudder; else None
    intercept : b of Eq. 29, rad/s³, for the regression methods; else None
    theta : Eq. 29 coefficients where the method has them
    determined : the parameter names the data determine (e.g. ("K/T1", "T2", "T3")
        in the integrator limit)
    stderr, ci95 : standard errors and 95 % intervals (``{"K": [lo, hi], ...}``)
    covariance : 4×4 covariance of (K, T1, T2, T3) in that order (:data:`PARAMETER_NAMES`),
        from the same computation as their standard errors (diagonal = stderr²), or None
        when the method gives only standard errors; the frequency band uses it
    metrics : validation numbers (``heading_fit_percent``, ...)
    settings : what was used (σ, input, covariance form, ...)
    warnings : caveats, human-readable (a tuple)
    overlay : :class:`Overlay` for plots
    selection : for ``auto``: one row per structure fitted and the reason for the choice
    runtime_s : wall time of the fit
    """

    method: str
    model: NomotoModel
    rudder_offset: float | None = None
    intercept: float | None = None
    theta: np.ndarray | None = None
    determined: tuple = PARAMETER_NAMES
    stderr: dict | None = None
    ci95: dict | None = None
    metrics: dict = field(default_factory=FrozenDict)
    settings: dict = field(default_factory=FrozenDict)
    warnings: tuple = ()
    overlay: Overlay | None = None
    selection: dict | None = None
    runtime_s: float = 0.0
    covariance: np.ndarray | None = None

    def __post_init__(self):
        for name in ("stderr", "ci95", "metrics", "settings", "selection"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, freeze(dict(value)))
        object.__setattr__(self, "warnings", tuple(self.warnings))
        object.__setattr__(self, "determined", tuple(self.determined))
        if self.covariance is not None:
            cov = np.array(self.covariance, dtype=float)
            if cov.shape != (len(PARAMETER_NAMES),) * 2:
                raise ValueError(f"the covariance must be 4×4 over {PARAMETER_NAMES}, not of shape {cov.shape}")
            cov = 0.5 * (cov + cov.T)  # symmetric to the last digit (a product J·Σ·Jᵀ is so only to rounding)
            cov.setflags(write=False)
            object.__setattr__(self, "covariance", cov)

    def field_values(self) -> dict:
        """Every field by name (what :func:`~workbench.identification.assembly.finish` starts from)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @property
    def structure(self) -> str:
        return self.model.structure

    @property
    def K(self) -> float:
        return float(self.model.params()["K"])

    @property
    def T1(self) -> float:
        return float(self.model.params()["T1"])

    @property
    def T2(self) -> float:
        return float(self.model.params()["T2"])

    @property
    def T3(self) -> float:
        return float(self.model.params()["T3"])

    @property
    def T(self) -> float:
        """First-order Nomoto time constant T1 + T2 − T3, s."""
        return first_order_T(self.T1, self.T2, self.T3)

    @property
    def K_over_T(self) -> float:
        """K/T1 (1/s²), the combination a nearly marginally stable ship's data determine."""
        return float(self.model.K_over_T)

    def params(self) -> dict:
        return dict(self.model.params())

    def to_dict(self) -> dict:
        """JSON-safe dict: no NaN or infinity (null, with what was there and why under ``non_finite``)."""
        model = {"structure": self.structure, **{k: getattr(self.model, k) for k in
                                                 self.model.__dataclass_fields__}}
        out = {"method": self.method, "structure": self.structure,
               **{k: getattr(self, k) for k in PARAMETER_NAMES}, "T": self.T, "K_over_T1": self.K_over_T,
               "rudder_offset_rad": self.rudder_offset, "intercept_rad_s3": self.intercept,
               "model": model, "determined": list(self.determined),
               "theta": self.theta, "stderr": self.stderr, "ci95": self.ci95, "metrics": self.metrics,
               "settings": self.settings, "warnings": list(self.warnings), "selection": self.selection,
               "runtime_s": self.runtime_s,
               "covariance": None if self.covariance is None else
               {"names": list(PARAMETER_NAMES), "matrix": self.covariance.tolist()}}
        if isinstance(self.model, SecondOrderModel) or hasattr(self.model, "n3"):
            out["model"]["T"] = self.model.T
        clean, replaced = to_jsonable(out, explain=lambda path, value: _why_not_finite(path, value, self))
        if replaced:
            clean[NON_FINITE_KEY] = replaced
        return clean


def _why_not_finite(path: str, value: float, result: IdentificationResult) -> str:
    if path in ("K", "T1", "T", "model.T") and "K/T1" in result.determined:
        return "not determined: the data show a pure integrator, only K/T1 is determined"
    if math.isnan(value):
        return "undefined for this model or log"
    return "infinite for this model or log"
