"""The Validation tab's evidence: a coverage check and the model-quality charts, below the result.

Controls (the number of runs, "Repeat N times", "Model quality"), a progress
bar with its line, the coverage table and three uPlot charts: the residual
autocorrelation and the input–residual cross-correlation, each with its
confidence band (:func:`workbench.identification.quality.evidence.residual_correlation`),
and the measured heading beside the free run of every structure on the
validation window. Drawn by the loop thread only (:meth:`EvidenceView.show_job`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import viser

from workbench.app.views.plots import COMMAND, EKF, ESO, MEASURED, PREDICTED, TRUE, Chart, ChartSpec, Series, \
    decimate_index

BAND = "#6b7280"
#: Colour of each structure's free run.
STRUCTURE_COLOURS = {"first-order": COMMAND, "nonlinear": ESO, "second-order": PREDICTED,
                     "nonlinear-second-order": EKF}


def _correlation_spec(title: str, label: str) -> ChartSpec:
    return ChartSpec(title, "correlation", (
        Series("r", label, TRUE, width=1.5),
        Series("hi", "confidence band", BAND, (4, 4), width=1.0),
        Series("lo", "−band", BAND, (4, 4), width=1.0)), x_label="lag (s)", scaled=False)


AUTO_SPEC = _correlation_spec("Residual autocorrelation (whiteness) with its confidence band", "r_ee(τ)")
CROSS_SPEC = _correlation_spec("Input–residual cross-correlation with its confidence band", "r_eu(τ)")
STRUCTURES_SPEC = ChartSpec("Validation window: measured heading and every structure's free run (deg)", "deg", (
    Series("measured", "measured", MEASURED, width=1.0),
    *(Series(name, name, colour, width=1.5) for name, colour in STRUCTURE_COLOURS.items())),
    x_label="t − t_end (s)", scaled=False)


class EvidenceView:
    """Evidence controls, tables and charts in the Validation tab."""

    def __init__(self, gui: viser.GuiApi, container, max_points: int = 1500):
        self.gui = gui
        self.max_points = max_points
        with container:
            self.heading = gui.add_markdown("**Evidence:** after **Identify**, check the intervals by repeating the "
                                            "experiment, and the model by its residuals.")
            self.runs = gui.add_number("Coverage runs N (noise seeds)", initial_value=10, min=1, max=200, step=1)
            self.coverage = gui.add_button("Repeat N times (coverage check)", icon=viser.Icon.REPEAT, disabled=True,
                                           hint="Re-simulate the true ship with these settings and N noise seeds, "
                                                "identify each, count the intervals that hold the truth")
            self.quality = gui.add_button("Model quality (residuals, every structure)", icon=viser.Icon.CHART_DOTS,
                                          disabled=True)
            self.progress = gui.add_progress_bar(0.0, visible=False, animated=True)
            self.status = gui.add_markdown("")
            self.coverage_table = gui.add_markdown("")
            self.quality_table = gui.add_markdown("")
        self.charts = {"auto": Chart(gui, container, AUTO_SPEC, 1.0, height=170),
                       "cross": Chart(gui, container, CROSS_SPEC, 1.0, height=170),
                       "structures": Chart(gui, container, STRUCTURES_SPEC, 1.0, height=230)}

    def ready(self) -> None:
        """A result is there to check."""
        self.coverage.disabled = self.quality.disabled = False

    def show_job(self, state) -> None:
        """Draw an :meth:`~workbench.app.state.evidence.EvidenceJob.poll` state."""
        if state[0] == "working":
            _, kind, done, total, elapsed = state
            self.progress.visible = True
            self.progress.value = float(100.0 * done / total) if total else 0.0
            what = "Coverage check" if kind == "coverage" else "Model quality"
            unit = "runs" if kind == "coverage" else "structures"
            self.status.content = f"**Working:** {what}, {done} of {total or '…'} {unit} done, {elapsed:.1f} s"
            return
        outcome = state[1]
        self.progress.visible = False
        self.coverage.disabled = self.quality.disabled = False
        if outcome.error is not None:
            self.status.content = outcome.error
            return
        self.status.content = f"**Done** in {outcome.elapsed_s:.1f} s."
        if outcome.kind == "coverage":
            self.coverage_table.content = outcome.markdown
        else:
            self.quality_table.content = outcome.markdown
            self._draw_quality(outcome.data)

    def _draw_quality(self, data: dict) -> None:
        q = data["quality"]
        lags = np.asarray(q["lags"], dtype=float) * q["dt"]
        band = np.full(lags.size, q["band"])
        for name, values in (("auto", q["auto"]), ("cross", q["cross"])):
            chart = self.charts[name]
            if values is None:
                chart.remove()
                continue
            chart.set_window(1.0, (float(lags[0]), float(lags[-1])))
            chart.keys = ()  # a new result: rebuilt with its own lag range
            chart.show(lags, {"r": np.asarray(values, dtype=float), "hi": band, "lo": -band})
        rows = [r for r in data["structures"] if "error" not in r]
        chart = self.charts["structures"]
        if not rows:
            chart.remove()
            return
        # the measured heading and the instants from the row with the most samples (a full-rate
        # fit's rather than a decimated one's low-passed copy)
        first = max(rows, key=lambda r: len(r["t"]))
        k = first["validation_start"]
        t = first["t"][k:]
        idx = decimate_index(t.size, self.max_points)
        series = {"measured": first["measured"][k:][idx]}
        for row in rows:
            # every structure's run on the same instants (a decimated fit has fewer of them)
            series[row["structure"]] = np.interp(t[idx], row["t"], row["predicted"])
        fits = {r["structure"]: r.get("fit_percent") for r in rows}
        chart.spec = replace(STRUCTURES_SPEC, series=tuple(
            replace(s, label=f"{s.label}, fit {fits[s.key]:.1f} %") if fits.get(s.key) is not None else s
            for s in STRUCTURES_SPEC.series))
        x = t[idx] - t[-1]
        chart.set_window(float(t[-1] - t[0]), (float(x[0]), 0.0))
        chart.keys = ()
        chart.show(x, series, scale=180.0 / np.pi)
