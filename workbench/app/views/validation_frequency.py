"""The Validation tab's frequency view: the identified r/δ Bode curve and poles with their 95 % band, beside the true ones.

Drawn as SVG like the Loop tab's Bode plot (:mod:`workbench.app.views.loop_bode`): |G| in dB over
∠G in degrees on one log-ω axis, the band as a shaded area, the true ship's curve dashed (only
when the data were simulated); then the s-plane with the identified poles (×) and zero (○), each
with its 95 % spread as bars, and the true ones in their own colour. The numbers come from
:func:`workbench.identification.quality.frequency.frequency_evidence`; the SVGs carry them in
``data-*`` attributes (JSON) so what is drawn can be checked exactly.
"""

from __future__ import annotations

import json
import math

import numpy as np
import viser

from workbench.app.views.loop_bode import MAG_PANEL, PHASE_PANEL, SVG_W, SVG_H, axis_range, bode_frame, log_x, panel_y
from workbench.app.state.results import frequency_pair
from workbench.identification.quality import frequency as fq

IDENTIFIED, TRUE_COLOUR, BAND_FILL = "#1f2937", "#16a34a", "#93c5fd"


def _json(values) -> str:
    return json.dumps([float(v) for v in np.asarray(values, dtype=float)])


def _db(x) -> np.ndarray:
    return np.clip(20.0 * np.log10(np.maximum(np.asarray(x, dtype=float), 1e-300)), -200.0, 200.0)


def bode_svg(ev: fq.FrequencyEvidence, truth: fq.FrequencyEvidence | None = None) -> str:
    """Identified |G| (dB) and ∠G (°) with the 95 % band, and the true curves when given."""
    w = ev.omega
    lw0, lw1 = math.log10(w[0]), math.log10(w[-1])
    mags = [_db(ev.magnitude)] + ([_db(b) for b in ev.magnitude_band] if ev.magnitude_band else [])
    phases = [ev.phase_deg] + (list(ev.phase_band) if ev.phase_band else [])
    if truth is not None:
        mags.append(_db(truth.magnitude))
        phases.append(truth.phase_deg)
    m_lo, m_hi = axis_range(np.concatenate([np.ravel(a) for a in mags]))
    p_lo, p_hi = axis_range(np.concatenate([np.ravel(a) for a in phases]))

    x = log_x(lw0, lw1)

    def line(values, panel, lo, hi):
        return " ".join(f"{x(a):.1f},{panel_y(b, panel, lo, hi):.1f}" for a, b in zip(w, values))

    out = bode_frame(x, lw0, lw1, (m_lo, m_hi, "|r/δ| (dB)"), (p_lo, p_hi, "∠r/δ (°)"))
    for band, panel, (lo, hi), conv, cls in ((ev.magnitude_band, MAG_PANEL, (m_lo, m_hi), _db, "band-magnitude"),
                                             (ev.phase_band, PHASE_PANEL, (p_lo, p_hi), np.asarray, "band-phase")):
        if band is None:
            continue
        upper = line(conv(band[1]), panel, lo, hi).split()
        lower = line(conv(band[0]), panel, lo, hi).split()[::-1]
        out.append(f'<polygon class="{cls}" points="{" ".join(upper + lower)}" fill="{BAND_FILL}" '
                   f'fill-opacity="0.55" stroke="none"/>')
    curves = [(ev, IDENTIFIED, "", "identified")] + ([(truth, TRUE_COLOUR, ' stroke-dasharray="6 4"', "true")]
                                                      if truth is not None else [])
    for e, colour, dash, name in curves:
        out.append(f'<polyline class="{name}-magnitude" points="{line(_db(e.magnitude), MAG_PANEL, m_lo, m_hi)}" '
                   f'fill="none" stroke="{colour}" stroke-width="1.6"{dash}/>')
        out.append(f'<polyline class="{name}-phase" points="{line(e.phase_deg, PHASE_PANEL, p_lo, p_hi)}" '
                   f'fill="none" stroke="{colour}" stroke-width="1.6"{dash}/>')
    data = [f'data-omega=\'{_json(w)}\'', f'data-magnitude=\'{_json(ev.magnitude)}\'',
            f'data-phase=\'{_json(ev.phase_deg)}\'']
    if ev.magnitude_band is not None:
        data += [f'data-magnitude-lo=\'{_json(ev.magnitude_band[0])}\'',
                 f'data-magnitude-hi=\'{_json(ev.magnitude_band[1])}\'']
    if truth is not None:
        data.append(f'data-true-magnitude=\'{_json(truth.magnitude)}\'')
    return (f'<svg class="identified-bode" {" ".join(data)} width="100%" '
            f'viewBox="0 0 {SVG_W} {SVG_H}" xmlns="http://www.w3.org/2000/svg" font-family="sans-serif">'
            f'{"".join(out)}</svg>')


