"""Teaching views of the chart panel: the closed loop (Loop tab) and the ship's own response (Ship tab).

Loop: a live pole–zero map of plant + steering gear + the chosen autopilot
(article Eq. 1, 3, 5; PD / PID of :mod:`workbench.ship.autopilot`), drawn as SVG (all poles, and a zoom on the slow modes next
to the origin), a table of the modes with damping ratio ζ and natural
frequency ωn, the closed-loop heading response to a set-point step with a
grey ghost of the response before the last change, and the model's
equations with the current numbers; the root loci over k_p (and k_d for PD
and PID), the open loop's Bode plot with its gain and phase margins
(:mod:`workbench.app.views.loop_bode`), and kept step responses overlaid
on the current one (:mod:`workbench.app.views.snapshots`). Ship: the open-loop yaw-rate response
to a rudder step and the Bode plot of r/δ, second-order Nomoto against the
first-order approximation T = T1 + T2 − T3. The numbers come from
:mod:`workbench.experiments.responses`; this module only draws them.
"""

from __future__ import annotations

import numpy as np
import viser

from workbench.ship import autopilot as ap
from workbench.ship.model import format_poles
from workbench.experiments.responses import (closed_loop_map, closed_loop_step, critical_gain, open_loop_bode, open_loop_step)
from workbench.ship.fleet import Vessel
from workbench.ship.vessels import NomotoParams
from workbench.app.views.locus import derivative_locus, locus_caption, locus_svg, root_locus
from workbench.app.views.loop_bode import loop_bode
from workbench.app.views.snapshots import COLOURS, DASH, Snapshot, Snapshots, gains_label
from workbench.app.views.plots import COMMAND, GHOST, PREDICTED, TRUE, Chart, ChartSpec, Series

RUDDER_STEP_DEG = 10.0
_W, _H = 270, 210  # one pole–zero panel, px


#: A pole this close to the imaginary axis (relative to the largest pole) is on it: marginal.
MARGINAL_TOL = 1e-9


def pole_kinds(poles) -> list[str]:
    """"stable", "marginal" (on the imaginary axis, e.g. PID's integrator at 0 with k_i = 0) or
    "unstable" (in the right half-plane) for each pole."""
    poles = np.asarray(poles, dtype=complex)
    tol = MARGINAL_TOL * max(float(np.abs(poles).max(initial=0.0)), 1.0)
    return ["unstable" if p.real > tol else "marginal" if p.real >= -tol else "stable" for p in poles]


def stability_word(poles) -> str:
    """The worst of :func:`pole_kinds`: what the loop as a whole is."""
    kinds = set(pole_kinds(poles))
    return "unstable" if "unstable" in kinds else "marginal" if "marginal" in kinds else "stable"


