"""The Validation tab of the chart panel: the identification result a stakeholder reads.

Top: the table of true vs identified parameters with 95 % intervals and the
heading fit beside its noise floor (:func:`workbench.app.state.results.results_markdown`).
Below: the measured heading and the identified model's free-run prediction
over the validation window (both drawn, measured first), and the ψ'''
comparison of Eq. 32–33 only where it means something (noise-free data),
labelled with the ESO bandwidth the identification itself used. Last, the
evidence a stakeholder can check (:mod:`workbench.app.views.evidence`): a
coverage check over re-simulations and the residual and structure views. The identified
model's Bode curve and poles with their 95 % band beside the true ones are drawn with the
table (:mod:`workbench.app.views.validation_frequency`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import viser

from workbench.app.views.evidence import EvidenceView
from workbench.app.views.validation_frequency import FrequencyView
from workbench.app.views.plots import MEASURED, PREDICTED, TRUE, Chart, ChartSpec, Series, decimate_index

HEADING_SPEC = ChartSpec("Validation window: measured heading and the identified model's prediction (deg)", "deg",
                         (Series("target", "measured", MEASURED, width=1.0),
                          Series("pred", "identified model, free run", PREDICTED, width=2.0)),
                         x_label="t − t_end (s)")
R_DDOT_SPEC = ChartSpec("ψ''' (noise-free data): ESO target vs identified model (deg/s³)", "deg/s³",
                        (Series("target", "target (identification's ESO)", TRUE),
                         Series("pred", "identified model", PREDICTED, (6, 4))), x_label="t − t_end (s)")


def _relabel(spec: ChartSpec, label) -> ChartSpec:
    """The spec with its prediction series named as the result names it."""
    if not label:
        return spec
    target, pred = spec.series
    return replace(spec, series=(target, replace(pred, label=str(label))))


class ValidationView:
    """Result table and overlays, drawn when a job finishes."""

    def __init__(self, gui: viser.GuiApi, container, max_points: int = 1500):
        self.gui = gui
        self.container = container
        self.max_points = max_points
        with container:
            self.table = gui.add_markdown("No identification yet: record some data, then press **Identify** "
                                          "in the Identify tab.")
        self.charts = {"heading": Chart(gui, container, HEADING_SPEC, 1.0, height=230),
                       "r_ddot": Chart(gui, container, R_DDOT_SPEC, 1.0, height=170)}
        self.frequency = FrequencyView(gui, container)
        self._later = None  # the frequency evidence still being computed for the shown result
        self.evidence = EvidenceView(gui, container, max_points)
        # the page scales every chart of this tab with the window (its charts())
        self.charts.update({f"evidence_{name}": chart for name, chart in self.evidence.charts.items()})

    def show(self, markdown: str, series: dict, mets: dict, result=None, nominal=None, later=None) -> list[str]:
        """Draw a finished result (its Bode and pole–zero views too when ``result`` is given, beside
        ``nominal``, the true ship, when the data were simulated); returns the names of the charts drawn.

        ``later``: a :class:`~workbench.app.state.jobs.Later` computing those views' evidence after
        the result: they are drawn by :meth:`refresh` once it is ready, so the table and the
        overlay leave without waiting for the band.
        """
        self.table.content = markdown
        self._later = None
        if result is not None and later is not None:
            self._later = later
            self.frequency.show_pending()
        elif result is not None:
            self.frequency.show(result, nominal)
        t = series.get("t_val")
        drawn = []
        if t is None or len(t) < 2:
            return drawn
        t = np.asarray(t, dtype=float)
        idx = decimate_index(len(t), self.max_points)
        x = t[idx] - t[-1]
        pairs = {"heading": ("heading_val", "heading_sim"), "r_ddot": ("r_ddot_target", "r_ddot_pred")}
        for name, (target, pred) in pairs.items():  # (the evidence charts draw themselves)
            chart = self.charts[name]
            # ψ''' only on noise-free data, or when the method says its target is filtered.
            label = str(series.get("r_ddot_label") or "")
            wanted = name == "heading" or bool(mets.get("r_ddot_meaningful")) or "filter" in label.lower()
            if not wanted or series.get(target) is None or series.get(pred) is None:
                chart.remove()
                continue
            data = {"target": np.asarray(series[target], dtype=float)[idx],
                    "pred": np.asarray(series[pred], dtype=float)[idx]}
            chart.window_s = float(t[-1] - t[0])
            chart.spec = _relabel(chart.spec, series.get(f"{name}_label"))
            chart.keys = ()  # a new result: rebuild so the fixed x range matches its window
            chart.show(x, data, scale=180.0 / np.pi)
            drawn.append(name)
        return drawn

    def refresh(self) -> None:
        """Loop thread, every push: draw the Bode and pole–zero views once their evidence is ready."""
        later = self._later
        if later is None or not later.ready():
            return
        self._later = None
        if later.error is not None:
            self.frequency.caption.content = f"**Bode and pole–zero:** not drawn ({later.error})"
            return
        self.frequency.show_pair(later.value)
