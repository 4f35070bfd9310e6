"""Bode plot of the open heading loop with its gain and phase margins (the Loop tab).

The loop the simulator runs, opened at the compass (controller × steering
gear × plant, :func:`workbench.experiments.margins.loop_polynomials`):
|L(jω)| in dB over ∠L(jω) in degrees on one log-ω axis, the 0 dB and −180°
lines, and the margins drawn where they are read: the gain margin as a bar
from |L| up to 0 dB at the phase crossover ω180, the phase margin as a bar
from −180° up to the phase at the gain crossover ωc
(:func:`workbench.experiments.margins.margins`). Drawn as SVG (like the
pole–zero map), so the marks and their labels sit on the curves.
"""

from __future__ import annotations

import math

import numpy as np

from workbench.experiments.margins import Margins, bode_band, loop_response, margins, unwrapped_phase_deg
from workbench.ship import autopilot as ap
from workbench.ship.vessels import NomotoParams

SVG_W, SVG_H = 550, 300  # px
SVG_LEFT, SVG_RIGHT = 48, 16
MAG_PANEL = (22, 138)    # top, bottom of the magnitude panel, px
PHASE_PANEL = (160, 276)
MARGIN_COLOUR = "#dc2626"


def _fmt(x: float, unit: str) -> str:
    return "∞" if math.isinf(x) else f"{x:.3g}{unit}"


def margins_markdown(m: Margins) -> str:
    """The margins in words, with where they are read."""
    if math.isinf(m.gain_margin_db):
        gm = "gain margin **∞** (the phase never reaches −180°)"
    else:
        gm = (f"gain margin **{m.gain_margin_db:.3g} dB** at ω180 = {m.phase_crossover:.3g} rad/s "
              f"(every gain ×{m.gain_margin:.3g} to the limit)")
    if math.isinf(m.phase_margin_deg):
        pm = "phase margin **∞** (|L| never crosses 0 dB)"
    else:
        pm = f"phase margin **{m.phase_margin_deg:.3g}°** at ωc = {m.gain_crossover:.3g} rad/s"
    warn = (" · a negative margin: the closed loop is unstable"
            if (m.gain_margin_db < 0 or m.phase_margin_deg < 0) else "")
    return f"**Open loop L = controller × gear × ship** (cut at the compass): {gm}; {pm}{warn}."


def axis_range(values, must=()) -> tuple[float, float]:
    """(lo, hi) of an axis showing every finite value and each of ``must``, padded 6 %."""
    finite = np.asarray(values, dtype=float).ravel()
    finite = finite[np.isfinite(finite)]
    lo = min((float(finite.min()), *must)) if finite.size else -1.0
    hi = max((float(finite.max()), *must)) if finite.size else 1.0
    pad = 0.06 * max(hi - lo, 1.0)
    return lo - pad, hi + pad


def log_x(lw0: float, lw1: float):
    """Pixel x of ω on a Bode SVG's log axis from 10^lw0 to 10^lw1."""
    return lambda w: SVG_LEFT + (math.log10(w) - lw0) / (lw1 - lw0) * (SVG_W - SVG_LEFT - SVG_RIGHT)


def panel_y(v, panel, lo, hi):
    """Pixel y of value ``v`` in ``panel`` (top, bottom px) spanning ``lo`` … ``hi``."""
    return panel[1] - (v - lo) / (hi - lo) * (panel[1] - panel[0])


def bode_frame(x, lw0: float, lw1: float, magnitude: tuple, phase: tuple) -> list[str]:
    """The SVG of a Bode plot's frame: both panels (``(lo, hi, label)`` each) with their ranges, the
    decade grid and the ω label; the curves go on top of it."""
    out = []
    for panel, (lo, hi, label) in ((MAG_PANEL, magnitude), (PHASE_PANEL, phase)):
        out.append(f'<rect x="{SVG_LEFT}" y="{panel[0]}" width="{SVG_W - SVG_LEFT - SVG_RIGHT}" height="{panel[1] - panel[0]}" '
                   f'fill="none" stroke="#bbb"/>')
        out.append(f'<text x="{SVG_LEFT + 4}" y="{panel[0] + 11}" font-size="10">{label}</text>')
        out.append(f'<text x="{SVG_LEFT - 3}" y="{panel[0] + 10}" font-size="10" text-anchor="end">{hi:.0f}</text>')
        out.append(f'<text x="{SVG_LEFT - 3}" y="{panel[1]}" font-size="10" text-anchor="end">{lo:.0f}</text>')
    for decade in range(math.ceil(lw0), math.floor(lw1) + 1):
        xd = x(10.0 ** decade)
        out.append(f'<line x1="{xd:.1f}" y1="{MAG_PANEL[0]}" x2="{xd:.1f}" y2="{PHASE_PANEL[1]}" stroke="#eee"/>')
        out.append(f'<text x="{xd:.1f}" y="{PHASE_PANEL[1] + 12}" font-size="10" text-anchor="middle">'
                   f'{10.0 ** decade:g}</text>')
    out.append(f'<text x="{SVG_W - SVG_RIGHT}" y="{SVG_H - 2}" font-size="10" text-anchor="end">ω (rad/s)</text>')
    return out


