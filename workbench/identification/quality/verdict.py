"""One verdict on an identified model: the structure, why, and whether its intervals can be trusted.

The CLI and the page print the same sentence (``result.selection["verdict"]`` for ``auto``,
:func:`verdict` for any result), so no warning beside the table can contradict it.
The intervals are called trustworthy when all of these hold:

* the fit's residual is white (Ljung–Box p ≥ 0.01, ``metrics["residual_whiteness_p"]``):
  the noise model explains what the structure leaves, so the Gauss–Newton covariance
  is the right one;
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
    if p is not None and p < WHITE_P:
        out.append(f"the residual is not white (Ljung–Box p = {p:.2g}): the model leaves structure in the data "
                   f"and the intervals are the robust (HAC) ones")
    rmse, floor = m.get("rmse_heading_deg"), m.get("noise_floor_deg")
    if rmse is not None and floor and rmse > FLOOR_FACTOR * floor:
        out.append(f"the held-out error {rmse:.3g}° is {rmse / floor:.0f}× the noise floor {floor:.2g}°")
    return out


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
    trust = ("the 95 % intervals can be trusted" if not caveats else
             "the intervals cannot be taken at face value: " + "; ".join(caveats))
    return f"{result.structure} model{reason}; {trust}"