def _svg_panel(poles: np.ndarray, zeros: np.ndarray, half_width: float, title: str, x0: float) -> str:
    """One square-ish panel of the s-plane, centred so the imaginary axis is visible."""
    r = half_width
    left, right = -r, 0.35 * r
    top = 0.8 * r

    def px(z):
        return x0 + 30 + (z.real - left) / (right - left) * (_W - 40), 20 + (top - z.imag) / (2 * top) * (_H - 40)

    x_axis0, y_axis0 = px(complex(0, 0))
    out = [f'<rect x="{x_axis0:.1f}" y="20" width="{x0 + _W - 10 - x_axis0:.1f}" height="{_H - 40}" '
           f'fill="#fde2e2"/>',
           f'<text x="{x0 + _W - 12}" y="34" font-size="10" text-anchor="end" fill="#b91c1c">unstable</text>',
           f'<line x1="{x0 + 30}" y1="{y_axis0:.1f}" x2="{x0 + _W - 10}" y2="{y_axis0:.1f}" stroke="#888"/>',
           f'<line x1="{x_axis0:.1f}" y1="20" x2="{x_axis0:.1f}" y2="{_H - 20}" stroke="#888"/>',
           f'<text x="{x0 + 30}" y="14" font-size="11" font-weight="bold">{title}</text>',
           f'<text x="{x0 + 30}" y="{_H - 6}" font-size="10">{left:.3g}</text>',
           f'<text x="{x_axis0:.1f}" y="{_H - 6}" font-size="10" text-anchor="middle">0</text>',
           f'<text x="{x0 + _W - 10}" y="{_H - 6}" font-size="10" text-anchor="end">Re (1/s)</text>',
           f'<text x="{x_axis0 + 3:.1f}" y="30" font-size="10">Im {top:.2g}</text>']
    for z in zeros:
        if left <= z.real <= right and abs(z.imag) <= top:
            x, y = px(z)
            out.append(f'<circle class="zero" cx="{x:.1f}" cy="{y:.1f}" r="5" fill="none" stroke="{COMMAND}" '
                       f'stroke-width="2"/>')
    colours = {"unstable": ("pole-unstable", "#dc2626"), "marginal": ("pole-marginal", "#d97706"),
               "stable": ("pole", TRUE)}
    for p, kind in zip(poles, pole_kinds(poles)):
        x, y = px(complex(np.clip(p.real, left, right), np.clip(p.imag, -top, top)))
        cls, colour = colours[kind]
        out.append(f'<g class="{cls}" stroke="{colour}" stroke-width="2.5"><line x1="{x - 5:.1f}" y1="{y - 5:.1f}" '
                   f'x2="{x + 5:.1f}" y2="{y + 5:.1f}"/><line x1="{x - 5:.1f}" y1="{y + 5:.1f}" x2="{x + 5:.1f}" '
                   f'y2="{y - 5:.1f}"/></g>')
    return "".join(out)


def pole_zero_svg(poles: np.ndarray, zeros: np.ndarray) -> str:
    """Two s-plane panels: every pole and zero, and a zoom on the slowest modes near the origin."""
    everything = np.concatenate([poles, zeros]) if zeros.size else poles
    reach = 1.1 * max(float(np.abs(everything).max()), 1e-6)
    # The zoom frames the slowest mode away from the origin: a pole at 0 (an integrator with
    # k_i = 0) would shrink it to nothing.
    moving = poles[np.abs(poles) > MARGINAL_TOL * max(reach, 1.0)]
    slowest = moving[np.argmax(moving.real)] if moving.size else complex(reach / 10)
    slow = 2.5 * max(float(abs(slowest)), 1e-6)
    body = (_svg_panel(poles, zeros, reach, "all poles ✕ and zeros ○", 0)
            + _svg_panel(poles, zeros, min(slow, reach), "zoom on the slowest mode", _W + 10))
    # As wide as the panel allows (viewBox keeps the proportions): no scrollbar in a narrow window.
    return (f'<svg class="pole-zero-map" width="100%" '
            f'viewBox="0 0 {2 * _W + 10} {_H}" '
            f'xmlns="http://www.w3.org/2000/svg" font-family="sans-serif">{body}</svg>')


