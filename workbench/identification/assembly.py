"""The one step that builds an identification result: :func:`finish`.

An identifier's steps return parts (:mod:`workbench.identification.result`):
the estimate, what preparing the log used, the intervals, the validation,
comparisons and the manoeuvre report. :func:`finish` joins them, in the order
given, into one frozen :class:`~workbench.identification.result.IdentificationResult`
and, on request, adds the one-line verdict
(:mod:`~workbench.identification.quality.verdict`) that reads all of them.
"""

from __future__ import annotations

from workbench.identification.quality.verdict import verdict as verdict_of
from workbench.identification.result import (PARAMETER_NAMES, Estimate, Findings, IdentificationResult,
                                             Intervals, Validation)


def finish(base: Estimate | IdentificationResult, *parts: Findings | None, method: str | None = None,
           selection: dict | None = None, runtime_s: float | None = None,
           verdict: bool = False) -> IdentificationResult:
    """The result of ``base`` (an estimate, or a result to build on) with ``parts`` joined in order.

    Metrics and settings of a later part add to (and override) earlier ones; warnings
    follow in order, a part's ``leading`` ones before all; intervals join the earlier
    ones; the last ``determined``, overlay and covariance of (K, T1, T2, T3) given hold (standard
    errors of those four given without a covariance drop the earlier one). ``method``, ``selection`` and
    ``runtime_s`` replace those of ``base``; ``verdict`` puts the one-line verdict under
    ``settings["verdict"]`` (and ``selection["verdict"]``). ``None`` parts are skipped.
    """
    if isinstance(base, IdentificationResult):
        f = base.field_values()
    else:
        f = {"method": base.method, "model": base.model, "rudder_offset": base.rudder_offset,
             "intercept": base.intercept, "theta": base.theta, "determined": PARAMETER_NAMES,
             "stderr": None, "ci95": None, "metrics": {}, "settings": {}, "warnings": (), "overlay": None,
             "selection": None, "runtime_s": 0.0, "covariance": None}
    metrics, settings, warnings = dict(f["metrics"]), dict(f["settings"]), list(f["warnings"])
    for part in parts:
        if part is None:
            continue
        metrics.update(part.metrics)
        settings.update(part.settings)
        warnings = [*part.leading, *warnings, *part.warnings]
        if isinstance(part, Intervals):
            f["stderr"] = {**(f["stderr"] or {}), **part.stderr}
            f["ci95"] = {**(f["ci95"] or {}), **part.ci95}
            if part.covariance is not None:
                f["covariance"] = part.covariance
            elif any(name in part.stderr for name in PARAMETER_NAMES):
                f["covariance"] = None  # new standard errors without their covariance: the old one no longer fits
        if isinstance(part, Validation) and part.overlay is not None:
            f["overlay"] = part.overlay
        if part.determined is not None:
            f["determined"] = part.determined
    for name, value in (("method", method), ("selection", selection), ("runtime_s", runtime_s)):
        if value is not None:
            f[name] = value
    f.update(metrics=metrics, settings=settings, warnings=tuple(warnings))
    result = IdentificationResult(**f)
    if not verdict:
        return result
    line = verdict_of(result)
    f["settings"] = {**settings, "verdict": line}
    if f["selection"] is not None:
        f["selection"] = {**f["selection"], "verdict": line}
    return IdentificationResult(**f)
