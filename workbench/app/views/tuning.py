"""The ω0 tuning curve in the Estimates tab: RMS error per state against ω0, the best ω0 marked.

"Sweep ω0" in the Observer tab re-runs the bandwidth ESO (article Eq. 7–9,
18–20) at every ω0 of the slider's range over the plotted window
(:func:`workbench.observers.tuning.sweep_omega0`, each run from the true
state at the window's start) and this view draws the RMS error of ψ, r, ψ''
and ψ''' as a share of each state's own RMS, on log axes. The text names the
best ω0 of every state, says where lag (left of it, error ∝ 1/ω0) and
noise (right of it, ∝ ω0^k) dominate, and says plainly when even the best ω0
leaves a state's error near its own RMS. "Use the best ω0 for ψ''" sets the
slider to it.
"""

from __future__ import annotations

import numpy as np
import viser

from workbench.observers.tuning import STATES
from workbench.app.views.plots import COMMAND, ERROR, ESO, TRUE, Chart, ChartSpec, Series

NAMES = {"psi": "ψ", "r": "r", "r_dot": "ψ''", "r_ddot": "ψ'''"}
#: The curve's ceiling, % of a state's own RMS: an error ten times the signal says all there is to
#: say, and the noise-dominated ends (up to 10⁸ % for ψ''' at 200 rad/s) would otherwise spread
#: the axis over eight decades with labels too wide for it.
CEILING_PERCENT = 1000.0
#: The y axis ends this many times above the ceiling.
CEILING_HEADROOM = 2.0
CURVE_SPEC = ChartSpec("RMS ESO error vs ω0 (log axes; over 1,000 % drawn at 1,000 %)", "% of own RMS",
                       (Series("psi", "ψ", TRUE), Series("r", "r", COMMAND), Series("r_dot", "ψ''", ESO, width=2.5),
                        Series("r_ddot", "ψ'''", ERROR)), x_label="ω0 (rad/s)", log_x=True, log_y=True,
                       scaled=False)


def curve_text(sweep, window_s: float) -> str:
    """The best ω0 per state, where lag and noise dominate, and the plain verdict on poor states."""
    best = []
    for state in STATES:
        omega, share = sweep.best(state)
        edge = "" if sweep.interior(state) else " (at the sweep's end)"
        best.append(f"{NAMES[state]} **{omega:.3g} rad/s** ({100 * share:.3g} %){edge}")
    poor = [s for s in STATES if sweep.poor(s)]
    lines = [f"**ω0 tuning curve** over the last {window_s:.3g} s ({len(sweep.omegas)} ω0 from "
             f"{sweep.omegas[0]:.3g} to {sweep.omegas[-1]:.3g} rad/s, each run from the true start). "
             "Best ω0: " + " · ".join(best) + ".",
             "Left of a state's best ω0 its estimate lags (error ∝ 1/ω0); right of it the sensor noise, "
             "amplified about ω0^k in the k-th derivative, dominates."]
    if poor:
        shares = " and ".join(f"{NAMES[s]} at {100 * sweep.best(s)[1]:.3g} %" for s in poor)
        lines.append(f"**Even the best ω0 leaves {shares} of {'its' if len(poor) == 1 else 'their'} own RMS:** "
                     "at this noise these estimates are little better than none.")
    return "  \n".join(lines)


def curve_values(relative) -> tuple[np.ndarray, tuple[float, float]]:
    """(% drawn, y range): shares of RMS as %, from the whole decade under the smallest value (at
    least 0.001 %: a log axis takes no zeros) up to :data:`CEILING_PERCENT`, where larger ones are drawn."""
    percent = 100.0 * np.asarray(relative, dtype=float)
    finite = percent[np.isfinite(percent) & (percent > 0)]
    smallest = float(finite.min()) if finite.size else 1.0
    floor = 10.0 ** np.floor(np.log10(min(max(smallest, 1e-3), CEILING_PERCENT / 10)))
    # The axis reaches a little above the ceiling: uPlot centres a label on its value, so a label at
    # the very top of the plot would be cut in half by the title.
    return np.clip(percent, floor, CEILING_PERCENT), (float(floor), CEILING_HEADROOM * CEILING_PERCENT)


class Omega0CurveView:
    """Text and chart of the last sweep, built at the first one (so they follow the Estimates charts)."""

    def __init__(self, gui: viser.GuiApi, container, height: int = 200):
        self.gui = gui
        self.container = container
        self.height = height
        self.text = None
        self.chart = None
        self.sweep = None

    def show(self, sweep, window_s: float) -> None:
        if self.text is None:
            with self.container:
                self.text = self.gui.add_markdown("")
            self.chart = Chart(self.gui, self.container, CURVE_SPEC, 1.0, self.height)
        self.sweep = sweep
        self.text.content = curve_text(sweep, window_s)
        relative, y_range = curve_values(sweep.relative)
        self.chart.x_range = (float(sweep.omegas[0]), float(sweep.omegas[-1]))
        self.chart.y_range = y_range
        self.chart.keys = ()  # a new sweep: rebuild, the axes follow its range
        self.chart.show(sweep.omegas, {s: relative[:, i] for i, s in enumerate(STATES)})

    def charts(self) -> list:
        return [] if self.chart is None else [self.chart]
