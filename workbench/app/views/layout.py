"""Page layout of one tab: controls docked right, a wide chart panel docked left, the 3D view between.

At 1280×720 the chart panel (560 px) holds two to four large charts, the
control panel (360 px) the sliders that move them, and the 3D view the
rest, so the charts and their controls are on screen together. The narrower
3D canvas is also fewer pixels for a software renderer to fill per frame.
The chart panel's tabs follow the jobs: Motion (what the ship does),
Estimates (observer estimates, errors and RMS), Loop (poles, modes, step, equations),
Ship (open-loop step and Bode), Validation (identification results).

The widths follow the browser window (:func:`layout_for`): viser places
panels in pixels only, so the page reports its size (a hidden text handle,
set by a small script on load and on every resize, :data:`VIEWPORT_JS`)
and the session sets the widths and chart heights from it: at 800×500 the
two panels share the width (the 3D view all but closes) so neither is
clipped, at 1920×1080 the chart panel and its charts grow.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import viser

from workbench.app.views.inputs import keep_minus_sign, run_script

CHART_PANEL_PX = 560
CONTROL_PANEL_PX = 360
CHART_TABS = ("Motion", "Estimates", "Loop", "Ship", "Validation")
#: The chart tabs by what they show (the names above are the only spelling of them).
MOTION, ESTIMATES, LOOP, SHIP, VALIDATION = CHART_TABS
#: The chart heights are set for this window height; a taller window scales them up to 1.6×.
DESIGN_HEIGHT_PX = 720
#: Narrowest chart panel, px: below it the charts' axes and legends no longer fit.
MIN_CHART_PX = 300
#: The narrowest 3D canvas viser leaves between docked panels, px (measured at 800×500).
MIN_CANVAS_PX = 130
#: Windows narrower than this, px, get the narrow layout (a 3D view under 200 px is of no use).
NARROW_BELOW_PX = CHART_PANEL_PX + CONTROL_PANEL_PX + 200

#: Reports the window's inner size ("1280x720") to the hidden text handle whose uuid replaces
#: UUID, on load and (debounced) on every resize, through viser's own message channel.
VIEWPORT_JS = r"""
(() => {
  const report = () => {
    const m = window.__viserMutable;
    if (!m || !m.sendMessage) { setTimeout(report, 250); return; }
    m.sendMessage({type: "GuiUpdateMessage", uuid: "UUID",
                   updates: {value: `${window.innerWidth}x${window.innerHeight}`}});
  };
  let timer = null;
  window.addEventListener('resize', () => { clearTimeout(timer); timer = setTimeout(report, 300); });
  setTimeout(report, 500);
})();
"""

#: Reports the labels of the selected tabs ("Motion|Run") to the hidden text handle whose uuid
#: replaces UUID whenever they change: viser does not tell the server which tab is shown, and a
#: chart in a tab that is not shown need not be fed (the browser does not draw it either).
#: DOM changes are looked at at most every 50 ms, and only a changed set is sent.
SHOWN_TABS_JS = r"""
(() => {
  let last = null, timer = null;
  const report = () => {
    timer = null;
    const m = window.__viserMutable;
    if (!m || !m.sendMessage) { timer = setTimeout(report, 250); return; }
    const shown = [...document.querySelectorAll('[role=tab][aria-selected=true]')]
      .map((e) => e.textContent.trim()).join('|');
    if (shown === last) return;
    last = shown;
    m.sendMessage({type: "GuiUpdateMessage", uuid: "UUID", updates: {value: shown}});
  };
  const later = () => { if (timer === null) timer = setTimeout(report, 50); };
  new MutationObserver(later).observe(document.body, {subtree: true, childList: true, attributes: true,
                                                       attributeFilter: ['aria-selected']});
  later();
})();
"""

#: In the narrow layout (:func:`layout_for`: below 1120 px) the chart panel is about 310 px
#: wide, and its five tabs at viser's padding need 318: the last wrapped onto a second row.
#: Half the side padding keeps every tab row on one line (265 px) without smaller text.
NARROW_TABS_JS = r"""
(() => {
  if (document.getElementById('workbench-narrow-tabs')) return;
  const style = document.createElement('style');
  style.id = 'workbench-narrow-tabs';
  style.textContent = '@media (max-width: NARROW_PXpx) { [role=tablist] { flex-wrap: nowrap !important; }'
    + ' [role=tablist] > [role=tab] { padding-left: 6px !important; padding-right: 6px !important; } }';
  document.head.appendChild(style);
})();
"""


@dataclass(frozen=True)
class Layout:
    """Panel widths (px) and the chart-height factor for one window size."""

    chart_px: int
    control_px: int
    height_scale: float


def layout_for(width: int, height: int) -> Layout:
    """The layout that keeps the charts and their controls on screen in a ``width``×``height`` window."""
    control = CONTROL_PANEL_PX  # five tabs on one row need 360 px
    if width < NARROW_BELOW_PX:  # too narrow for a useful 3D view: the panels share it
        # (viser keeps the 3D canvas at least ~120 px wide and squeezes both panels beyond that)
        chart = max(MIN_CHART_PX, width - control - MIN_CANVAS_PX)
    elif width >= 1600:
        chart = int(0.45 * width)
        control = 400
    else:
        chart = CHART_PANEL_PX
    scale = min(max(height / DESIGN_HEIGHT_PX, 1.0), 1.6)
    return Layout(int(chart), int(control), round(scale, 2))


def parse_shown_tabs(text) -> frozenset | None:
    """The chart panel's tab that is shown, as a one-name set, from the page's report of its selected
    tabs ("Motion|Run"); None when the report names none of :data:`CHART_TABS` (not reported yet,
    or the panel is not on the page): then every tab counts as shown."""
    if not isinstance(text, str):
        return None
    shown = frozenset(text.split("|")) & frozenset(CHART_TABS)
    return shown or None


def parse_viewport(text) -> tuple[int, int] | None:
    """(width, height) from the page's "WxH" report, or None for anything else (never raises)."""
    match = re.fullmatch(r"(\d{2,5})x(\d{2,5})", text) if isinstance(text, str) else None
    if match is None:
        return None
    width, height = int(match.group(1)), int(match.group(2))
    return (width, height) if 200 <= width <= 10000 and 200 <= height <= 10000 else None