def _complex_json(z) -> str:
    return json.dumps([[float(v.real), float(v.imag)] for v in np.asarray(z, dtype=complex).ravel()])


def pole_zero_svg(ev: fq.FrequencyEvidence, truth: fq.FrequencyEvidence | None = None) -> str:
    """The s-plane: identified poles × and zeros ○ with their 95 % spread bars, the true ones in green."""
    w, h, pad = 550, 220, 28
    points = [ev.poles, ev.zeros] + [s for s in (ev.pole_spread or ()) + (ev.zero_spread or ())]
    if truth is not None:
        points += [truth.poles, truth.zeros]
    z = np.concatenate([np.asarray(p, dtype=complex).ravel() for p in points])
    z = z[np.isfinite(z)]
    re_lo, re_hi = axis_range(np.append(z.real, 0.0))
    half = max(float(np.max(np.abs(z.imag))) if z.size else 0.0, 0.05 * (re_hi - re_lo))

    def x(v):
        return pad + (v - re_lo) / (re_hi - re_lo) * (w - 2 * pad)

    def y(v):
        return h / 2 - v / half * (h / 2 - pad)

    out = [f'<line x1="{pad}" y1="{h / 2}" x2="{w - pad}" y2="{h / 2}" stroke="#bbb"/>',
           f'<line x1="{x(0):.1f}" y1="{pad}" x2="{x(0):.1f}" y2="{h - pad}" stroke="#bbb"/>',
           f'<text x="{w - pad}" y="{h / 2 - 4}" font-size="10" text-anchor="end">Re (1/s)</text>',
           f'<text x="{pad}" y="{pad - 10}" font-size="10">× poles, ○ zeros: identified (black) with their 95 % '
           f'spread (bars); true ship (green)</text>',
           f'<text x="{pad}" y="{h - 4}" font-size="10">{re_lo:.3g}</text>',
           f'<text x="{w - pad}" y="{h - 4}" font-size="10" text-anchor="end">{re_hi:.3g}</text>']
    for spread, cls in ((ev.pole_spread, "pole-spread"), (ev.zero_spread, "zero-spread")):
        if spread is None:
            continue
        for lo, hi in zip(*spread):
            mid = 0.5 * (lo.imag + hi.imag)
            out.append(f'<line class="{cls}" x1="{x(lo.real):.1f}" y1="{y(mid):.1f}" x2="{x(hi.real):.1f}" '
                       f'y2="{y(mid):.1f}" stroke="{BAND_FILL}" stroke-width="6"/>')
    for e, colour, name in [(ev, IDENTIFIED, "identified")] + ([(truth, TRUE_COLOUR, "true")] if truth else []):
        for p in e.poles:
            cx, cy = x(p.real), y(p.imag)
            out.append(f'<path class="{name}-pole" d="M{cx - 5:.1f},{cy - 5:.1f}L{cx + 5:.1f},{cy + 5:.1f}'
                       f'M{cx - 5:.1f},{cy + 5:.1f}L{cx + 5:.1f},{cy - 5:.1f}" stroke="{colour}" stroke-width="2"/>')
        for q in e.zeros:
            out.append(f'<circle class="{name}-zero" cx="{x(q.real):.1f}" cy="{y(q.imag):.1f}" r="5" fill="none" '
                       f'stroke="{colour}" stroke-width="2"/>')
    data = [f'data-poles=\'{_complex_json(ev.poles)}\'', f'data-zeros=\'{_complex_json(ev.zeros)}\'']
    if ev.pole_spread is not None:
        data += [f'data-pole-lo=\'{_complex_json(ev.pole_spread[0])}\'',
                 f'data-pole-hi=\'{_complex_json(ev.pole_spread[1])}\'']
    if truth is not None:
        data.append(f'data-true-poles=\'{_complex_json(truth.poles)}\'')
    return (f'<svg class="identified-pole-zero" {" ".join(data)} width="100%" '
            f'viewBox="0 0 {w} {h}" xmlns="http://www.w3.org/2000/svg" font-family="sans-serif">'
            f'{"".join(out)}</svg>')


