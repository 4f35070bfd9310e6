"""One verdict on an identified model: the structure, why, and whether its intervals can be trusted.

The CLI and the page print the same sentence (``result.selection["verdict"]`` for ``auto``,
:func:`verdict` for any result), so no warning beside the table can contradict it.
The intervals are called trustworthy when all of these hold:

* the fit's residual is white (Ljung–Box p ≥ 0.01, ``metrics["residual_whiteness_p"]``):
  the noise model explains what the structure leaves, so the Gauss–Newton covariance
  is the right one — or, on a log fitted decimated, its colour is the anti-alias
  low-pass's on white noise (:func:`decimation_colour`), which the HAC intervals allow for;
* every parameter of the structure is determined (no "not identifiable" or
  integrator-limit caveat, no disagreeing sign of K);
* the held-out free run from the measured state errs by at most ``FLOOR_FACTOR`` times
  the noise floor (:mod:`~workbench.identification.quality.validation`).

Otherwise the verdict names the first reason they are not.
"""

from __future__ import annotations

from workbench.identification.quality.validation import FLOOR_FACTOR, WHITE_P

#: Heading noise floor below which a log is noise-free, deg (a hundredth of the finest gyro-compass step).
NOISE_FREE_DEG = 1e-4


def interval_caveats(result) -> list[str]:
    """Why the 95 % intervals of ``result`` cannot be taken at face value (empty: they can)."""
    out = []
    m = result.metrics or {}
    if any(w.startswith("SIGN OF K") for w in result.warnings):
        out.append("the sign of K disagrees between structures")
    undetermined = [w.split(" is not identifiable")[0] for w in result.warnings if " is not identifiable" in w]
    if undetermined:
        out.append(f"{', '.join(dict.fromkeys(undetermined))} not identifiable from this log")
    if "K/T1" in result.determined and "K" not in result.determined:
        out.append("only K/T1 is determined (integrator limit)")
    p = m.get("residual_whiteness_p")
    if p is not None and p < WHITE_P and decimation_colour(result) is None:
        out.append(f"the residual is not white (Ljung–Box p = {p:.2g}): the model leaves structure in the data; "
                   f"the intervals are the HAC ones, widened for the residual's colour, but they do not "
                   f"cover the bias of a model that misses part of the dynamics")
    rmse, floor = m.get("rmse_heading_deg"), m.get("noise_floor_deg")
    if rmse is not None and floor and rmse > FLOOR_FACTOR * floor:
        out.append(f"the held-out error {rmse:.3g}° is {rmse / floor:.0f}× the noise floor {floor:.2g}°")
    return out


def decimation_colour(result) -> str | None:
    """Why a residual that is not white says nothing against the model, or None.

    A log fitted decimated (:mod:`~workbench.identification.heading.decimate`) passed a
    zero-phase low-pass with its cut-off at 0.8 of the new Nyquist frequency: white sensor
    noise comes out of it with the low-pass's own autocorrelation (0.28 at lag 1) and, in a
    closed loop, tied to the low-passed rudder; the Ljung–Box test on thousands of samples
    calls that not white (p of 1e-40 and below) although the model explains the data. Whether
    it does is asked of the record at its own rate (``residual_full_rate_whiteness_p``,
    :func:`~workbench.identification.quality.validation.full_rate_whiteness`) or, where that was
    not computed, below 0.6 of the decimated Nyquist frequency, where the filter passes all
    (``residual_band_whiteness_p``). The HAC intervals allow for the filter's short correlation.
    """
    m = result.metrics or {}
    p = m.get("residual_whiteness_p")
    factor = ((result.settings or {}).get("decimation") or {}).get("factor", 1)
    if p is None or p >= WHITE_P or not factor or factor <= 1:
        return None
    full, band = m.get("residual_full_rate_whiteness_p"), m.get("residual_band_whiteness_p")
    if full is not None:
        if full < WHITE_P:
            return None
        where = f"at the log's own rate the residual is white (Ljung–Box p = {full:.2g})"
    elif band is not None and band >= WHITE_P:
        where = f"below 0.6 of the Nyquist frequency it is white (p = {band:.2g})"
    else:
        return None
    acf1 = m.get("residual_acf1")
    filter_acf1 = ((result.settings or {}).get("decimation") or {}).get("white_noise_lag1_autocorrelation")
    lag1 = "" if acf1 is None or filter_acf1 is None else (
        f"; lag-1 autocorrelation {acf1:.2f}, the low-pass's on white noise {filter_acf1:.2f}")
    return (f"the decimated fit's residual is coloured (Ljung–Box p = {p:.2g}{lag1}) by the decimation's "
            f"anti-alias low-pass, not by the model: {where}, and the HAC intervals allow for that colour")


def verdict(result) -> str:
    """One line: the structure, why it was chosen, and whether the intervals can be trusted."""
    sel = result.selection or {}
    reason = ""
    if sel:
        mine = next((r for r in sel.get("rows", []) if r["structure"] == result.structure), None)
        first = next((r for r in sel.get("rows", []) if r["structure"] == "first-order"), None)
        if mine is not None and first is not None and mine is not first:
            reason = (f", chosen by likelihood (BIC {mine['bic']:.0f} vs first-order's {first['bic']:.0f}), "
                      f"held-out free run {mine['heading_fit_held_out_anchored_percent']:.1f} % vs "
                      f"{first['heading_fit_held_out_anchored_percent']:.1f} %")
        elif mine is not None:
            reason = ", the simplest structure: no other one's likelihood is strongly better (or a check vetoed it)"
    else:
        reason = f", as requested ({result.method})"
    caveats = interval_caveats(result)
    floor = (result.metrics or {}).get("noise_floor_deg")
    if floor is not None and floor < NOISE_FREE_DEG:
        # the residual is the simulation's own rounding: white or not, it says nothing about the intervals
        return (f"{result.structure} model{reason}; a noise-free log: the estimate is exact to the simulation's "
                f"accuracy (noise floor {floor:.2g}°), its intervals only bound that rounding")
    explained = decimation_colour(result)
    trust = (("the 95 % intervals can be trusted" + (f" ({explained})" if explained else "")) if not caveats else
             "the intervals cannot be taken at face value: " + "; ".join(caveats))
    return f"{result.structure} model{reason}; {trust}"
