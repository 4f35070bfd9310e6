"""uPlot charts of one session: the chart primitive and the rolling Motion charts.

Every live chart uses a relative time axis (t − t_now, s) with a fixed range:
uPlot's x scale is told it is not unix time (``"time": False``), and a
fixed range keeps the axis from latching to a bogus window (a client quirk
seen with auto-ranged axes). A shown series must never start with NaN nor
be all NaN (either blanks the chart), so a chart is built only from the
series that have data; when that set changes (EKF toggled, a zigzag without
set-point) the chart is removed and added again at the same place.

Values arrive in SI units and are shown in degrees. Tiny signals (third
derivatives of a slow ship) are shown in a power-of-ten unit such as
"10⁻⁶ deg/s³" so the ticks read 1 … 999, never "2,000 × 1e-6".
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import viser

from workbench.app.views.layout import MOTION

#: Colours chosen to stay distinguishable for common colour-vision deficiencies.
TRUE = "#1f2937"
MEASURED = "#9ca3af"
ESO = "#e67e22"
EKF = "#8e44ad"
SETPOINT = "#16a34a"
COMMAND = "#2563eb"
PREDICTED = "#dc2626"
ERROR = "#db2777"
GHOST = "#c4c4c4"

#: A replaced chart stays (hidden) this long before it is removed, s (see :meth:`Chart._retire`):
#: the browser may apply several seconds of messages as one batch while the page is loading.
RETIRE_S = 10.0

#: uPlot padding (top, right, bottom, left), px; None sides are uPlot's own. uPlot centres a tick
#: label on its value and leaves no room above the plot, so a label at the top of the range
#: (a phase of 0°, an auto range's round end) was cut in half: half a label's height (12 px) and
#: a little more on top.
PADDING = (8, None, None, None)

_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


@dataclass(frozen=True)
class Series:
    key: str  # column of the data dict
    label: str
    stroke: str
    dash: tuple | None = None
    width: float = 1.5
    points: bool = False  # markers only, no line (pole-zero style)


@dataclass(frozen=True)
class ChartSpec:
    title: str
    unit: str
    series: tuple
    x_label: str = "t − t_now (s)"
    log_x: bool = False
    log_y: bool = False
    compact: bool = False  # no legend and no x-axis title (a key elsewhere names the colours)
    scaled: bool = True  # may show a power-of-ten unit; False for angles, which read in plain degrees


LIVE_CHARTS = {
    "heading": ChartSpec("Heading ψ (deg, unwrapped: 370° is one turn past 10°)", "deg", (
        Series("psi", "true", TRUE), Series("psi_meas", "measured", MEASURED, width=1.0),
        Series("psi_set", "set-point", SETPOINT, (6, 4))), scaled=False),
    "yaw_rate": ChartSpec("Yaw rate r = ψ' (deg/s)", "deg/s", (
        Series("r", "true", TRUE), Series("z2", "ESO ẑ2", ESO))),
    "rudder": ChartSpec("Rudder angle δ (deg)", "deg", (
        Series("delta", "true", TRUE), Series("delta_meas", "measured", MEASURED, width=1.0),
        Series("delta_cmd", "command δc", COMMAND, (6, 4))), scaled=False),
}


def decimate_index(n: int, max_points: int) -> np.ndarray:
    """Indices of at most ``max_points`` samples out of n, always including the last one."""
    stride = max(1, -(-n // max_points))
    return np.arange(n - 1, -1, -stride)[::-1]


def engineering_exponent(columns, current: int = 0) -> int:
    """Exponent e (a multiple of 3) so that the peak × 10^-e reads as 1 … 999 on an axis.

    Keeps ``current`` while the scaled peak stays in [0.1, 500) (no flicker
    between rebuilds, and no "1,000" tick at the top); otherwise 0 if the raw
    peak is in [0.1, 1000), else the exponent that brings the peak into [1, 1000).
    """
    peak = max((np.nanmax(np.abs(c)) for c in columns if np.any(np.isfinite(c))), default=0.0)
    if not np.isfinite(peak) or peak == 0:
        return current
    if 0.1 <= peak * 10.0 ** -current < 500:
        return current
    if 0.1 <= peak < 1000:
        return 0
    return int(3 * np.floor(np.log10(peak) / 3))


def unit_label(unit: str, exponent: int) -> str:
    """``"deg/s³"`` or, scaled, ``"10⁻⁶ deg/s³"``."""
    return unit if not exponent else f"10{str(exponent).translate(_SUPERSCRIPT)} {unit}"


def _log_axis(axis: dict, log: bool) -> dict:
    """A log axis without tick marks: uPlot marks 1 … 9 of every decade, which at a few decades
    over 150 px runs together into a black bar beside the labels; the grid keeps them."""
    return {**axis, "ticks": {"show": False}} if log else axis


def _usable(column) -> bool:
    return column is not None and len(column) > 0 and np.isfinite(column[0])


class Chart:
    """One uPlot chart whose series set can change; rebuilt in place when it does.

    ``y_range``: None for uPlot's auto range, or (lo, hi) in displayed units,
    e.g. set from the truth so a noisy estimate is clipped instead of
    squeezing the truth to a flat line.
    """

    def __init__(self, gui: viser.GuiApi, container, spec: ChartSpec, window_s: float, height: int = 170):
        self.gui = gui
        self.container = container  # rebuilt charts must land in the same tab, from any thread
        self.spec = spec
        self.window_s = window_s
        self.height = height
        self.base_height = height  # the designed height, px, at a 720 px tall window
        self.handle = None
        self.keys: tuple = ()
        self.order = None
        self.exponent = 0  # values shown × 10^-exponent, so tiny third derivatives get readable ticks
        self.y_range = None
        self.y_splits = None  # y values to label (None: uPlot picks its step from the pixels)
        self.x_range = None  # None: [−window, 0] for time charts, auto for others
        self.title = spec.title
        self._retired: list = []  # (time, handle) of replaced charts, hidden, to remove later

    def _scales(self) -> dict:
        if self.spec.log_x:
            x = {"time": False, "distr": 3}
            if self.x_range is not None:
                x.update({"auto": False, "range": list(self.x_range)})
        else:
            x = {"time": False, "range": list(self.x_range or (-self.window_s, 0.0))}
        y = {"auto": True} if self.y_range is None else {"auto": False, "range": list(self.y_range)}
        if self.spec.log_y:
            y["distr"] = 3
        return {"x": x, "y": y}

    def _axes(self) -> tuple:
        y = {"label": unit_label(self.spec.unit, self.exponent)}
        if self.y_splits is not None:
            y["splits"] = list(self.y_splits)
        return (_log_axis({} if self.spec.compact else {"label": self.spec.x_label}, self.spec.log_x),
                _log_axis(y, self.spec.log_y))

    def _build(self, keys: tuple, x, columns) -> None:
        series = [{"label": self.spec.x_label}]
        for s in self.spec.series:
            if s.key in keys:
                entry = {"label": s.label, "stroke": s.stroke, "width": s.width}
                if s.dash:
                    entry["dash"] = list(s.dash)
                if s.points:
                    entry.update({"stroke": "rgba(0,0,0,0)", "points": {
                        "show": True, "size": 9, "stroke": s.stroke, "fill": s.stroke, "width": 2}})
                series.append(entry)
        if self.handle is not None:
            self.order = self.handle.order
            self._retire(self.handle)
        with self.container:
            self.handle = self.gui.add_uplot(
                data=(x, *columns), series=tuple(series), title=self.title, scales=self._scales(),
                axes=self._axes(),
                legend={"show": not self.spec.compact}, cursor={"show": True}, height=self.height,
                padding=PADDING, order=self.order)
        self.keys = keys

    def _retire(self, handle) -> None:
        """Hide a replaced chart now and remove it later (:data:`RETIRE_S`).

        The browser applies the property updates of everything it drains at once (one batch per
        rendered frame, which under software WebGL can hold a second or more of messages) after
        that batch's removals, so a chart removed soon after its last data or scales is updated
        once it is gone: "Tried to update non-existent component … {scales}" in the console.
        Hidden first, it gets no update after that, and its removal comes much later.
        """
        handle.visible = False
        self._retired.append((time.monotonic(), handle))

    def _sweep(self, everything: bool = False) -> None:
        now = time.monotonic()
        keep = []
        for when, handle in self._retired:
            if everything or now - when >= RETIRE_S:
                handle.remove()
            else:
                keep.append((when, handle))
        self._retired = keep

    def show(self, x: np.ndarray, data: dict, scale: float = 1.0) -> None:
        """Plot ``data[key]·scale`` against ``x`` for every series that has data."""
        if self._retired:
            self._sweep()
        keys = tuple(s.key for s in self.spec.series if _usable(data.get(s.key)))
        if not keys or len(x) < 2:
            return
        # One float64 block, x then the series, each row what the chart draws: a few numpy calls a
        # chart instead of a few a series, and its rows go out as they are (no second copy).
        block = np.empty((len(keys) + 1, len(x)))
        block[0] = x
        for row, k in zip(block[1:], keys):
            row[:] = data[k]
        block[1:] *= scale
        # The first series sets the unit; angles stay in plain degrees, so the chart a ship starting
        # from rest draws first is not rebuilt (under a new uuid) as the heading grows.
        exponent = engineering_exponent(block[1:2], self.exponent) if self.spec.scaled else 0
        if exponent != self.exponent:
            self.exponent = exponent
            self.keys = ()
        if self.exponent:
            block[1:] *= 10.0 ** -self.exponent
        rows = tuple(block)
        if keys != self.keys or self.handle is None:
            self._build(keys, rows[0], rows[1:])
        else:
            assign_rows(self.handle, rows)

    def set_y_range(self, y_range, splits=None) -> None:
        """Fix the y axis to (lo, hi) in displayed units (None: automatic), labelled at ``splits``
        (values inside it; None: where uPlot's own step from the pixels falls)."""
        y_range = None if y_range is None else (float(y_range[0]), float(y_range[1]))
        splits = None if splits is None or y_range is None else tuple(float(v) for v in splits)
        if splits != self.y_splits:
            self.y_splits = splits
            if self.handle is not None:
                self.handle.axes = self._axes()
        if y_range != self.y_range:
            self.y_range = y_range
            if self.handle is not None:
                self.handle.scales = self._scales()

    def set_window(self, window_s: float, x_range=None) -> None:
        if window_s != self.window_s or x_range != self.x_range:
            self.window_s = window_s
            self.x_range = x_range
            if self.handle is not None:
                self.handle.scales = self._scales()

    def set_height_scale(self, scale: float) -> None:
        """Heights ``scale`` × the designed one (a taller window gets taller charts)."""
        height = int(round(self.base_height * scale))
        if height != self.height:
            self.height = height
            if self.handle is not None:
                self.handle.height = height

    @property
    def uuid(self) -> str | None:
        return None if self.handle is None else self.handle._impl.uuid

    def remove(self) -> None:
        self._sweep(everything=True)
        if self.handle is not None:
            self.handle.remove()
            self.handle = None
            self.keys = ()


def assign_data(handle, data) -> None:
    """``handle.data = data`` for a uPlot handle, without viser's type-hint walk.

    viser 1.1 casts each array of the tuple by comparing its type hint with
    freshly subscripted ``npt.NDArray[...]`` aliases, which costs more than the
    arrays themselves (a third of a streaming tab's loop); the float64 copies
    that cast ends in, and the update it queues, are made here directly.
    """
    assign_rows(handle, tuple(np.array(a, dtype=np.float64) for a in data))


def assign_rows(handle, rows: tuple) -> None:
    """:func:`assign_data` for float64 rows the caller made for this update and never writes again
    (the rows of a fresh block): they are kept and sent as they are, without a copy."""
    if handle._impl.removed:
        raise RuntimeError("Cannot assign data to a removed uPlot chart.")
    handle._impl.props.data = rows
    handle._queue_update("data", rows)


def window_slice(t: np.ndarray, span_s: float, max_points: int) -> tuple[np.ndarray, np.ndarray]:
    """(indices, x = t − t_now) of the last ``span_s`` seconds of ``t``, decimated to ``max_points``."""
    keep = int(np.count_nonzero(t >= t[-1] - span_s))
    idx = decimate_index(keep, max_points) + (len(t) - keep)
    return idx, t[idx] - t[-1]


class LivePlots:
    """The rolling charts of :data:`LIVE_CHARTS` (the Motion tab), fed from the session's history."""

    tab = MOTION  # the chart tab they are placed in, and fed only while it is shown

    def __init__(self, gui: viser.GuiApi, container, window_s: float, max_points: int = 450,
                 height: int = 190):
        self.charts = {name: Chart(gui, container, spec, window_s, height) for name, spec in LIVE_CHARTS.items()}
        self.max_points = max_points
        self.window_s = window_s
        #: the history columns these charts draw
        self.keys = tuple(dict.fromkeys(s.key for spec in LIVE_CHARTS.values() for s in spec.series))

    def set_window(self, window_s: float) -> None:
        self.window_s = window_s
        for chart in self.charts.values():
            chart.set_window(window_s)

    def show(self, history: dict) -> None:
        """``history``: equally long SI arrays incl. ``t``; shows the last ``window_s`` seconds."""
        t = history["t"]
        if len(t) < 2:
            return
        idx, x = window_slice(t, self.window_s, self.max_points)
        if len(idx) == len(t):  # the window the loop sent is already the one drawn: no copies
            data = history
        else:
            data = {k: (None if v is None else v[idx]) for k, v in history.items()}
        for chart in self.charts.values():
            chart.show(x, data, scale=180.0 / np.pi)
