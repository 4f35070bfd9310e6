"""uPlot charts of one session: rolling live plots and the identification overlays.

Every chart uses a relative time axis (t − t_now, s) with a fixed range:
uPlot's x scale is told it is not unix time (``"time": False``), and a
fixed range keeps the axis from latching to a bogus window (a client quirk
seen with auto-ranged axes). A shown series must never start with NaN nor
be all NaN (either blanks the chart), so a chart is built only from the
series that have data; when that set changes (EKF toggled, a zigzag without
set-point) the chart is removed and added again at the same place.

Values arrive in SI units and are shown in degrees.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import viser

#: Colours chosen to stay distinguishable for common colour-vision deficiencies.
TRUE = "#1f2937"
MEASURED = "#9ca3af"
ESO = "#e67e22"
EKF = "#8e44ad"
SETPOINT = "#16a34a"
COMMAND = "#2563eb"
PREDICTED = "#dc2626"


@dataclass(frozen=True)
class Series:
    key: str  # column of the data dict
    label: str
    stroke: str
    dash: tuple | None = None
    width: float = 1.5


@dataclass(frozen=True)
class ChartSpec:
    title: str
    unit: str
    series: tuple


LIVE_CHARTS = {
    "heading": ChartSpec("Heading ψ (compass, deg)", "deg", (
        Series("psi", "true", TRUE), Series("psi_meas", "measured", MEASURED, width=1.0),
        Series("z1", "ESO ẑ1", ESO), Series("ekf_psi", "EKF", EKF, (2, 3)),
        Series("psi_set", "set-point", SETPOINT, (6, 4)))),
    "yaw_rate": ChartSpec("Yaw rate r = ψ' (deg/s)", "deg/s", (
        Series("r", "true", TRUE), Series("z2", "ESO ẑ2", ESO), Series("ekf_r", "EKF", EKF, (2, 3)))),
    "yaw_acc": ChartSpec("Yaw acceleration r' = ψ'' (deg/s²)", "deg/s²", (
        Series("r_dot", "true", TRUE), Series("z3", "ESO ẑ3", ESO), Series("ekf_r_dot", "EKF", EKF, (2, 3)))),
    "jerk": ChartSpec("ψ''' = r'' (deg/s³), regression target", "deg/s³", (
        Series("r_ddot", "true", TRUE), Series("z4", "ESO ẑ4 (extended state)", ESO))),
    "rudder": ChartSpec("Rudder angle δ (deg)", "deg", (
        Series("delta", "true", TRUE), Series("delta_meas", "measured", MEASURED, width=1.0),
        Series("delta_hat", "estimated", ESO), Series("delta_cmd", "command δc", COMMAND, (6, 4)))),
    "rudder_rate": ChartSpec("Rudder rate δ' (deg/s)", "deg/s", (
        Series("delta_dot", "true", TRUE), Series("delta_dot_hat", "estimated", ESO))),
}


def decimate_index(n: int, max_points: int) -> np.ndarray:
    """Indices of at most ``max_points`` samples out of n, always including the last one."""
    stride = max(1, -(-n // max_points))
    return np.arange(n - 1, -1, -stride)[::-1]


def _engineering_exponent(columns, current: int = 0) -> int:
    """Exponent e (a multiple of 3) so that the peak × 10^-e reads well on an axis.

    Keeps ``current`` while the scaled peak stays in [0.01, 10⁴) (no flicker
    between rebuilds); otherwise 0 if the raw peak is in that range, else the
    exponent that brings the peak into [1, 1000).
    """
    peak = max((np.nanmax(np.abs(c)) for c in columns if np.any(np.isfinite(c))), default=0.0)
    if not np.isfinite(peak) or peak == 0:
        return current
    if 1e-2 <= peak * 10.0 ** -current < 1e4:
        return current
    if 1e-2 <= peak < 1e4:
        return 0
    return int(3 * np.floor(np.log10(peak) / 3))


def _usable(column) -> bool:
    return column is not None and len(column) > 0 and np.isfinite(column[0])


class Chart:
    """One uPlot chart whose series set can change; rebuilt in place when it does."""

    def __init__(self, gui: viser.GuiApi, container, spec: ChartSpec, window_s: float, height: int = 170):
        self.gui = gui
        self.container = container  # rebuilt charts must land in the same folder, from any thread
        self.spec = spec
        self.window_s = window_s
        self.height = height
        self.handle = None
        self.keys: tuple = ()
        self.order = None
        self.exponent = 0  # values shown x 10^-exponent, so tiny third derivatives get readable ticks

    def _build(self, keys: tuple, x, columns) -> None:
        series = [{"label": "t − t_now (s)"}]
        for s in self.spec.series:
            if s.key in keys:
                entry = {"label": s.label, "stroke": s.stroke, "width": s.width}
                if s.dash:
                    entry["dash"] = list(s.dash)
                series.append(entry)
        if self.handle is not None:
            self.order = self.handle.order
            self.handle.remove()
        with self.container:
            self.handle = self.gui.add_uplot(
                data=(x, *columns), series=tuple(series), title=self.spec.title,
                scales={"x": {"time": False, "range": [-self.window_s, 0.0]}, "y": {"auto": True}},
                axes=({"label": "t − t_now (s)"},
                      {"label": self.spec.unit if not self.exponent else f"{self.spec.unit} × 1e{self.exponent}"}),
                legend={"show": True}, cursor={"show": True}, height=self.height, order=self.order)
        self.keys = keys

    def show(self, x: np.ndarray, data: dict, scale: float = 1.0) -> None:
        """Plot ``data[key]·scale`` against ``x`` for every series that has data."""
        keys = tuple(s.key for s in self.spec.series if _usable(data.get(s.key)))
        if not keys or len(x) < 2:
            return
        columns = [np.asarray(data[k], dtype=float) * scale for k in keys]
        exponent = _engineering_exponent(columns, self.exponent)
        if exponent != self.exponent:
            self.exponent = exponent
            self.keys = ()
        if self.exponent:
            columns = [c * 10.0 ** -self.exponent for c in columns]
        if keys != self.keys or self.handle is None:
            self._build(keys, x, columns)
        else:
            self.handle.data = (x, *columns)

    def set_window(self, window_s: float) -> None:
        if window_s != self.window_s:
            self.window_s = window_s
            if self.handle is not None:
                self.handle.scales = {"x": {"time": False, "range": [-window_s, 0.0]}, "y": {"auto": True}}

    @property
    def uuid(self) -> str | None:
        return None if self.handle is None else self.handle._impl.uuid

    def remove(self) -> None:
        if self.handle is not None:
            self.handle.remove()
            self.handle = None
            self.keys = ()


class LivePlots:
    """The rolling charts of :data:`LIVE_CHARTS`, fed from the session's recent history."""

    def __init__(self, gui: viser.GuiApi, container, window_s: float, max_points: int = 700):
        self.charts = {name: Chart(gui, container, spec, window_s) for name, spec in LIVE_CHARTS.items()}
        self.max_points = max_points
        self.window_s = window_s

    def set_window(self, window_s: float) -> None:
        self.window_s = window_s
        for chart in self.charts.values():
            chart.set_window(window_s)

    def show(self, history: dict) -> None:
        """``history``: equally long SI arrays incl. ``t``; shows the last ``window_s`` seconds."""
        t = history["t"]
        if len(t) < 2:
            return
        keep = t >= t[-1] - self.window_s
        idx = decimate_index(int(np.count_nonzero(keep)), self.max_points) + (len(t) - int(np.count_nonzero(keep)))
        x = t[idx] - t[-1]
        data = {k: (None if v is None else v[idx]) for k, v in history.items()}
        for chart in self.charts.values():
            chart.show(x, data, scale=180.0 / np.pi)


