"""Plots of the measured manoeuvre (Ship tab) and the IMO summary per vessel to download.

* Zigzag: the heading change and the rudder against time, the ±y° lines,
  the executes (the rudder orders at 0 s and where the heading change
  reaches +y° and −y°) and the two overshoots drawn as bars from y° to the
  peak, each labelled with its value from
  :func:`workbench.experiments.manoeuvres.measure`. Kept zigzags
  (:mod:`workbench.app.views.snapshots`) are overlaid dashed.
* Turning circle: the track in ship lengths from the start, the original
  course up, turning to the right of the plot, with advance (along the
  original course at 90° of heading change), transfer (across at 90°) and
  tactical diameter (across at 180°) drawn as dimension lines.
* The IMO summary: the last finished measures of each manoeuvre of each
  vessel run in this tab, with their criteria and the true ship they were
  measured on (the Nomoto constants or the 3-DOF hull), as JSON.

The plots are SVG with the measures also in ``data-*`` attributes (exact
values; the labels round to 3 digits).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from workbench.data import jsonsafe
from workbench.experiments.manoeuvres import ZigzagMeasures
from workbench.app.views.snapshots import COLOURS, Snapshot, Snapshots

_W, _H = 550, 260
_L, _R, _T, _B = 44, 12, 24, 30
MAX_POINTS = 500
HEADING, RUDDER, MARK = "#1f2937", "#2563eb", "#dc2626"


def _decimated(*columns):
    n = len(columns[0])
    idx = np.unique(np.linspace(0, n - 1, min(n, MAX_POINTS)).astype(int))
    return [np.asarray(c)[idx] for c in columns]


def _polyline(xs, ys, colour, cls, dash=None, width=1.6) -> str:
    points = " ".join(f"{x:.1f},{y:.1f}" for x, y in zip(xs, ys) if np.isfinite(x) and np.isfinite(y))
    extra = f' stroke-dasharray="{dash}"' if dash else ""
    return f'<polyline class="{cls}" points="{points}" fill="none" stroke="{colour}" stroke-width="{width}"{extra}/>'


def _text(x, y, text, colour="#111", anchor="start", size=10, cls=None) -> str:
    c = f' class="{cls}"' if cls else ""
    return f'<text{c} x="{x:.1f}" y="{y:.1f}" font-size="{size}" fill="{colour}" text-anchor="{anchor}">{text}</text>'


def _first_after(t, change, start: float, sign: float, level: float) -> float:
    """First t after ``start`` at which sign·change reaches ``level``, or NaN."""
    if not math.isfinite(start):
        return math.nan
    hits = np.flatnonzero((t > start) & (sign * change >= level))
    return float(t[hits[0]]) if hits.size else math.nan


def zigzag_svg(t, psi, delta, m: ZigzagMeasures, kept=()) -> str:
    """Heading change and rudder (deg) against t (s from the first execute), executes and overshoots marked."""
    t = np.asarray(t, dtype=float)
    change = np.rad2deg(np.asarray(psi, dtype=float) - psi[0])
    rudder = np.rad2deg(np.asarray(delta, dtype=float))
    y = m.heading_deg
    # Each overshoot ends where the heading change reaches the other side: the 2nd overshoot's at
    # the fourth crossing of ±y°; the plot runs a little past it.
    fourth = _first_after(t, change, m.time_to_third_execute_s, 1.0, y)
    t_end = float(t[-1]) if t[-1] > 0 else 1.0
    if math.isfinite(fourth):
        t_end = min(t_end, 1.3 * fourth)
    keep = t <= t_end
    t, change, rudder = t[keep], change[keep], rudder[keep]
    reach = 1.15 * max(float(np.nanmax(np.abs(change))), float(np.nanmax(np.abs(rudder))), y)
    px = lambda v: _L + v / t_end * (_W - _L - _R)  # noqa: E731
    py = lambda v: _T + (reach - v) / (2 * reach) * (_H - _T - _B)  # noqa: E731
    out = [f'<rect x="{_L}" y="{_T}" width="{_W - _L - _R}" height="{_H - _T - _B}" fill="none" stroke="#bbb"/>',
           _text(_L, 14, f"{m.rudder_deg:g}/{m.heading_deg:g} zigzag: heading change ψ − ψ0 (black) and rudder δ "
                         f"(blue), deg, against t (s)", size=11)]
    for level in (y, -y, 0.0):
        out.append(f'<line x1="{_L}" y1="{py(level):.1f}" x2="{_W - _R}" y2="{py(level):.1f}" stroke="#999" '
                   f'stroke-dasharray="{"1 0" if level == 0 else "4 3"}"/>')
        out.append(_text(_L - 3, py(level) + 3, f"{level:+g}" if level else "0", anchor="end"))
    out.append(_text(_W - _R, _H - 4, f"t (s), 0 … {t_end:.0f}", anchor="end"))
    for i, k in enumerate(kept):
        xs = np.linspace(0.0, t_end, MAX_POINTS)
        out.append(_polyline(px(xs), py(k.on(xs)), COLOURS[i % len(COLOURS)], "kept-zigzag", "5 3", 1.3))
        out.append(_text(_W - _R - 4, _T + 12 + 11 * i, f"kept: {k.label}", COLOURS[i % len(COLOURS)], "end"))
    tt, cc, rr = _decimated(t, change, rudder)
    out.append(_polyline(px(tt), py(rr), RUDDER, "zigzag-rudder", "6 3", 1.2))
    out.append(_polyline(px(tt), py(cc), HEADING, "zigzag-heading"))
    executes = [(1, 0.0), (2, m.time_to_second_execute_s), (3, m.time_to_third_execute_s)]
    for n, when in executes:
        if math.isfinite(when):
            out.append(f'<line class="execute" x1="{px(when):.1f}" y1="{_T}" x2="{px(when):.1f}" y2="{_H - _B}" '
                       f'stroke="{MARK}" stroke-dasharray="2 3"/>')
            label = f"{n}{'st' if n == 1 else 'nd' if n == 2 else 'rd'} execute {when:.3g} s"
            out.append(_text(px(when) + 3, _H - _B - 4 - 11 * (n - 1), label, MARK, cls="execute-label"))
    for n, overshoot, start, stop, sign in ((1, m.first_overshoot_deg, m.time_to_second_execute_s,
                                             m.time_to_third_execute_s, 1.0),
                                            (2, m.second_overshoot_deg, m.time_to_third_execute_s, fourth, -1.0)):
        if not (math.isfinite(overshoot) and math.isfinite(start) and math.isfinite(stop)):
            continue
        inside = (t >= start) & (t <= stop)
        when = float(t[inside][np.argmax(sign * change[inside])])
        out.append(f'<line class="overshoot" x1="{px(when):.1f}" y1="{py(sign * y):.1f}" x2="{px(when):.1f}" '
                   f'y2="{py(sign * (y + overshoot)):.1f}" stroke="{MARK}" stroke-width="3"/>')
        out.append(_text(px(when) + 4, py(sign * (y + overshoot)) - 4 * sign + (8 if sign < 0 else 0),
                         f"{'1st' if n == 1 else '2nd'} overshoot {overshoot:.3g}°", MARK,
                         "end" if px(when) > 0.7 * _W else "start", cls="overshoot-label"))
    data = (f'data-first-overshoot="{m.first_overshoot_deg!r}" data-second-overshoot="{m.second_overshoot_deg!r}" '
            f'data-second-execute="{m.time_to_second_execute_s!r}" data-third-execute="{m.time_to_third_execute_s!r}"')
    return (f'<svg class="zigzag-plot" {data} width="100%" viewBox="0 0 {_W} {_H}" '
            f'xmlns="http://www.w3.org/2000/svg" font-family="sans-serif">{"".join(out)}</svg>')


def turning_svg(t, psi, north, east, m, length_m: float) -> str:
    """The turning track in ship lengths, the original course up, with advance, transfer and
    tactical diameter as dimension lines."""
    t = np.asarray(t, dtype=float)
    psi = np.asarray(psi, dtype=float)
    turn = psi - psi[0]
    sign = 1.0 if turn[-1] >= 0 else -1.0
    c, s = math.cos(psi[0]), math.sin(psi[0])
    dn, de = np.asarray(north) - north[0], np.asarray(east) - east[0]
    along, across = (dn * c + de * s) / length_m, sign * (-dn * s + de * c) / length_m
    xs = [across.min(), across.max(), 0.0]
    ys = [along.min(), along.max(), 0.0]
    span = 1.1 * max(max(xs) - min(xs), max(ys) - min(ys), 1.0)
    size = _H - _T - _B
    x0, y0 = min(xs) - 0.05 * span, max(ys) + 0.05 * span
    px = lambda v: _L + (v - x0) / span * size  # noqa: E731
    py = lambda v: _T + (y0 - v) / span * size  # noqa: E731
    a, tr, td = (m.advance_m / length_m, m.transfer_m / length_m, m.tactical_diameter_m / length_m)
    out = [f'<rect x="{_L}" y="{_T}" width="{size}" height="{size}" fill="none" stroke="#bbb"/>',
           _text(_L, 14, f"Turning circle ({m.rudder_deg:g}° rudder): track in ship lengths L = {length_m:g} m, "
                         "original course up", size=11),
           _text(_L + size / 2, _H - 8, "across the original course (L)", anchor="middle"),
           _text(_L - 4, _T + 10, "along", anchor="end"), _text(_L - 4, _T + 22, "(L) ↑", anchor="end")]
    aa, cc = _decimated(along, across)
    out.append(_polyline(px(cc), py(aa), HEADING, "turning-track"))
    out.append(f'<circle cx="{px(0):.1f}" cy="{py(0):.1f}" r="3" fill="{HEADING}"/>')
    rows = []
    if math.isfinite(a):
        out.append(f'<line class="advance" x1="{px(0):.1f}" y1="{py(0):.1f}" x2="{px(0):.1f}" y2="{py(a):.1f}" '
                   f'stroke="{MARK}" stroke-width="2.5"/>')
        out.append(f'<line class="transfer" x1="{px(0):.1f}" y1="{py(a):.1f}" x2="{px(tr):.1f}" y2="{py(a):.1f}" '
                   f'stroke="{RUDDER}" stroke-width="2.5"/>')
        rows += [("advance", a, m.advance_m, MARK), ("transfer", tr, m.transfer_m, RUDDER)]
    if math.isfinite(td):
        at180 = float(np.interp(m.time_to_180_s, t - t[0], along)) / 1.0
        out.append(f'<line class="tactical-diameter" x1="{px(0):.1f}" y1="{py(at180):.1f}" x2="{px(td):.1f}" '
                   f'y2="{py(at180):.1f}" stroke="#16a34a" stroke-width="2.5"/>')
        rows.append(("tactical diameter", td, m.tactical_diameter_m, "#16a34a"))
    for i, (name, lengths, metres, colour) in enumerate(rows):
        out.append(_text(_L + size + 10, _T + 14 + 14 * i, f"{name} {lengths:.3g} L ({metres:.4g} m)", colour,
                         cls="turning-label"))
    data = (f'data-advance-m="{m.advance_m!r}" data-transfer-m="{m.transfer_m!r}" '
            f'data-tactical-diameter-m="{m.tactical_diameter_m!r}" data-length-m="{length_m!r}"')
    return (f'<svg class="turning-plot" {data} width="100%" viewBox="0 0 {_W} {_H}" '
            f'xmlns="http://www.w3.org/2000/svg" font-family="sans-serif">{"".join(out)}</svg>')


def summary_entry(measures, true_ship: str = "") -> dict:
    """One manoeuvre's measures and criteria as plain data (for the IMO summary), with the ship they were
    measured on (``true_ship``: the report's label, the Nomoto constants or the 3-DOF hull)."""
    values = {k: v for k, v in dataclasses.asdict(measures).items() if k != "criteria"}
    criteria = [{"name": c.name, "value": c.value, "limit": c.limit, "unit": c.unit, "passed": c.passed}
                for c in measures.criteria]
    return {"true_ship": true_ship, "measures": values, "criteria": criteria}


def summary_json(summary: dict) -> str:
    """The IMO summary {vessel record: {manoeuvre: entry}} with each vessel's length and speed, as JSON."""
    vessels = {}
    for vessel, runs in summary.items():
        part = vessel.particulars
        vessels[vessel.key] = {"length_m": part.length_m, "speed_mps": part.speed_mps, "manoeuvres": runs}
    return jsonsafe.dumps({"standard": "IMO MSC.137(76)", "vessels": vessels})


class ManoeuvrePlots:
    """The zigzag or turning plot of the running manoeuvre, its snapshots, and the summary download."""

    def __init__(self, gui, container):
        import viser

        with container:
            self.plot = gui.add_html("", visible=False)
        self.snapshots = Snapshots(gui, container, "zigzag")
        self.snapshots.keep_button.visible = self.snapshots.clear_button.visible = False
        with container:
            self.download = gui.add_button("Download IMO summary (JSON)", icon=viser.Icon.DOWNLOAD, visible=False,
                                           hint="The last finished manoeuvres of each vessel in this tab, "
                                                "with the MSC.137(76) criteria")
        self.download.on_click(lambda e: self.send(e.client))
        self.summary: dict = {}  # {Vessel: {manoeuvre: summary_entry}}
        self._zigzag: Snapshot | None = None  # the zigzag shown, for "keep"
        self._report = None

    def refresh(self) -> None:
        """Carry out a keep or clear asked for since the last push, and redraw (loop thread)."""
        if self.snapshots.pending is not None and self.snapshots.apply(self._zigzag) and self._report is not None:
            self.show(self._report)

    def show(self, report) -> None:
        """Draw ``report``'s run (loop thread); a finished one enters the summary."""
        run = report.run if report is not None else None
        if run is None or report.measures is None or len(run["t"]) < 3:
            self.plot.visible = self.snapshots.keep_button.visible = False
            self.snapshots.clear_button.visible = bool(self.snapshots.kept)
            self._report = None
            return
        self._report = report
        m = report.measures
        zigzag = isinstance(m, ZigzagMeasures)
        if zigzag:
            self.plot.content = zigzag_svg(run["t"], run["psi"], run.get("delta", run["delta_cmd"]), m,
                                           self.snapshots.kept)
            self._zigzag = Snapshot(report.label or report.vessel.name, np.array(run["t"]),
                                    np.rad2deg(np.array(run["psi"]) - run["psi"][0]))
        else:
            self.plot.content = turning_svg(run["t"], run["psi"], run["north"], run["east"], m,
                                            report.vessel.particulars.length_m)
        self.plot.visible = True
        self.snapshots.keep_button.visible = zigzag
        self.snapshots.clear_button.visible = zigzag or bool(self.snapshots.kept)
        if report.done:
            self.summary.setdefault(report.vessel, {})[report.name] = summary_entry(m, report.label)
            self.download.visible = True

    def send(self, client) -> None:
        if client is not None and self.summary:
            client.send_file_download("imo_summary.json", summary_json(self.summary).encode(), save_immediately=True)
