"""The Estimates tab of the chart panel: per state true, estimate and error, with RMS readouts.

For each ESO state (ψ, r = ψ', ψ'', ψ''') one chart shows the simulated
truth, the ESO estimate, the estimation error (estimate − truth) and the
EKF when shown. The y axis is fixed to the truth's range (with a margin), so
a noisy estimate is clipped at the edge rather than squeezing the truth to
a flat line; the error trace shows how far off it is. Above the charts a
readout gives the RMS error of each state over the visible window, in the
state's unit and as a share of the state's own RMS (the numbers of
:func:`workbench.observers.tuning.estimation_errors`).

Below them, "disturbance: true vs ESO estimate" compares the ESO's lumped
disturbance, :func:`workbench.ship.model.unexplained_yaw` on [ẑ4, ẑ3, ẑ2] and the
rudder observer's δ̂, δ̂' (Eq. 29 rearranged: what ψ''' holds beyond the
linear rudder model), with the simulation's true lumped disturbance
[K·δ_e + r − H(r)]/(T1·T2); its RMS error is in the readout.

A "detail" window shows only the last 30·(4/ω0) seconds, so the lag of the
ψ''' estimate (4/ω0, :func:`workbench.observers.tuning.lag_s`) is visible.
"""

from __future__ import annotations

import numpy as np
import viser

from workbench.ship.model import unexplained_yaw
from workbench.observers.tuning import detail_span, estimation_errors, lag_s
from workbench.app.views.layout import ESTIMATES
from workbench.app.views.plots import EKF, ERROR, ESO, TRUE, Chart, ChartSpec, Series, window_slice

#: (state, truth key, ESO key, EKF key, label, unit) per chart.
STATE_ROWS = (
    ("psi", "psi", "z1", "ekf_psi", "Heading ψ", "°"),
    ("r", "r", "z2", "ekf_r", "Yaw rate r = ψ'", "°/s"),
    ("r_dot", "r_dot", "z3", "ekf_r_dot", "Yaw acceleration ψ''", "°/s²"),
    ("r_ddot", "r_ddot", "z4", None, "ψ''' (the regression target)", "°/s³"),
)

#: Narrowest y range of an Estimates chart, in displayed units: a truth that is flat (a ship at
#: rest, a calm sea's zero disturbance) would otherwise get an axis of 10⁻¹³ reading "0, 0, −0".
MIN_SPAN = 0.01


def truth_range(values: np.ndarray, margin: float = 0.25, floor: float = MIN_SPAN):
    """(lo, hi) covering ``values`` with a margin, at least ``floor`` wide; None when there is
    nothing finite to cover."""
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return None
    lo, hi = float(finite.min()), float(finite.max())
    span = max(hi - lo, 1e-3 * max(abs(lo), abs(hi)), floor, 1e-12)
    middle = (lo + hi) / 2
    return middle - (0.5 + margin) * span, middle + (0.5 + margin) * span


def _fmt(x: float) -> str:
    return "—" if not np.isfinite(x) else f"{x:.2g}"


#: Above this share of the state's own RMS the state is about zero and the share says nothing.
MAX_PERCENT = 1000.0


def _percent(x: float) -> str:
    if not np.isfinite(x):
        return "—"
    if x > MAX_PERCENT:
        return f"> {MAX_PERCENT:.0f}: the state is ≈ 0 here"
    return f"{x:.3g}" if x < 100 else f"{x:.0f}"


