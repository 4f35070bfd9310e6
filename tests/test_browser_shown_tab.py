"""In headless Chromium: the page tells the server which chart tab it shows, and only that one is fed.

Truths: the server's record of the shown tab against the tab clicked; the data the browser
plots (its uPlot's newest sample) against the session's history, for the tab shown after a switch;
and the Motion chart's data left as it was while another tab is shown.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from workbench.bench.browser import chart_data, open_tab, wait_for

pytestmark = pytest.mark.browser


def _newest_t(page, chart) -> float | None:
    data = chart_data(page, chart.uuid) if chart.uuid else None
    return None if not data or not data[0] else float(data[0][-1])


def test_the_shown_chart_tab_plots_and_a_hidden_one_is_not_fed(workbench_page):
    page, session, _ = workbench_page
    wait_for(lambda: session.page._shown_tabs == {"Motion"}, 15)
    assert not session.page.tab_shown("Estimates")
    motion = session.page.plots.charts["heading"]

    open_tab(page, "Estimates")
    wait_for(lambda: session.page.tab_shown("Estimates") and not session.page.tab_shown("Motion"), 15)
    estimates = session.page.observer.charts["psi"]
    # The Estimates charts are drawn with the latest samples once shown (their x axis: t − t_now).
    wait_for(lambda: _newest_t(page, estimates) == 0.0 and len(chart_data(page, estimates.uuid)[0]) > 10, 20)
    sent = motion.handle.data
    time.sleep(1.0)  # several ticks at 15 a second
    assert motion.handle.data is sent  # the hidden Motion charts were not fed

    open_tab(page, "Motion")
    wait_for(lambda: session.page.tab_shown("Motion"), 15)
    wait_for(lambda: motion.handle.data is not sent, 10)
    shown = motion.handle.data
    with session.lock:
        recent = np.rad2deg(np.asarray(session.live.history.tail(500)["psi"], dtype=float))
    # Its newest sample is one the loop made since (it ran on after this push), to float32 precision.
    assert shown[0][-1] == 0.0 and np.min(np.abs(recent - shown[1][-1])) < 1e-3 * max(1.0, abs(shown[1][-1]))
    wait_for(lambda: chart_data(page, motion.uuid) is not None and len(chart_data(page, motion.uuid)[0]) > 10, 20)