def modes_markdown(p: NomotoParams, autopilot: ap.Autopilot = ap.P) -> str:
    """Table of the closed-loop modes (ζ, ωn) and the stability margin, for ``autopilot``."""
    m = closed_loop_map(p, autopilot)
    lines = ["| mode | pole (1/s) | ζ | ωn (rad/s) |", "|---|---|---|---|"]
    kinds = pole_kinds([mode.pole for mode in m.modes] + list(m.poles))[:len(m.modes)]
    for i, (mode, stability) in enumerate(reversed(list(zip(m.modes, kinds))), 1):
        kind = "oscillatory pair" if mode.oscillatory else "real"
        pole = format_poles([mode.pole, mode.pole.conjugate()] if mode.oscillatory else [mode.pole])
        flag = {"unstable": " **unstable**", "marginal": " **marginal** (on the imaginary axis)"}.get(stability, "")
        lines.append(f"| {i}: {kind}{flag} | {pole} | {mode.zeta:.3g} | {mode.omega_n:.3g} |")
    k_crit = critical_gain(p, autopilot=autopilot)
    overall = stability_word(m.poles)
    if overall == "marginal":
        limit = ("**marginally stable**: a pole on the imaginary axis"
                 + (" (k_i = 0 leaves the integrator's pole at 0: raise k_i, or choose PD)"
                    if autopilot.has_integral and autopilot.k_i == 0 else ""))
    elif k_crit is None and autopilot.kind != "p" and overall == "unstable":
        limit = f"**unstable** with these {autopilot.kind.upper()} gains: lower k_i or raise k_d"
    elif k_crit is None:
        limit = "stays stable for every larger k_p" if autopilot.kind != "p" else "stays stable for every k_p"
    else:
        limit = (f"stability limit **k_p = {k_crit:.3g}** (now {p.k_p:.3g}, "
                  f"{'beyond it' if p.k_p >= k_crit else f'margin ×{k_crit / p.k_p:.2g}' if p.k_p > 0 else 'open loop'})")
    zeros = ", ".join(f"{z.real:.3g}" for z in m.zeros) or "none"
    origin = "−1/T3" if autopilot.kind == "p" else "−1/T3, and the controller's"
    return ("\n".join(lines) + f"\n\n**{autopilot.describe(p.k_p)}** · zeros of ψ/ψset: {zeros} 1/s "
            f"({origin}) · {limit}")


def controller_equation(p: NomotoParams, autopilot: ap.Autopilot) -> str:
    """The autopilot's law with the current numbers (Eq. 5 for P; :mod:`workbench.ship.autopilot`)."""
    g = p.loop_gain
    if autopilot.kind == "p":
        return f"δc = sign(K)·k_p·(ψset − ψmeas) = {g:+.4g}·(ψset − ψmeas)"
    s = "+" if p.K >= 0 else "−"
    law = f"δc = {s}({p.k_p:.4g}·(ψset − ψmeas) − {autopilot.k_d:.4g}·ψ̇f)"
    if autopilot.has_integral:
        law += f" + I,  I' = {s}{autopilot.k_i:.4g}·(ψset − ψmeas) + anti-windup"
    return law + f",  ψ̇f = s/({autopilot.T_f:.4g}·s + 1)·ψmeas"


def equations_markdown(p: NomotoParams, autopilot: ap.Autopilot = ap.P) -> str:
    """The model in the page, with the current numbers (article Eq. 1, 3, 5, corrected)."""
    return (f"**The model** (Nomoto, second order; steering gear; {autopilot.kind.upper()} autopilot)  \n"
            f"T1·T2·r'' + (T1+T2)·r' + r = K·(δ + T3·δ'),  r = ψ'  \n"
            f"= {p.T1 * p.T2:.4g}·r'' + {p.T1 + p.T2:.4g}·r' + r = {p.K:.4g}·(δ + {p.T3:.4g}·δ')  \n"
            f"T_m·δ' = δc − δ:  {p.T_m:.4g}·δ' = δc − δ  \n"
            f"{controller_equation(p, autopilot)}  \n"
            f"First order: T·r' + r = K·δ with T = T1 + T2 − T3 = {p.T_first_order:.4g} s")


#: Settling band of the step response, as a fraction of the step (the usual ±2 %).
SETTLING_BAND = 0.02