class ObserverView:
    """Charts and readout of the observer tab, fed from the session's history window."""

    tab = ESTIMATES  # the chart tab they are placed in, and fed only while it is shown

    def __init__(self, gui: viser.GuiApi, container, window_s: float, max_points: int = 360, height: int = 128):
        self.gui = gui
        with container:
            self.readout = gui.add_markdown("RMS estimation error over the window: waiting for data")
        self.charts = {}
        for state, truth, eso, ekf, label, unit in STATE_ROWS:
            series = [Series(truth, "true", TRUE), Series(eso, "ESO", ESO), Series(f"err_{state}", "ESO − true", ERROR, width=1.0)]
            if ekf:
                series.append(Series(ekf, "EKF", EKF, (2, 3)))
            spec = ChartSpec(f"{label} ({unit}) vs t − t_now (s)", unit, tuple(series), compact=True)
            self.charts[state] = Chart(gui, container, spec, window_s, height)
        spec = ChartSpec("Disturbance: true vs ESO estimate (°/s³) vs t − t_now (s)", "°/s³",
                         (Series("disturbance", "true", TRUE), Series("disturbance_hat", "ESO", ESO),
                          Series("err_disturbance", "ESO − true", ERROR, width=1.0)), compact=True)
        self.charts["disturbance"] = Chart(gui, container, spec, window_s, height)
        self.disturbance_rms = None  # RMS error of the ESO's disturbance over the window, rad/s³
        self.disturbance_scale = float("nan")  # RMS of the true disturbance, rad/s³
        self.window_s = window_s
        self.max_points = max_points
        self.rms = {}       # state → RMS error over the visible window, SI
        self.ekf_rms = {}   # state → RMS error of the EKF, when shown
        self.relative = {}  # state → RMS error / RMS of the state

    def show(self, history: dict, window_s: float, omega0: float | None, detail: bool, params=None) -> None:
        """Draw the window ``history`` (SI); ``params``: the plant the ESO's disturbance is read with."""
        t = history["t"]
        if len(t) < 2:
            return
        if params is not None and history.get("disturbance") is not None:
            history = dict(history, disturbance_hat=disturbance_estimate(params, history))
        span = detail_span(omega0, window_s) if (detail and omega0) else window_s
        full = t >= t[-1] - span
        truth = np.column_stack([history[row[1]][full] for row in STATE_ROWS])
        estimate = np.column_stack([history[row[2]][full] for row in STATE_ROWS])
        errors = estimation_errors(truth, estimate)
        scale = np.sqrt(np.nanmean(truth ** 2, axis=0))
        for i, row in enumerate(STATE_ROWS):
            self.rms[row[0]] = float(errors.rms[i])
            self.relative[row[0]] = float(errors.rms[i] / scale[i]) if scale[i] > 0 else float("nan")
        self.disturbance_rms = None
        if "disturbance_hat" in history:
            e = history["disturbance_hat"][full] - history["disturbance"][full]
            e = e[np.isfinite(e)]
            self.disturbance_rms = float(np.sqrt(np.mean(e ** 2))) if e.size else None
            self.disturbance_scale = float(np.sqrt(np.nanmean(np.asarray(history["disturbance"][full],
                                                                         dtype=float) ** 2)))
        self.ekf_rms = {}
        for state, truth_key, _, ekf_key, _, _ in STATE_ROWS:
            if ekf_key and history.get(ekf_key) is not None:
                e = history[ekf_key][full] - history[truth_key][full]
                e = e[np.isfinite(e)]
                if e.size:
                    self.ekf_rms[state] = float(np.sqrt(np.mean(e ** 2)))
        idx, x = window_slice(t, span, self.max_points)
        data = {k: (None if v is None else v[idx]) for k, v in history.items()}
        for state, truth_key, eso_key, _, _, _ in STATE_ROWS:
            data[f"err_{state}"] = data[eso_key] - data[truth_key]
            chart = self.charts[state]
            chart.set_window(span)
            _show_on_truth_range(chart, x, data, truth_key)
        if "disturbance_hat" in data:
            data["err_disturbance"] = data["disturbance_hat"] - data["disturbance"]
            chart = self.charts["disturbance"]
            chart.set_window(span)
            _show_on_truth_range(chart, x, data, "disturbance")
        self.readout.content = self.readout_text(omega0, span if detail else None)

    def readout_text(self, omega0: float | None, detail_s: float | None) -> str:
        units = {"psi": "°", "r": "°/s", "r_dot": "°/s²", "r_ddot": "°/s³"}
        names = {"psi": "ψ", "r": "r", "r_dot": "ψ''", "r_ddot": "ψ'''"}
        parts = [f"{names[s]} **{_fmt(np.rad2deg(self.rms[s]))} {units[s]}** ({_percent(100 * self.relative[s])} %)"
                 for s in names if s in self.rms]
        head = "RMS ESO error" + (f" (last {detail_s:.3g} s)" if detail_s else " over the window")
        lag = f" · ψ''' lag 4/ω0 = {lag_s(omega0):.3g} s" if omega0 else ""
        if self.disturbance_rms is not None:
            scale = self.disturbance_scale
            share = 100 * self.disturbance_rms / scale if scale > 0 else float("nan")
            parts.append(f"disturbance **{_fmt(np.rad2deg(self.disturbance_rms))} °/s³** ({_percent(share)} %)")
        if self.ekf_rms:
            parts.append("EKF: " + ", ".join(f"{names[s]} {_fmt(np.rad2deg(v))} {units[s]}"
                                             for s, v in self.ekf_rms.items()))
        key = "Lines: black true · orange ESO · pink ESO − true · dotted purple EKF"
        return f"{head}{lag} (% of the state's RMS):  \n" + " · ".join(parts) + "  \n" + key


