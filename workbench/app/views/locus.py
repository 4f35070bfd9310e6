"""Root loci over k_p and k_d in the Loop tab: where the closed-loop poles go as a gain rises.

The closed loop of plant, steering gear and autopilot (article Eq. 1, 3, 5;
PD / PID of :mod:`workbench.ship.autopilot`, k_d, k_i, T_f held) is solved
for k_p from 0 to twice the critical gain (or three times the current one
when the loop has none), and the poles are drawn as a trace of dots over
the s-plane's slow region, where the modes that lose damping live. The
poles at the current k_p are marked ✕, those at the critical gain, where
the slowest pair reaches the imaginary axis, with red diamonds
(:func:`workbench.experiments.responses.critical_gain`).

For PD and PID a second locus runs over k_d (k_p, k_i, T_f held) from 0
past the largest k_d at which a pole crosses the imaginary axis
(:func:`workbench.experiments.margins.derivative_limits`), on a geometric
grid since that limit is often hundreds of times the tuned k_d.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from workbench.experiments.margins import derivative_limits
from workbench.experiments.responses import critical_gain
from workbench.ship import autopilot as ap
from workbench.ship.vessels import NomotoParams

_W, _H = 550, 230  # px
GAINS = 60  # points along the locus


@dataclass(frozen=True)
class RootLocus:
    """Closed-loop poles (len(gains) × n) over ``gains``; at the critical and the current gain.

    ``gain``: which gain the locus runs over; ``crossings``: every gain of the range at which a
    pole crosses the imaginary axis (``crit_poles`` are the poles at all of them; ``k_crit`` is
    the one that bounds the current gain's stable interval, or the nearest when it is unstable).
    """

    gains: np.ndarray
    poles: np.ndarray
    k_crit: float | None
    crit_poles: np.ndarray
    now_poles: np.ndarray
    gain: str = "k_p"
    crossings: tuple = ()
    now: float = 0.0


def root_locus(p: NomotoParams, autopilot: ap.Autopilot = ap.P, points: int = GAINS) -> RootLocus:
    """The locus over k_p ∈ [0, 2·k_crit] (or [0, 3·k_p] without a critical gain)."""
    k_crit = critical_gain(p, autopilot=autopilot)
    top = 2.0 * k_crit if k_crit else 3.0 * max(p.k_p, 1e-3)
    gains = np.linspace(0.0, top, points)
    poles = np.array([np.sort_complex(ap.closed_loop_poles(p.with_(k_p=float(k)), autopilot)) for k in gains])
    crit = (np.sort_complex(ap.closed_loop_poles(p.with_(k_p=k_crit), autopilot)) if k_crit
            else np.zeros(0, dtype=complex))
    return RootLocus(gains, poles, k_crit, crit, np.sort_complex(ap.closed_loop_poles(p, autopilot)),
                     crossings=(k_crit,) if k_crit else (), now=p.k_p)


def derivative_locus(p: NomotoParams, autopilot: ap.Autopilot, points: int = GAINS) -> RootLocus:
    """The locus over k_d ∈ {0} ∪ [10⁻⁴·top, top], geometric, top = 2 × the largest crossing
    (or 10 × the current k_d without one); k_p, k_i and T_f held."""
    limits = derivative_limits(p, autopilot)
    crossings = tuple(k for k, _ in limits.crossings)
    top = 2.0 * max(crossings + (autopilot.k_d, 1e-3)) if crossings else 10.0 * max(autopilot.k_d, 0.1)
    gains = np.concatenate([[0.0], np.geomspace(1e-4 * top, top, points - 1)])
    with_kd = lambda k: replace(autopilot, k_d=float(k))  # noqa: E731
    poles = np.array([np.sort_complex(ap.closed_loop_poles(p, with_kd(k))) for k in gains])
    interval = limits.stable_interval(autopilot.k_d)
    if interval is not None:
        # of a lower and an upper limit, the one nearer the current k_d (by ratio)
        bound = [k for k in interval if k in crossings]
        k_crit = (min(bound, key=lambda k: abs(np.log(k / autopilot.k_d))) if bound and autopilot.k_d > 0
                  else bound[0] if bound else None)
    else:
        k_crit = min(crossings, key=lambda k: abs(k - autopilot.k_d)) if crossings else None
    crit = (np.concatenate([np.sort_complex(ap.closed_loop_poles(p, with_kd(k))) for k in crossings])
            if crossings else np.zeros(0, dtype=complex))
    return RootLocus(gains, poles, k_crit, crit, np.sort_complex(ap.closed_loop_poles(p, autopilot)),
                     gain="k_d", crossings=crossings, now=autopilot.k_d)


def locus_svg(locus: RootLocus) -> str:
    """The locus on the slow region of the s-plane (the right half-plane shaded), as SVG."""
    marks = np.concatenate([locus.now_poles, locus.crit_poles])
    slow = marks[np.argsort(-marks.real)][:4] if marks.size else np.array([1j])
    reach = 1.6 * max(float(np.abs(slow).max()), 1e-6)
    left, right, top = -reach, 0.5 * reach, reach

    def px(z):
        return 40 + (z.real - left) / (right - left) * (_W - 60), 22 + (top - z.imag) / (2 * top) * (_H - 50)

    x0, y0 = px(0j)
    out = [f'<rect x="{x0:.1f}" y="22" width="{_W - 20 - x0:.1f}" height="{_H - 50}" fill="#fde2e2"/>',
           f'<line x1="40" y1="{y0:.1f}" x2="{_W - 20}" y2="{y0:.1f}" stroke="#888"/>',
           f'<line x1="{x0:.1f}" y1="22" x2="{x0:.1f}" y2="{_H - 28}" stroke="#888"/>',
           f'<text x="40" y="14" font-size="11" font-weight="bold">Root locus over {locus.gain} (0 → '
           f'{locus.gains[-1]:.3g}): dots light → dark as {locus.gain} rises; ✕ now; ◆ critical</text>',
           f'<text x="40" y="{_H - 12}" font-size="10">{left:.3g}</text>',
           f'<text x="{x0:.1f}" y="{_H - 12}" font-size="10" text-anchor="middle">0</text>',
           f'<text x="{_W - 20}" y="{_H - 12}" font-size="10" text-anchor="end">Re (1/s)</text>',
           f'<text x="{x0 + 3:.1f}" y="32" font-size="10">Im {top:.2g}</text>']
    inside = lambda z: left <= z.real <= right and abs(z.imag) <= top  # noqa: E731
    for i, row in enumerate(locus.poles):
        shade = int(200 - 170 * i / max(len(locus.poles) - 1, 1))
        for z in row:
            if inside(z):
                x, y = px(z)
                out.append(f'<circle class="locus" cx="{x:.1f}" cy="{y:.1f}" r="1.8" '
                           f'fill="rgb({shade},{shade},{min(255, shade + 55)})"/>')
    for z in locus.crit_poles:
        if inside(z):
            x, y = px(z)
            out.append(f'<path class="locus-critical" d="M{x:.1f},{y - 6:.1f} L{x + 6:.1f},{y:.1f} L{x:.1f},'
                       f'{y + 6:.1f} L{x - 6:.1f},{y:.1f} Z" fill="#dc2626"/>')
    for z in locus.now_poles:
        if inside(z):
            x, y = px(z)
            out.append(f'<g class="locus-current" stroke="#111" stroke-width="2.5"><line x1="{x - 5:.1f}" '
                       f'y1="{y - 5:.1f}" x2="{x + 5:.1f}" y2="{y + 5:.1f}"/><line x1="{x - 5:.1f}" y1="{y + 5:.1f}" '
                       f'x2="{x + 5:.1f}" y2="{y - 5:.1f}"/></g>')
    crit = "" if locus.k_crit is None else f' data-critical="{locus.k_crit!r}"'
    return (f'<svg class="root-locus" data-gain="{locus.gain}" data-current="{locus.now!r}"{crit} width="100%" viewBox="0 0 {_W} {_H}" '
            f'xmlns="http://www.w3.org/2000/svg" font-family="sans-serif">{"".join(out)}</svg>')


def locus_caption(p: NomotoParams, locus: RootLocus) -> str:
    if locus.gain == "k_d":
        return derivative_caption(locus)
    if locus.k_crit is None:
        return f"k_p = {p.k_p:.3g} now; the loop stays stable up to k_p = {locus.gains[-1]:.3g}."
    return (f"k_p = {p.k_p:.3g} now (✕); at the critical **k_p = {locus.k_crit:.3g}** (◆) the slowest pair "
            f"reaches the imaginary axis at ±{abs(locus.crit_poles[np.argmax(locus.crit_poles.real)].imag):.3g} rad/s.")


def derivative_caption(locus: RootLocus) -> str:
    """What the k_d locus says: the current k_d and the limit of its stable interval."""
    now = f"k_d = {locus.now:.3g} s now (✕)"
    if locus.k_crit is None:
        return f"{now}; no pole crosses the imaginary axis for k_d up to {locus.gains[-1]:.3g} s."
    if locus.k_crit > locus.now:
        side = "the loop is stable up to" if np.all(locus.now_poles.real < 0) else "the loop is unstable until"
    else:
        side = "the loop needs at least" if np.all(locus.now_poles.real < 0) else "the loop lost stability at"
    others = [k for k in locus.crossings if k != locus.k_crit]
    more = f" (further crossings at k_d = {', '.join(f'{k:.3g}' for k in others)} s)" if others else ""
    return f"{now}; {side} the critical **k_d = {locus.k_crit:.3g} s** (◆){more}."