VALIDATION_CHARTS = {
    "r_ddot": ChartSpec("Validation: ψ''' target vs identified model (deg/s³)", "deg/s³", (
        Series("target", "target (from log)", TRUE), Series("pred", "identified model", PREDICTED))),
    "heading": ChartSpec("Validation: heading vs free-run simulation (deg)", "deg", (
        Series("target", "measured", TRUE), Series("pred", "identified model, free run", PREDICTED))),
}


class ValidationPlots:
    """Overlays of an identification result on its validation window."""

    def __init__(self, gui: viser.GuiApi, container, max_points: int = 1500):
        self.gui = gui
        self.container = container
        self.max_points = max_points
        self.charts: dict[str, Chart] = {}

    def show(self, series: dict) -> list[str]:
        """Draw the overlays from ``IdentificationResult.series``; returns the charts drawn."""
        t = series.get("t_val")
        drawn = []
        if t is None or len(t) < 2:
            return drawn
        t = np.asarray(t, dtype=float)
        idx = decimate_index(len(t), self.max_points)
        x = t[idx] - t[-1]
        pairs = {"r_ddot": ("r_ddot_target", "r_ddot_pred"), "heading": ("heading_val", "heading_sim")}
        for name, (target, pred) in pairs.items():
            if series.get(target) is None or series.get(pred) is None:
                continue
            data = {"target": np.asarray(series[target], dtype=float)[idx],
                    "pred": np.asarray(series[pred], dtype=float)[idx]}
            span = float(t[-1] - t[0])
            chart = self.charts.get(name)
            if chart is None:
                chart = self.charts[name] = Chart(self.gui, self.container, VALIDATION_CHARTS[name], span,
                                                   height=200)
            chart.window_s = span
            chart.keys = ()  # a new result: rebuild so the fixed x range matches its window
            chart.show(x, data, scale=180.0 / np.pi)
            drawn.append(name)
        return drawn