def disturbance_estimate(params, history: dict) -> np.ndarray:
    """The ESO's lumped disturbance, rad/s³: ψ''' from ẑ4 less the linear rudder model of ẑ3, ẑ2
    and the rudder observer's δ̂, δ̂' (:func:`workbench.ship.model.unexplained_yaw`)."""
    def column(key):
        return np.asarray(history[key], dtype=float)
    return unexplained_yaw(params, column("z4"), column("z3"), column("z2"), column("delta_hat"),
                           column("delta_dot_hat"))


def _show_on_truth_range(chart, x, data: dict, truth_key: str) -> None:
    """Draw ``chart`` in degrees with its y axis on the truth's range (a noisy estimate is clipped)."""
    deg = 180.0 / np.pi
    chart.show(x, data, scale=deg)
    shown = deg * 10.0 ** -chart.exponent
    truth = np.asarray(data[truth_key], dtype=float) * shown
    # A flat truth leaves the axis to the estimate's spread around it (or MIN_SPAN).
    error = data.get(f"err_{truth_key}")  # (each chart's error series is named after its truth)
    error = np.asarray(error if error is not None else [np.nan], dtype=float) * shown
    spread = float(np.nanpercentile(np.abs(error), 95)) * 2 if np.any(np.isfinite(error)) else 0.0
    flat = np.nanmax(truth) - np.nanmin(truth) < MIN_SPAN if np.any(np.isfinite(truth)) else True
    rng = truth_range(truth, floor=max(MIN_SPAN, spread if flat else 0.0))
    if rng is not None and (chart.y_range is None or not _contains(chart.y_range, rng)
                            or _span(chart.y_range) > 3 * _span(rng)):
        lo, hi = tick_range(*_widen(rng))
        chart.set_y_range((lo, hi), splits=(lo, (lo + hi) / 2, hi))


def tick_range(lo: float, hi: float) -> tuple[float, float]:
    """(lo, hi) widened to whole multiples of a round step (1, 2 or 5 × 10^k) at least half the span.

    The Estimates charts' plots are ~80 px tall at 1280×720 and uPlot keeps 30 px between labels,
    so a range such as −6.9 … 6.5° got a tick every 10° and one label, "0". On round ends two
    steps apart the chart is given both ends and the middle as its labels (uPlot's own step,
    chosen from the pixels, may be the whole span: two labels).
    """
    half = (hi - lo) / 2
    if not (np.isfinite(half) and half > 0):
        return lo, hi
    exponent = np.floor(np.log10(half))
    step = next(m * 10.0 ** exponent for m in (1.0, 2.0, 5.0, 10.0) if m * 10.0 ** exponent >= half * (1 - 1e-9))
    return float(np.floor(lo / step + 1e-9) * step), float(np.ceil(hi / step - 1e-9) * step)


def _span(r) -> float:
    return r[1] - r[0]


def _contains(outer, inner) -> bool:
    return outer[0] <= inner[0] and inner[1] <= outer[1]


def _widen(r, by: float = 0.15):
    """A little extra room, so the range is not reset on every push of a growing signal."""
    pad = by * _span(r)
    return r[0] - pad, r[1] + pad
