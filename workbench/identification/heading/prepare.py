"""The log as the heading-fitting identifiers see it: cleaned, split, with σ, input and initial state.

One place for what ``first-order``, ``nonlinear``, ``output-error`` and
``auto`` share: the checks of :func:`~workbench.identification.base.log_arrays`,
the outlier filter (:func:`~workbench.identification.quality.noise.hampel`; on the rudder
:func:`~workbench.identification.heading.rudder_kinks.rudder_spikes`, which keeps its corners), the
train/held-out split (article Step 4), the sensor σ (options, else estimated
from third differences, floored by the quantisation step), the rudder that
drives the model (measured, its corners folded in on an exact channel, or the command through
the fitted steering gear,
:func:`~workbench.identification.heading.gear.select_input`), and the initial state
(ψ0, r0, r'0) from the first seconds (:func:`~workbench.identification.quality.validation.initial_state`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from workbench.data.records import Log, split_index
from workbench.identification.base import log_arrays
from workbench.identification.heading.gear import select_input
from workbench.identification.heading.rudder_kinks import rudder_spikes
from workbench.identification.quality.noise import hampel, sensor_sigma
from workbench.identification.options import IdentifyOptions
from workbench.identification.quality.validation import initial_state, noise_floor, noise_window, state_window

#: Initial-state window before any model is known, s (refined from the first-order T).
FIRST_WINDOW_S = 2.0


@dataclass
class LogData:
    t: np.ndarray
    psi: np.ndarray           # heading, outliers replaced
    delta: np.ndarray         # the rudder that drives the model
    delta_measured: np.ndarray
    h: float
    n_train: int
    sigma_heading: float
    sigma_rudder: float       # measured-rudder noise
    sigma_rudder_in_model: float
    sigma_source: str
    input_label: str
    gear: object
    outliers_replaced: int
    window: int
    state0: tuple
    warnings: list = field(default_factory=list)
    settings: dict = field(default_factory=dict)
    input_sensitivity: np.ndarray | None = None   # ∂(model rudder)/∂T_m when set with the input

    def with_window(self, time_scale: float) -> "LogData":
        """The same data with the initial-state window sized for a model time scale (s) and the noise."""
        longest = state_window(self.h, self.psi.size, time_scale)
        floor = noise_floor(self.psi[:self.n_train], self.sigma_heading)
        self.window = noise_window(self.psi, self.h, floor, longest)
        self.state0 = initial_state(self.psi, self.h, 0, self.window)
        self.settings["initial_state_window_s"] = self.window * self.h
        return self


def prepare(log: Log, options: IdentifyOptions, min_samples: int = 50) -> LogData:
    psi, delta, h = log_arrays(log, min_samples=min_samples)
    n_outliers = 0
    if options.output_error.outliers == "hampel":
        psi, bad = hampel(psi)
        delta, bad_d = rudder_spikes(delta)
        n_outliers = int(bad.sum() + bad_d.sum())
    n_train = split_index(psi.size, options.train_fraction)
    if n_train < 20 or psi.size - n_train < 10:
        from workbench.errors import NotIdentifiableError

        raise NotIdentifiableError(f"train_fraction {options.train_fraction:g} leaves {n_train} training and "
                                   f"{psi.size - n_train} held-out samples; at least 20 and 10 are needed")
    if options.sigma_heading is not None and options.sigma_rudder is not None:
        s_psi, s_delta, source = options.sigma_heading, options.sigma_rudder, "options"
    else:
        s_psi = options.sigma_heading if options.sigma_heading is not None else sensor_sigma(psi[:n_train])
        s_delta = options.sigma_rudder if options.sigma_rudder is not None else sensor_sigma(delta[:n_train])
        source = "estimated from third differences and the quantisation step"
    chosen = log.meta.get("model_input")  # chosen at the full rate before decimation
    if chosen is None:
        model_delta, label, gear, warnings = select_input(log, delta, n_train, h, s_delta, options)
        sensitivity = None
    else:
        model_delta = delta if chosen["rudder"] is None else np.asarray(chosen["rudder"], dtype=float)
        label, gear, warnings, sensitivity = chosen["label"], chosen["gear"], chosen["warnings"], chosen["sensitivity"]
    window = int(np.clip(FIRST_WINDOW_S / h, 10, max(10, 0.05 * psi.size)))
    data = LogData(t=np.asarray(log.t, dtype=float), psi=psi, delta=model_delta, delta_measured=delta, h=h,
                   n_train=n_train, sigma_heading=float(s_psi), sigma_rudder=float(s_delta),
                   sigma_rudder_in_model=float(s_delta) if label.startswith("measured rudder") else 0.0,
                   sigma_source=source, input_label=label, gear=gear, outliers_replaced=n_outliers,
                   window=window, state0=initial_state(psi, h, 0, window), warnings=list(warnings),
                   input_sensitivity=sensitivity)
    data.settings.update(sigma_heading=data.sigma_heading, sigma_rudder=data.sigma_rudder,
                         sigma_rudder_in_model=data.sigma_rudder_in_model, sigma_source=source, input=label,
                         outliers_replaced=n_outliers, train_samples=n_train,
                         initial_state_window_s=window * h)
    return data