@dataclass
class ChartPanel:
    panel: object
    tabs: dict  # tab label → tab handle (a container for ``with``)
    viewport: object = None  # hidden text handle the page reports its size to
    layout: Layout | None = None  # the layout applied last
    shown: object = None  # hidden text handle the page reports its selected tabs to

    def apply(self, gui, layout: Layout) -> bool:
        """Set the panel widths of ``layout``; False when it is the one already shown."""
        if layout == self.layout:
            return False
        self.layout = layout
        gui.main_panel.set_width(layout.control_px)
        self.panel.set_width(layout.chart_px)
        return True


def configure_page(client: viser.ClientHandle, later=None) -> ChartPanel:
    """Theme, control panel on the right, chart panel with its tabs on the left (and the
    number boxes' minus-sign fix, :mod:`workbench.app.views.inputs`).

    ``later``: called with each chart tab before anything is put in it (a staged session holds
    back their contents until the control panel is drawn)."""
    gui = client.gui
    keep_minus_sign(client)  # number boxes keep the sign of −0.5 while it is typed
    gui.configure_theme(control_width="medium", dark_mode=False, show_logo=False)
    gui.main_panel.dock_right()
    gui.main_panel.set_width(CONTROL_PANEL_PX)
    viewport = gui.add_text("viewport", initial_value="", visible=False)
    shown = gui.add_text("shown tabs", initial_value="", visible=False)
    panel = gui.add_panel()
    tabs = {name: panel.add_tab(name) for name in CHART_TABS}
    for tab in tabs.values() if later is not None else ():
        later(tab)
    panel.dock_left()
    panel.set_width(CHART_PANEL_PX)
    run_script(client, VIEWPORT_JS.replace("UUID", viewport._impl.uuid))
    run_script(client, NARROW_TABS_JS.replace("NARROW_PX", str(NARROW_BELOW_PX - 1)))
    run_script(client, SHOWN_TABS_JS.replace("UUID", shown._impl.uuid))
    return ChartPanel(panel, tabs, viewport, Layout(CHART_PANEL_PX, CONTROL_PANEL_PX, 1.0), shown)