def step_measures(t: np.ndarray, y: np.ndarray, final: float = 1.0) -> tuple[float, float, float]:
    """(overshoot %, time of the peak s, settling time s) of a step response ``y`` to ``final``.

    Overshoot: how far the peak passes ``final``, per cent of it (0 when it never does). Settling
    time: when ``y`` last enters the ±:data:`SETTLING_BAND` band around ``final`` for good,
    interpolated between samples; NaN when the response is still outside at the end.
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    peak = int(np.argmax(y))
    overshoot = max(0.0, 100.0 * (y[peak] - final) / final)
    outside = np.abs(y - final) > SETTLING_BAND * abs(final)
    if outside[-1]:
        return overshoot, float(t[peak]), float("nan")
    if not outside.any():
        return overshoot, float(t[peak]), float(t[0])
    k = int(np.flatnonzero(outside)[-1])  # the last sample outside; k + 1 is inside
    edge = final + np.sign(y[k] - final) * SETTLING_BAND * abs(final)
    settle = t[k] + (edge - y[k]) / (y[k + 1] - y[k]) * (t[k + 1] - t[k])
    return overshoot, float(t[peak]), float(settle)


def step_text(t: np.ndarray, psi: np.ndarray) -> str:
    """The heading-step lesson's two numbers, read off the closed-loop 1° step."""
    overshoot, t_peak, settle = step_measures(t, psi)
    settled = (f"settling time (±{100 * SETTLING_BAND:g} %) **{settle:.3g} s**" if np.isfinite(settle)
               else f"**does not settle** within ±{100 * SETTLING_BAND:g} % in {t[-1]:.3g} s")
    peak = f"overshoot **{overshoot:.3g} %** (peak at {t_peak:.3g} s)" if overshoot > 0 else "no overshoot"
    return f"**Set-point step:** {peak}; {settled}"


STEP_SPEC = ChartSpec("Closed loop: heading after a 1° set-point step (deg); grey: before the last change", "deg",
                      (Series("now", "now", TRUE), Series("ghost", "before last change", GHOST, (5, 3))),
                      x_label="t (s)")
OPEN_STEP_SPEC = ChartSpec(f"Open loop: yaw rate after a {RUDDER_STEP_DEG:g}° rudder step (deg/s)", "deg/s",
                           (Series("second", "2nd order (T1, T2, T3)", TRUE),
                            Series("first", "1st order, T = T1+T2−T3", PREDICTED, (6, 4))), x_label="t (s)")
BODE_MAG_SPEC = ChartSpec("Bode: |r/δ| (dB of (rad/s)/rad)", "dB",
                          (Series("second", "2nd order", TRUE), Series("first", "1st order", PREDICTED, (6, 4))),
                          x_label="ω (rad/s)", log_x=True)
BODE_PHASE_SPEC = ChartSpec("Bode: phase of r/δ (deg)", "deg",
                            (Series("second", "2nd order", TRUE), Series("first", "1st order", PREDICTED, (6, 4))),
                            x_label="ω (rad/s)", log_x=True)


