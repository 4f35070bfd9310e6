"""Identification of the Nomoto model from heading/rudder logs (article §3.3, Eq. 21–31, and beyond).

Modules, bottom up (no module imports one above it):

* ``response`` — the rudder-driven heading of the linear models (Eq. 1 in partial fractions)
* ``noise`` — sensor σ, outliers, the heading noise model, whiteness
* ``structures`` — first-order, second-order and nonlinear (Norrbin) models that simulate themselves
* ``result`` / ``options`` — the frozen result, the parts it is built from, and the settings
* ``assembly`` — :func:`~workbench.identification.assembly.finish`, the one step that builds a result
* ``base`` — the :class:`~workbench.identification.base.Identifier` protocol every method follows
* ``regression`` — Eq. 29 regressors and the θ ↔ (K, T1, T2, T3) map (Eq. 31, corrected)
* ``lssvr``, ``abc`` — LS-SVR / RW-LSSVR in the primal (Eq. 21–28, 30), bee colony (Table 3)
* ``article`` — the article's pipeline: ESO states → (RW-)LSSVR, plus least squares
* ``consistent`` — Eq. 29 on state-variable-filtered signals, instrumental variables
* ``uncertainty``, ``loop_bound``, ``validation``, ``gear``, ``prepare``, ``decimate``, ``manoeuvre`` — shared steps
  (``loop_bound``: the exact closed-loop Cramér–Rao bound; ``decimate``: long logs for ``auto``)
* ``first_order``, ``nonlinear``, ``output_error`` (with ``varpro``) — heading fits per structure
* ``kempf`` — Kempf's zigzag analysis as a first-order identifier
* ``selection`` — the simplest structure the data support (``auto``)

Use :func:`identify` with a method name from :func:`methods`.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from workbench.errors import NotIdentifiableError

if TYPE_CHECKING:
    from workbench.identification.base import Identifier
    from workbench.identification.options import IdentifyOptions
    from workbench.identification.result import IdentificationResult

#: Names this package offers, and the module each lives in. They load on first use
#: (PEP 562), so the command line can name the default method without scipy.signal.
_EXPORTS = {
    "STRUCTURES": "options", "IdentifyOptions": "options", "OutputErrorOptions": "options",
    "RegressionOptions": "options", "IdentificationResult": "result", "Overlay": "result",
    "FirstOrderModel": "models.structures", "NonlinearModel": "models.structures",
    "SecondOrderModel": "models.structures", "NonlinearSecondOrderModel": "models.structures",
}


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

DEFAULT_METHOD = "auto"

#: name → (module under workbench.identification, one-line summary); the registry, written out.
#: Each method is the module's ``identify_<name>`` (``-`` as ``_``), an
#: :class:`~workbench.identification.base.Identifier`. A method's module is imported when the
#: method is first asked for, so reading a log (and refusing a bad one) does not wait for every
#: identifier's libraries.
_METHODS = {
    "auto": ("heading.fits", "fits first-order, nonlinear and second-order models to the heading and reports the "
             "simplest the held-out data support, and why"),
    "first-order": ("heading.fits", "first-order Nomoto K, T (K/T and 1/T, regular at the integrator limit) from "
                    "the heading, initial state measured"),
    "nonlinear": ("heading.fits", "Norrbin nonlinear Nomoto T·r' + n1·r + n3·r³ = K·δ (directionally unstable "
                  "ships allowed)"),
    "nonlinear-second-order": ("heading.fits", "second-order Norrbin T1·T2·r'' + (T1+T2)·r' + r + n3·r³ = "
                               "K·(δ + δ0 + T3·δ'): output-error fit, linearised K, T1, T2, T3 with intervals"),
    "output-error": ("heading.fits", "second-order Nomoto K, T1, T2, T3: prediction-error fit of heading from "
                     "rudder, noise model, outlier filter, intervals and CRB"),
    "kempf": ("heading.kempf", "first-order Nomoto K, T by Kempf's zigzag analysis (Nomoto 1957): the integrated "
              "equation at the heading extremes and the returns to the course; zigzag logs only"),
    "rw-lssvr": ("regression.article", "article: ESO states + robust weighted LS-SVR, C by artificial bee colony"),
    "lssvr": ("regression.article", "article baseline: ESO states + plain LS-SVR, C by artificial bee colony"),
    "ls": ("regression.article", "ESO states + ordinary least squares with intercept"),
    "svf-ls": ("regression.consistent", "least squares on Eq. 29 with every signal through one state-variable "
               "filter"),
    "svf-lssvr": ("regression.consistent", "the article's LS-SVR on state-variable-filtered regressors"),
    "svf-rw-lssvr": ("regression.consistent", "the article's RW-LSSVR on state-variable-filtered regressors"),
    "svf-iv": ("regression.consistent", "iterated instrumental variables on filtered Eq. 29, instruments from a "
               "noise-free auxiliary model run (consistent under sensor noise)"),
}


def function_name(method: str) -> str:
    """The name of ``method``'s identifier in its module: ``identify_<method>``, ``-`` as ``_``."""
    return "identify_" + method.replace("-", "_")


def methods() -> dict[str, str]:
    """Method names and one-line summaries."""
    return {name: summary for name, (_, summary) in _METHODS.items()}


def get(name: str) -> Identifier:
    """The :class:`~workbench.identification.base.Identifier` registered as ``name``."""
    try:
        module = _METHODS[name][0]
    except (KeyError, TypeError):
        raise NotIdentifiableError(
            f"unknown identification method {name!r}; choose one of {', '.join(_METHODS)}") from None
    return getattr(importlib.import_module(f"{__name__}.{module}"), function_name(name))


def identify(log, method: str = DEFAULT_METHOD, options: IdentifyOptions | None = None) -> IdentificationResult:
    """Identify the Nomoto model of ``log`` with the named method.

    A steering-gear time constant the log's metadata states (``T_m_s``, what the workbench's
    recordings write) is used when ``options`` gives none, as the page's Identify does.
    """
    from dataclasses import replace

    from workbench.identification.options import IdentifyOptions

    options = options or IdentifyOptions()
    stated = log.meta.get("T_m_s") if isinstance(getattr(log, "meta", None), dict) else None
    if options.T_m is None and stated is not None:
        options = replace(options, T_m=float(stated))
    return get(method)(log, options)
