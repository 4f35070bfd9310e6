"""What an identifier returns: one typed result, one meaning per field, JSON-safe on request.

The model is one of :mod:`workbench.identification.models.structures`; K, T1, T2,
T3 (and T) are the second-order parameters it is equivalent to. The rudder
offset δ0 (rad, a constant yaw moment as an equivalent rudder angle) and
the intercept b of Eq. 29 (rad/s³) are separate fields: each method fills
the one it estimates and leaves the other None.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from workbench.data.jsonsafe import NON_FINITE_KEY, to_jsonable

from workbench.identification.models.structures import NomotoModel, SecondOrderModel
from workbench.ship.vessels import first_order_T

PARAMETER_NAMES = ("K", "T1", "T2", "T3")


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


@dataclass
class IdentificationResult:
    """What an identifier found.

    Attributes
    ----------
    method : registry name
    model : the identified :data:`~workbench.identification.models.structures.NomotoModel`
    rudder_offset : δ0, rad, for methods that fit the heading from the rudder; else None
    intercept : b of Eq. 29, rad/s³, for the regression methods; else None
    theta : Eq. 29 coefficients where the method has them
    determined : the parameter names the data determine (e.g. ("K/T1", "T2", "T3")
        in the integrator limit)
    stderr, ci95 : standard errors and 95 % intervals (``{"K": (lo, hi), ...}``)
    metrics : validation numbers (``heading_fit_percent``, ...)
    settings : what was used (σ, input, covariance form, ...)
    warnings : caveats, human-readable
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
    metrics: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)
    overlay: Overlay | None = None
    selection: dict | None = None
    runtime_s: float = 0.0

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

    @property
    def series(self) -> dict:
        """The overlay on the validation part under the earlier key names (``t_val``, ``heading_sim``, ...)."""
        o = self.overlay
        if o is None:
            return {}
        v = slice(o.validation_start, None)
        out = {"t_val": o.t[v], "heading_val": o.heading_measured[v], "heading_sim": o.heading_predicted[v]}
        if o.r_ddot_target is not None:
            k = max(o.validation_start - o.r_ddot_start, 0)
            out.update(r_ddot_target=o.r_ddot_target[k:], r_ddot_pred=o.r_ddot_predicted[k:])
        return out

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
               "runtime_s": self.runtime_s}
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
