"""The identifiers that fit the heading from the rudder, one per model structure, and the selection.

* ``first-order`` — :mod:`~workbench.identification.heading.first_order`
* ``nonlinear`` — :mod:`~workbench.identification.heading.nonlinear` (Norrbin)
* ``output-error`` — :mod:`~workbench.identification.heading.output_error` (Eq. 1, second order)
* ``auto`` — :mod:`~workbench.identification.quality.selection`: every structure, the simplest the data support

``auto`` fits a long log decimated (:mod:`~workbench.identification.heading.decimate`);
the single-structure methods fit every sample. All start from the same prepared log (:func:`~workbench.identification.heading.prepare.prepare`)
and the first-order fit, which gives the second-order and nonlinear fits
their start and every result its reference for sign and fit.
"""

from __future__ import annotations

import time
from dataclasses import replace

from workbench.identification.heading import first_order
from workbench.identification.heading import nonlinear
from workbench.identification.heading import nonlinear_second
from workbench.identification.heading import output_error
from workbench.data.records import Log
from workbench.identification.assembly import finish
from workbench.identification.options import IdentifyOptions
from workbench.identification.result import IdentificationResult
from workbench.identification.quality import selection
from workbench.identification.heading.decimate import PROBE_SAMPLES, coarse_first_order, for_fitting
from workbench.identification.quality.manoeuvre import manoeuvre_report
from workbench.identification.heading.prepare import prepare
from workbench.identification.quality.validation import full_rate_whiteness, held_out_fit
from workbench.identification.models.structures import FIRST, NONLINEAR, NONLINEAR_SECOND, SECOND


#: Training samples above which the first-order fit starts from a coarse copy's answer.
LONG_TRAINING = 4 * PROBE_SAMPLES


def _first(log, options):
    D = prepare(log, options)
    psi, delta = D.psi[:D.n_train], D.delta[:D.n_train]
    # A long log is searched near the 1/T of a low-passed coarse copy, which also sizes the
    # initial-state window: every trial of the full search costs one filter and one
    # least-squares solve over all the training samples.
    coarse = coarse_first_order(psi, delta, D.h, D.state0[:2]) if D.n_train > LONG_TRAINING else None
    if coarse is None:
        fo = first_order.fit_first_order(psi, delta, D.h, D.state0[:2])
        a_guess = fo.model.inv_T
    else:
        fo, a_guess = coarse, coarse.model.inv_T
    D.with_window(fo.model.T)
    # (re)fit with the initial state read over the window sized for this ship
    fo = first_order.fit_first_order(psi, delta, D.h, D.state0[:2], a_guess=a_guess)
    return D, fo


def _note_decimation(D, decimation) -> None:
    D.settings["decimation"] = decimation
    D.outliers_replaced += decimation.get("outliers_replaced", 0)
    D.settings["outliers_replaced"] = D.outliers_replaced


def fit_structure(name, log, options, D, fo, linear=None):
    """One structure's result on the prepared data (``linear``: the second-order fit, the Norrbin one's start)."""
    started = time.perf_counter()
    if name == NONLINEAR_SECOND:
        linear = linear or output_error.fit_output_error(log, options, D, fo)
        res = nonlinear_second.fit(D, options, fo, linear)
    elif name == FIRST:
        res = first_order.fit(D, options, fo)
    elif name == NONLINEAR:
        res = nonlinear.fit(D, options, fo)
    else:
        res = output_error.fit_output_error(log, options, D, fo)
    return finish(res, runtime_s=time.perf_counter() - started)


def _first_held_out(D, fo):
    """The first-order ``heading_fit_percent`` its validation would give (None without a held-out part)."""
    if D.psi.size - D.n_train < 10:
        return None
    return held_out_fit(fo.model, D.t, D.psi, D.delta, D.n_train, D.window)


def _single(name, log, options):
    started = time.perf_counter()
    D, fo = _first(log, options)
    D.settings["decimation"] = {"factor": 1}
    res = fit_structure(name, log, options, D, fo)
    # beside the first-order model only its held-out fit is read: no full validation of it
    compared = None if name == FIRST else selection.compare_with_first_model(res, fo.model, _first_held_out(D, fo))
    return finish(res, compared, manoeuvre_report(res, log, D, options), verdict=True,
                  runtime_s=time.perf_counter() - started)


def identify_first_order(log: Log, options: IdentifyOptions) -> IdentificationResult:
    return _single(FIRST, log, options)


