"""Settings of the identifiers: one frozen dataclass for what they share, one per method family.

Unknown names raise ``TypeError`` (a typo is never silently ignored) and
every value is checked when the options are made
(:class:`~workbench.errors.InvalidParametersError`, one line naming it).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from workbench.data.checks import non_negative, one_of, positive
from workbench.errors import InvalidParametersError
from workbench.observers import DISCRETISATIONS

#: Model structures the selection can fit, simplest first.
STRUCTURES = ("first-order", "nonlinear", "second-order", "nonlinear-second-order")


def _finite_positive(name: str, value, allow_none: bool = True):
    if not (value is None and allow_none):
        positive(name, value)


@dataclass(frozen=True)
class OutputErrorOptions:
    """The second-order prediction-error fit (``output-error``).

    input : ``"auto"`` (the rudder command through the fitted gear when logged and
        consistent), ``"measured"``, ``"command"`` (the command even if the gear
        does not explain the measured rudder)
    starts : T1 values of the start grid (two T2/T1 ratios each)
    probe_nfev : evaluations of each start's short search
    probe_samples : samples (every q-th) the start probes use at most
    noise_model : fit the ARIMA(0,1,1) heading-noise pole c (else plain output error)
    outliers : ``"hampel"`` (replace isolated spikes) or ``"none"``
    initial_state : ``"fitted"`` (ψ0 and the two free decays are linear parameters of the fit: the
        efficient choice when the model is right) or ``"measured"`` (ψ0, r0, r'0 read from the
        first seconds and held: no free decay can absorb a ramp; the ``auto`` selection's choice)
    """

    input: str = "auto"
    starts: int = 4
    probe_nfev: int = 16
    probe_samples: int = 10_000
    noise_model: bool = True
    outliers: str = "hampel"
    initial_state: str = "fitted"

    def __post_init__(self):
        one_of("output_error.input", self.input, ("auto", "measured", "command"))
        one_of("output_error.initial_state", self.initial_state, ("fitted", "measured"))
        one_of("output_error.outliers", self.outliers, ("hampel", "none"))
        for name in ("starts", "probe_nfev", "probe_samples"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise InvalidParametersError(f"output_error.{name} must be a positive integer, got {v!r}")


@dataclass(frozen=True)
class RegressionOptions:
    """The regressions of Eq. 29 (``ls``, ``lssvr``, ``rw-lssvr``, ``svf-*``).

    C : fixed LS-SVR regularisation (standardised problem), else tuned
    max_tuning_samples : rows the C tuning uses at most
    svf_omega0 : state-variable filter bandwidth, rad/s, else adaptive
    iv_iterations : iterations of ``svf-iv``
    """

    C: float | None = None
    max_tuning_samples: int = 5_000
    svf_omega0: float | None = None
    iv_iterations: int = 8

    def __post_init__(self):
        _finite_positive("regression.C", self.C)
        _finite_positive("regression.svf_omega0", self.svf_omega0)
        for name in ("max_tuning_samples", "iv_iterations"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise InvalidParametersError(f"regression.{name} must be a positive integer, got {v!r}")


@dataclass(frozen=True)
class IdentifyOptions:
    """Settings shared by all identifiers.

    Attributes
    ----------
    train_fraction : first fraction of samples used to fit (article Step 4: 0.6), in (0, 1)
    eso_omega0 : ESO bandwidth, rad/s, for the ESO-based methods (article: 45)
    eso_discretisation : ``"tustin"`` (default) or ``"euler"`` (the article's Eq. 11)
    T_m : steering-gear time constant, s, when known
    seed : random seed for stochastic parts (artificial bee colony, multistarts)
    abc : run the artificial bee colony to tune C (article); else leave-one-out only
    sigma_heading, sigma_rudder : sensor noise σ, rad, when known (else estimated from the data)
    ship_length_m : ship length L, m, for K' = K·L/U and T' = T·U/L (with the log's speed)
    speed_drop_warning : relative speed loss above which the result says the speed was not constant
    structures : the model structures the ``auto`` selection fits
    output_error, regression : the method families' own settings
    """

    train_fraction: float = 0.6
    eso_omega0: float = 45.0
    eso_discretisation: str = "tustin"
    T_m: float | None = None
    seed: int = 0
    abc: bool = True
    sigma_heading: float | None = None
    sigma_rudder: float | None = None
    ship_length_m: float | None = None
    speed_drop_warning: float = 0.1
    structures: tuple = STRUCTURES
    output_error: OutputErrorOptions = field(default_factory=OutputErrorOptions)
    regression: RegressionOptions = field(default_factory=RegressionOptions)

    def __post_init__(self):
        tf = self.train_fraction
        if isinstance(tf, bool) or not isinstance(tf, (int, float)) or not (0.0 < tf < 1.0):
            raise InvalidParametersError(f"train_fraction must be a number strictly between 0 and 1, got {tf!r}")
        _finite_positive("eso_omega0", self.eso_omega0, allow_none=False)
        one_of("eso_discretisation", self.eso_discretisation, DISCRETISATIONS)
        _finite_positive("T_m", self.T_m)
        _finite_positive("ship_length_m", self.ship_length_m)
        for name in ("sigma_heading", "sigma_rudder"):
            if getattr(self, name) is not None:
                non_negative(name, getattr(self, name), "rad")
        _finite_positive("speed_drop_warning", self.speed_drop_warning, allow_none=False)
        if not self.structures or any(s not in STRUCTURES for s in self.structures):
            raise InvalidParametersError(f"structures must be a non-empty selection of {', '.join(STRUCTURES)}, "
                                         f"got {self.structures!r}")
        if not isinstance(self.output_error, OutputErrorOptions):
            raise InvalidParametersError("output_error must be an OutputErrorOptions")
        if not isinstance(self.regression, RegressionOptions):
            raise InvalidParametersError("regression must be a RegressionOptions")