def _roots_text(z) -> str:
    return ", ".join(f"{v.real:.3g}" + (f"{v.imag:+.3g}j" if abs(v.imag) > 1e-12 else "") for v in z) or "none"


def frequency_caption(ev: fq.FrequencyEvidence, truth: fq.FrequencyEvidence | None) -> str:
    """What the two plots show, in words, with the poles and zeros as numbers."""
    if ev.magnitude_band is None:
        band = ev.source
    elif ev.source == "covariance":
        band = ("shaded: 95 % band, delta method with the result's covariance of K, T1, T2, T3 "
                f"(pole spread from {ev.draws} draws)")
    else:
        band = (f"shaded: 95 % band, delta method with σ from the result's {ev.source}, taken as independent "
                f"(the method gives no covariance; pole spread from {ev.draws} draws)")
    text = (f"**Identified r/δ = K(1 + T3·s)/((1 + T1·s)(1 + T2·s))**, {band}"
            + ("; dashed green: the true ship the data were simulated with" if truth is not None else "")
            + f".  \nIdentified poles {_roots_text(ev.poles)} 1/s, zeros {_roots_text(ev.zeros)}")
    if ev.pole_spread is not None:
        text += " (95 % of poles: " + "; ".join(f"{lo.real:.3g} … {hi.real:.3g}" for lo, hi in zip(*ev.pole_spread)) + ")"
    if truth is not None:
        text += f"; true poles {_roots_text(truth.poles)}, zeros {_roots_text(truth.zeros)}"
    return text + "."


class FrequencyView:
    """The Bode and pole–zero views of the last result, below its table."""

    def __init__(self, gui: viser.GuiApi, container):
        with container:
            self.caption = gui.add_markdown("")
            self.bode = gui.add_html("")
            self.pole_zero = gui.add_html("")
        self.shown: tuple | None = None  # (evidence, truth) drawn last

    def show(self, result, nominal) -> None:
        """Draw ``result``'s frequency evidence, with ``nominal`` (NomotoParams or None) as the truth."""
        self.show_pair(frequency_pair(result, nominal))

    def show_pending(self) -> None:
        """Say the views are on their way (their evidence is computed after the table and overlay)."""
        self.caption.content = "**Bode and pole–zero:** computing the band…"
        self.bode.content = self.pole_zero.content = ""
        self.shown = None

    def show_pair(self, pair) -> None:
        """Draw a :func:`~workbench.app.state.results.frequency_pair` (None: a parameter is not finite)."""
        if pair is None:
            self.caption.content = "**Bode and pole–zero:** not drawn, the model has a parameter that is not finite."
            self.bode.content = self.pole_zero.content = ""
            self.shown = None
            return
        ev, truth = pair
        self.caption.content = frequency_caption(ev, truth)
        self.bode.content = bode_svg(ev, truth)
        self.pole_zero.content = pole_zero_svg(ev, truth)
        self.shown = (ev, truth)
