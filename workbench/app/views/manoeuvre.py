"""The Ship tab's manoeuvre view: the measures table (:mod:`workbench.app.state.manoeuvre`) and the
run's plot (:mod:`workbench.app.views.manoeuvre_plots`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from workbench.app.state.manoeuvre import ManoeuvreReport

if TYPE_CHECKING:
    import viser


class ManoeuvreView:
    """A Markdown table at the top of the Ship tab, and the run's plot below it
    (:mod:`workbench.app.views.manoeuvre_plots`); hidden until a manoeuvre runs."""

    def __init__(self, gui: viser.GuiApi, container):
        from workbench.app.views.manoeuvre_plots import ManoeuvrePlots

        with container:
            self.text = gui.add_markdown("", visible=False)
        self.plots = ManoeuvrePlots(gui, container)
        self.report: ManoeuvreReport | None = None

    def show(self, report: ManoeuvreReport) -> None:
        if self.report is not None and report.markdown == self.report.markdown:
            return
        self.report = report if report.markdown else None
        self.text.content = report.markdown
        self.text.visible = bool(report.markdown)
        if report.run is not None or not report.markdown:
            self.plots.show(self.report)

    def refresh(self) -> None:
        """A keep or clear of the zigzag plot (loop thread, every push)."""
        self.plots.refresh()
