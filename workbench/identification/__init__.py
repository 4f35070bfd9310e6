"""Identification of K, T1, T2, T3 from heading/rudder logs (article §3.3, Eq. 21–31).

Modules:

* ``regression`` — Eq. 29 regressors and the θ ↔ (K, T1, T2, T3) map (Eq. 31, corrected)
* ``lssvr`` — LS-SVR / RW-LSSVR in the primal (Eq. 21–28, 30), the dual KKT check
* ``abc`` — artificial bee colony and leave-one-out tuning of C (Table 3)
* ``article`` — the article's pipeline: ESO states → (RW-)LSSVR, plus least squares
* ``consistent`` / ``output_error`` / ``uncertainty`` — estimators beyond the article

Use :func:`identify` with a method name from :func:`methods`.
"""

from __future__ import annotations

from .base import IdentificationResult, IdentifyOptions, get, methods, register  # noqa: F401

DEFAULT_METHOD = "output-error"


def identify(log, method: str = DEFAULT_METHOD, options: IdentifyOptions | None = None):
    """Identify the Nomoto parameters of ``log`` with the named method."""
    return get(method)(log, options or IdentifyOptions())