class LoopView:
    """Pole–zero map, modes, step response with ghost and equations (the Loop tab)."""

    def __init__(self, gui: viser.GuiApi, container):
        with container:
            self.map = gui.add_html("")
            self.modes = gui.add_markdown("")
        self.step = Chart(gui, container, STEP_SPEC, 1.0, height=190)
        self.snapshots = Snapshots(gui, container, "step response")
        with container:
            self.step_text = gui.add_markdown("")
            self.locus = gui.add_html("")
            self.locus_text = gui.add_markdown("")
            self.kd_locus = gui.add_html("", visible=False)
            self.kd_locus_text = gui.add_markdown("", visible=False)
            self.bode = gui.add_html("")
            self.margins_text = gui.add_markdown("")
            self.equations = gui.add_markdown("")
        self.margins = None  # the margins shown (workbench.experiments.margins.Margins)
        self._step = None  # (t, ψ shown, label) of the step response shown
        self._shown: NomotoParams | None = None
        self._autopilot: ap.Autopilot | None = None
        self._ghost = None
        self._duration = None
        self._vessel = None

    def update(self, p: NomotoParams, vessel: Vessel, autopilot: ap.Autopilot = ap.P) -> None:
        if p == self._shown and autopilot == self._autopilot:
            return
        m = closed_loop_map(p, autopilot)
        self.map.content = pole_zero_svg(m.poles, m.zeros)
        self.modes.content = modes_markdown(p, autopilot)
        self.equations.content = equations_markdown(p, autopilot)
        locus = root_locus(p, autopilot)
        self.locus.content = locus_svg(locus)
        self.locus_text.content = locus_caption(p, locus)
        self.kd_locus.visible = self.kd_locus_text.visible = autopilot.has_derivative
        if autopilot.has_derivative:
            kd = derivative_locus(p, autopilot)
            self.kd_locus.content = locus_svg(kd)
            self.kd_locus_text.content = locus_caption(p, kd)
        self.bode.content, self.margins_text.content, self.margins = loop_bode(p, autopilot)
        if vessel != self._vessel or self._duration is None:
            stable = m.poles[m.poles.real < 0]
            self._duration = 6.0 / max(float(np.abs(stable.real).min()), 1e-3) if stable.size else 100.0
            self._vessel, self._ghost = vessel, None
        t, psi = closed_loop_step(p, self._duration, autopilot=autopilot)
        self.step_text.content = step_text(t, psi)
        psi = np.clip(psi, -5.0, 5.0)  # an unstable loop diverges: keep the axis readable
        self._step = (t, psi, gains_label(vessel.key, p.k_p, autopilot))
        self._draw_step()
        self._ghost = psi
        self._shown, self._autopilot = p, autopilot

    def _draw_step(self) -> None:
        t, psi, _ = self._step
        kept = self.snapshots.kept
        self.step.spec = ChartSpec(STEP_SPEC.title, STEP_SPEC.unit, STEP_SPEC.series + tuple(
            Series(f"kept{i}", f"kept: {k.label}", COLOURS[i], DASH) for i, k in enumerate(kept)),
            x_label=STEP_SPEC.x_label)
        data = {"now": psi, "ghost": self._ghost if self._ghost is not None else psi,
                **{f"kept{i}": k.on(t) for i, k in enumerate(kept)}}
        self.step.window_s = self._duration
        self.step.x_range = (0.0, self._duration)
        self.step.keys = ()  # rebuild: the range changes with the vessel
        self.step.show(t, data)

    def refresh(self) -> None:
        """Carry out a keep or clear asked for since the last push (loop thread)."""
        if self.snapshots.pending is None or self._step is None:
            return
        t, psi, label = self._step
        if self.snapshots.apply(Snapshot(label, t.copy(), psi.copy())):
            self._draw_step()


class ShipModelView:
    """Open-loop step and Bode plots of r/δ, second order vs first order (the Ship tab)."""

    def __init__(self, gui: viser.GuiApi, container):
        with container:
            self.note = gui.add_markdown("")
        self.step = Chart(gui, container, OPEN_STEP_SPEC, 1.0, height=180)
        self.magnitude = Chart(gui, container, BODE_MAG_SPEC, 1.0, height=170)
        self.phase = Chart(gui, container, BODE_PHASE_SPEC, 1.0, height=170)
        self._shown = None

    def update(self, p: NomotoParams) -> None:
        key = (p.K, p.T1, p.T2, p.T3)
        if key == self._shown:
            return
        self._shown = key
        if not p.T_first_order > 0:
            self.note.content = (f"**No first-order approximation:** T = T1 + T2 − T3 = {p.T_first_order:.4g} s "
                                 f"is not positive.")
            return
        step = open_loop_step(p)
        deg = np.deg2rad(RUDDER_STEP_DEG)
        self.step.x_range = (0.0, float(step.t[-1]))
        self.step.keys = ()
        self.step.show(step.t, {"second": step.r_second * deg, "first": step.r_first * deg}, scale=180.0 / np.pi)
        bode = open_loop_bode(p)
        for chart, (second, first) in ((self.magnitude, (bode.mag_db_second, bode.mag_db_first)),
                                       (self.phase, (bode.phase_deg_second, bode.phase_deg_first))):
            chart.keys = ()
            chart.show(bode.omega, {"second": second, "first": first})
        self.note.content = (f"Yaw rate settles at K·δ = {p.K * RUDDER_STEP_DEG:.3g} °/s for a "
                             f"{RUDDER_STEP_DEG:g}° rudder; the first-order model (T = {p.T_first_order:.4g} s) "
                             f"matches below ω ≈ 1/T1 = {1 / p.T1:.3g} rad/s and misses the fast pole–zero pair "
                             f"(1/T2 = {1 / p.T2:.3g}, 1/T3 = {1 / p.T3:.3g} rad/s).")
