"""Page layout of one tab: controls docked right, a wide chart panel docked left, the 3D view between.

At 1280×720 the chart panel (560 px) holds two to four large charts, the
control panel (360 px) the sliders that move them, and the 3D view the
rest, so the charts and their controls are on screen together. The narrower
3D canvas is also fewer pixels for a software renderer to fill per frame.
The chart panel's tabs follow the jobs: Motion (what the ship does),
Estimates (observer estimates, errors and RMS), Loop (poles, modes, step, equations),
Ship (open-loop step and Bode), Validation (identification results).
"""

from __future__ import annotations

from dataclasses import dataclass

import viser

from workbench.app.views.inputs import keep_minus_sign

CHART_PANEL_PX = 560
CONTROL_PANEL_PX = 360
CHART_TABS = ("Motion", "Estimates", "Loop", "Ship", "Validation")


@dataclass
class ChartPanel:
    panel: object
    tabs: dict  # tab label → tab handle (a container for ``with``)


def configure_page(client: viser.ClientHandle) -> ChartPanel:
    """Theme, control panel on the right, chart panel with its tabs on the left (and the
    number boxes' minus-sign fix, :mod:`workbench.app.views.inputs`)."""
    gui = client.gui
    keep_minus_sign(client)  # number boxes keep the sign of −0.5 while it is typed
    gui.configure_theme(control_width="medium", dark_mode=False, show_logo=False)
    gui.main_panel.dock_right()
    gui.main_panel.set_width(CONTROL_PANEL_PX)
    panel = gui.add_panel()
    tabs = {name: panel.add_tab(name) for name in CHART_TABS}
    panel.dock_left()
    panel.set_width(CHART_PANEL_PX)
    return ChartPanel(panel, tabs)