def identify_nonlinear(log: Log, options: IdentifyOptions) -> IdentificationResult:
    return _single(NONLINEAR, log, options)


def identify_output_error(log: Log, options: IdentifyOptions) -> IdentificationResult:
    return _single(SECOND, log, options)


def identify_nonlinear_second_order(log: Log, options: IdentifyOptions) -> IdentificationResult:
    return _single(NONLINEAR_SECOND, log, options)


def _cubic_worth_fitting(results) -> bool:
    """Worth fitting the second-order Norrbin model: the linear second-order fit leaves coloured
    innovations (Ljung–Box p < 0.01), or the first-order Norrbin fit's n3 interval excludes 0."""
    nl, lin = results.get(NONLINEAR), results.get(SECOND)
    coloured = lin is not None and lin.metrics.get("residual_whiteness_p", 1.0) < 0.01
    return coloured or (nl is not None and (nl.ci95 or {}).get("n3/T", [0.0])[0] > 0)


def _second_order_state(D, fo) -> str:
    """How the second-order fit in ``auto`` treats the initial state.

    Near the integrator limit (the first-order 1/T interval reaches 0, or T is
    not well inside the training record) two free decays would act as a fitted
    ramp and parabola, so the state is read from the data and held
    ("measured"). A ship whose T the data clearly resolve gains nothing from
    that, and a noisy first-seconds estimate of r0 and r'0 would bias T2 and
    T3, so the decays are fitted ("fitted"); validation starts from the
    measured state either way.
    """
    _, ci, determined, _ = first_order.first_order_intervals(fo, D.h * D.n_train)
    T = fo.model.T
    resolved = "K" in determined and 0.0 < T < D.h * D.n_train / 3.0 and ci["1/T1"][0] > 0.0
    return "fitted" if resolved else "measured"


def _fit_all(log: Log, options: IdentifyOptions, names, only_needed: bool = True, progress=None):
    """(the log fitted, prepared data, each structure's result, the ones not fitted and why) of ``auto``.

    ``only_needed`` False fits the second-order Norrbin model even where the linear fits show no
    need of it; ``progress(done, total)`` after each structure.
    """
    # every structure starts from the state read from the data, so none can absorb a ramp in it
    # (and, starting from the first-order fit, fewer and shorter probes suffice)
    log, decimation = for_fitting(log, options)
    D, fo = _first(log, options)
    _note_decimation(D, decimation)
    options = replace(options, output_error=replace(options.output_error, initial_state=_second_order_state(D, fo),
                                                    starts=2, probe_samples=2_000))
    results = {}
    failures = {}
    for i, name in enumerate(names):
        if only_needed and name == NONLINEAR_SECOND and SECOND in results and not _cubic_worth_fitting(results):
            failures[name] = ("not fitted: the second-order innovations are white and the first-order Norrbin "
                              "fit shows no cubic yaw damping")
            continue
        try:
            results[name] = fit_structure(name, log, options, D, fo, linear=results.get(SECOND))
        except Exception as exc:  # noqa: BLE001 — a structure that cannot be fitted is reported, not fatal
            from workbench.errors import WorkbenchError

            if not isinstance(exc, WorkbenchError):
                raise
            failures[name] = str(exc)
        if progress is not None:
            progress(i + 1, len(names))
    return log, D, results, failures


def fit_structures(log: Log, options: IdentifyOptions, names, progress=None) -> tuple[dict, dict]:
    """({structure: its result}, {structure: why it was not fitted}) of each of ``names``, fitted as
    ``auto`` fits them: on the decimated log (:mod:`~workbench.identification.heading.decimate`) from
    one prepared log and one first-order start. The results' overlays are on the decimated instants."""
    names = tuple(names)
    wanted = names if FIRST in names else (FIRST, *names)
    _, _, results, failures = _fit_all(log, options, wanted, only_needed=False, progress=progress)
    return {k: v for k, v in results.items() if k in names}, {k: v for k, v in failures.items() if k in names}


def identify_auto(log: Log, options: IdentifyOptions) -> IdentificationResult:
    started = time.perf_counter()
    names = options.structures if FIRST in options.structures else (FIRST, *options.structures)
    full_rate = log
    log, D, results, failures = _fit_all(log, options, names)
    chosen, table, found = selection.select(results, failures, D)
    whiteness = full_rate_whiteness(chosen.model, full_rate, D)
    return finish(chosen, *found, whiteness, manoeuvre_report(chosen, log, D, options), method="auto", selection=table,
                  verdict=True, runtime_s=time.perf_counter() - started)
