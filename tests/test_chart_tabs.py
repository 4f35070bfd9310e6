"""The charts of a chart tab the page does not show are not fed, and are drawn once it is shown.

The page reports its selected tabs (a small script writes them to a hidden text handle); the
server then skips the hidden charts' data. Truth: the pushes counted per chart handle over the
same ticks, with the report set as the page would send it; and the history the charts show
once their tab is shown again (its latest sample).
"""

from __future__ import annotations

import numpy as np
from viser import _messages
from viser.infra import _infra

from support import run_ticks
from workbench.app.views.layout import parse_shown_tabs


def _data_pushes(session, monkeypatch, ticks: int) -> set:
    """uuids of the charts that got data over ``ticks`` ticks (an update, or a chart built anew)."""
    fed = set()
    queue = _infra.WebsockMessageHandler.queue_message

    def counting(handler, message):
        if (isinstance(message, _messages.GuiUpdateMessage) and "data" in message.updates
                or isinstance(message, _messages.GuiUplotMessage)):
            fed.add(message.uuid)
        return queue(handler, message)

    monkeypatch.setattr(_infra.WebsockMessageHandler, "queue_message", counting)
    run_ticks(session, ticks)
    monkeypatch.undo()
    return fed


def test_the_report_names_the_chart_tab_shown():
    assert parse_shown_tabs("Estimates|Run") == {"Estimates"}
    assert parse_shown_tabs("Run") is None  # the chart panel not on the page yet: all count as shown
    assert parse_shown_tabs("") is None and parse_shown_tabs(None) is None and parse_shown_tabs(7) is None


def test_hidden_chart_tabs_are_not_fed_and_a_shown_one_is_drawn_at_once(session, monkeypatch):
    session.configure(warp=20)
    run_ticks(session, 10)  # every chart built

    def uuids(charts) -> set:  # (a chart whose series change is rebuilt under a new uuid)
        return {c.uuid for c in charts.values() if c.uuid is not None}

    motion, estimates = uuids(session.page.plots.charts), uuids(session.page.observer.charts)
    assert motion and estimates
    assert session.page.tab_shown("Motion") and session.page.tab_shown("Estimates")  # not reported yet

    session.page.layout.shown.value = "Motion|Run"  # as the page reports it
    fed = _data_pushes(session, monkeypatch, 15)
    assert motion <= fed and not (estimates & fed)

    redrawn = []
    session.page.on_tab_shown = lambda: (redrawn.append(1), session.redraw())
    session.page.layout.shown.value = "Estimates|Run"
    assert redrawn  # the session is told at once (it pushes every view on its next tick)
    fed = _data_pushes(session, monkeypatch, 1)
    assert uuids(session.page.observer.charts) <= fed and not (motion & fed)  # drawn on the first tick after the switch

    session.page.layout.shown.value = "Motion|Run"
    fed = _data_pushes(session, monkeypatch, 1)
    assert uuids(session.page.plots.charts) <= fed
    shown = session.page.plots.charts["heading"].handle.data
    np.testing.assert_allclose(shown[1][-1], np.rad2deg(session.live.history.last("psi")), rtol=1e-5)


def test_each_fed_chart_view_sits_in_the_tab_it_names(session):
    """The Motion and Estimates views name their own tab (one of the panel's tabs), their charts are
    built inside it, and the page shows a view exactly when the page reports that tab."""
    from workbench.app.views.layout import CHART_TABS

    page = session.page
    run_ticks(session, 3)
    for view in (page.plots, page.observer):
        assert view.tab in CHART_TABS
        tab = page.layout.tabs[view.tab]
        assert all(chart.container is tab for chart in view.charts.values())
    page.layout.shown.value = f"{page.observer.tab}|Run"
    assert page.shows(page.observer) and not page.shows(page.plots)
    page.layout.shown.value = f"{page.plots.tab}|Run"
    assert page.shows(page.plots) and not page.shows(page.observer)