def bode_svg(omega: np.ndarray, mag_db: np.ndarray, phase_deg: np.ndarray, m: Margins) -> str:
    """Magnitude over phase, log ω, with the margins marked (data-* attributes carry them exactly)."""
    mag_db = np.clip(mag_db, -120.0, 120.0)
    lw0, lw1 = math.log10(omega[0]), math.log10(omega[-1])
    m_lo, m_hi = axis_range(mag_db, (0.0,))
    p_lo, p_hi = axis_range(phase_deg, (-180.0,))

    x = log_x(lw0, lw1)
    ym = lambda v: panel_y(v, MAG_PANEL, m_lo, m_hi)  # noqa: E731
    yp = lambda v: panel_y(v, PHASE_PANEL, p_lo, p_hi)  # noqa: E731
    out = bode_frame(x, lw0, lw1, (m_lo, m_hi, "|L| (dB)"), (p_lo, p_hi, "∠L (°)"))
    out.append(f'<line class="zero-db" x1="{SVG_LEFT}" y1="{ym(0):.1f}" x2="{SVG_W - SVG_RIGHT}" y2="{ym(0):.1f}" '
               f'stroke="#888" stroke-dasharray="4 3"/>')
    out.append(f'<line class="minus-180" x1="{SVG_LEFT}" y1="{yp(-180):.1f}" x2="{SVG_W - SVG_RIGHT}" y2="{yp(-180):.1f}" '
               f'stroke="#888" stroke-dasharray="4 3"/>')
    for values, yy, cls in ((mag_db, ym, "bode-magnitude"), (phase_deg, yp, "bode-phase")):
        points = " ".join(f"{x(w):.1f},{yy(v):.1f}" for w, v in zip(omega, values))
        out.append(f'<polyline class="{cls}" points="{points}" fill="none" stroke="#1f2937" stroke-width="1.6"/>')
    if math.isfinite(m.phase_crossover):
        xc, top = x(m.phase_crossover), -m.gain_margin_db  # |L(jω180)| in dB
        out.append(f'<line x1="{xc:.1f}" y1="{MAG_PANEL[0]}" x2="{xc:.1f}" y2="{PHASE_PANEL[1]}" stroke="{MARGIN_COLOUR}" '
                   f'stroke-dasharray="2 3"/>')
        out.append(f'<line class="gain-margin" x1="{xc:.1f}" y1="{ym(np.clip(top, m_lo, m_hi)):.1f}" x2="{xc:.1f}" '
                   f'y2="{ym(0):.1f}" stroke="{MARGIN_COLOUR}" stroke-width="3"/>')
        out.append(f'<text x="{xc + 4:.1f}" y="{ym(0) + (12 if top < 0 else -4):.1f}" font-size="11" '
                   f'fill="{MARGIN_COLOUR}">GM {m.gain_margin_db:.3g} dB at ω180 {m.phase_crossover:.3g}</text>')
    if math.isfinite(m.gain_crossover):
        xc = x(m.gain_crossover)
        out.append(f'<line x1="{xc:.1f}" y1="{MAG_PANEL[0]}" x2="{xc:.1f}" y2="{PHASE_PANEL[1]}" stroke="#2563eb" '
                   f'stroke-dasharray="2 3"/>')
        out.append(f'<line class="phase-margin" x1="{xc:.1f}" y1="{yp(-180):.1f}" x2="{xc:.1f}" '
                   f'y2="{yp(-180 + m.phase_margin_deg):.1f}" stroke="#2563eb" stroke-width="3"/>')
        out.append(f'<text x="{xc + 4:.1f}" y="{yp(-180) - 4:.1f}" font-size="11" fill="#2563eb">'
                   f'PM {m.phase_margin_deg:.3g}° at ωc {m.gain_crossover:.3g}</text>')
    data = (f'data-gm-db="{m.gain_margin_db!r}" data-w180="{m.phase_crossover!r}" '
            f'data-pm-deg="{m.phase_margin_deg!r}" data-wc="{m.gain_crossover!r}"')
    return (f'<svg class="loop-bode" {data} width="100%" viewBox="0 0 {SVG_W} {SVG_H}" '
            f'xmlns="http://www.w3.org/2000/svg" font-family="sans-serif">{"".join(out)}</svg>')


def loop_bode(p: NomotoParams, autopilot: ap.Autopilot = ap.P) -> tuple[str, str, Margins]:
    """(SVG, Markdown, margins) of the open loop the simulator runs with ``p`` and ``autopilot``."""
    m = margins(p, autopilot)
    omega = bode_band(p, autopilot, m=m)
    gain = np.abs(loop_response(p, omega, autopilot))
    if not np.any(gain > 0):  # every controller gain 0: the ship steers open loop, there is no L to draw
        return no_loop_svg(), NO_LOOP_TEXT, m
    with np.errstate(divide="ignore"):  # a zero of L on the band is −∞ dB, left off the curve
        mag = 20.0 * np.log10(gain)
    return bode_svg(omega, mag, unwrapped_phase_deg(p, omega, autopilot), m), margins_markdown(m), m


#: What the Loop tab says when the controller's gains are all 0.
NO_LOOP_TEXT = ("**Open loop L = controller × gear × ship:** the autopilot's gains are all 0, so nothing closes "
                "the loop (L = 0): no margins to read. The ship steers on its rudder programme alone.")


def no_loop_svg() -> str:
    """The Bode plot's frame with a note in place of curves."""
    return (f'<svg class="loop-bode" data-gm-db="inf" data-pm-deg="inf" width="100%" '
            f'viewBox="0 0 {SVG_W} {SVG_H}" xmlns="http://www.w3.org/2000/svg" font-family="sans-serif">'
            f'<rect x="{SVG_LEFT}" y="{MAG_PANEL[0]}" width="{SVG_W - SVG_LEFT - SVG_RIGHT}" '
            f'height="{PHASE_PANEL[1] - MAG_PANEL[0]}" fill="none" stroke="#bbb"/>'
            f'<text class="no-loop" x="{SVG_W / 2:.0f}" y="{SVG_H / 2:.0f}" font-size="13" text-anchor="middle">'
            f'the autopilot\'s gains are 0: no loop to plot (L = 0)</text></svg>')
