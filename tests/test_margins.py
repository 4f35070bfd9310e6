"""The open heading loop's margins and k_d limits against second methods.

* margins: python-control's ``margin`` on the loop built as a series of
  python-control systems (not from :func:`loop_polynomials`), for every
  preset and controller, within 1e-6 relative; for P the gain margin is
  also the factor to the critical k_p of
  :func:`workbench.experiments.responses.critical_gain` (bisection on the
  closed-loop poles, 1e-6);
* the poles of 1 + L equal :func:`workbench.ship.autopilot.closed_loop_poles`;
* the k_d crossings: bisection on the largest real part of the core's
  closed-loop poles, 1e-6 relative.
"""

from __future__ import annotations

import dataclasses

import control
import numpy as np
import pytest

from workbench.experiments import margins as mg
from workbench.experiments.responses import critical_gain
from workbench.ship import autopilot as ap
from workbench.ship.model import rudder_to_yaw_rate
from workbench.ship.vessels import PRESETS

CASES = [(name, kind) for name in PRESETS for kind in ("p", "pd", "pid")]


def _series_loop(p, autopilot):
    s = control.tf("s")
    controller = p.k_p + (autopilot.k_d * s / (autopilot.T_f * s + 1) if autopilot.has_derivative else 0)
    if autopilot.has_integral:
        controller = controller + autopilot.k_i / s
    return np.sign(p.K) * controller * (1 / (p.T_m * s + 1)) * rudder_to_yaw_rate(p) * (1 / s)


@pytest.mark.parametrize("name,kind", CASES)
def test_margins_equal_python_controls(name, kind):
    p = PRESETS[name]
    autopilot = ap.suggested(p, kind)
    gm, pm, w180, wc = control.margin(_series_loop(p, autopilot))
    m = mg.margins(p, autopilot)
    assert m.gain_margin == pytest.approx(gm, rel=1e-6)
    assert m.phase_crossover == pytest.approx(w180, rel=1e-6)
    assert m.phase_margin_deg == pytest.approx(pm, rel=1e-6)
    assert m.gain_crossover == pytest.approx(wc, rel=1e-6)
    num, den = mg.loop_polynomials(p, autopilot)
    np.testing.assert_allclose(np.sort_complex(np.roots(np.polyadd(num, den))),
                               np.sort_complex(ap.closed_loop_poles(p, autopilot)), rtol=1e-6, atol=1e-9)
    if kind == "p":
        assert m.gain_margin == pytest.approx(critical_gain(p) / p.k_p, rel=1e-5)


def _bisect(p, autopilot, lo, hi):
    worst = lambda k: ap.closed_loop_poles(p, dataclasses.replace(autopilot, k_d=k)).real.max()  # noqa: E731
    below = worst(lo) < 0
    while hi - lo > 1e-10 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if (worst(mid) < 0) == below else (lo, mid)
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("name", list(PRESETS))
@pytest.mark.parametrize("k_p_factor", [1.0, 1.3])
def test_k_d_crossings_are_where_the_core_poles_cross(name, k_p_factor):
    base = PRESETS[name]
    p = base.with_(k_p=base.k_p if k_p_factor == 1.0 else k_p_factor * critical_gain(base))
    autopilot = ap.suggested(base, "pd")
    limits = mg.derivative_limits(p, autopilot)
    assert limits.crossings, "a PD loop with gear lag and a derivative filter has a k_d limit"
    edges = [0.0, *[k for k, _ in limits.crossings]]
    for (k, _), lo in zip(limits.crossings, edges):
        assert k == pytest.approx(_bisect(p, autopilot, 0.5 * (lo + k) if lo else 0.0, 1.5 * k), rel=1e-6)
    # stability alternates across the crossings, as stable_interval says
    for k_d in (0.5 * edges[1], 1.5 * edges[-1]):
        stable = ap.is_stable(p, dataclasses.replace(autopilot, k_d=k_d))
        assert (limits.stable_interval(k_d) is not None) == stable


def test_a_loop_without_gain_has_no_crossover():
    """k_p = 0 (what a number box passes through while "0.12" is typed) opens the loop: no margins,
    and no error for the page to show."""
    from workbench.experiments.margins import margins
    from workbench.ship.vessels import CARGO

    m = margins(CARGO.with_(k_p=0.0))
    assert m.gain_margin_db == m.phase_margin_deg == float("inf")


def test_the_loop_tab_says_there_is_no_loop_when_every_gain_is_0_and_draws_no_curve():
    """L = 0 at every ω: the Bode view says so instead of a flat line at the axis floor (what −∞ dB
    clipped drew), and raises no numpy warning; a PID with k_p = 0 but k_i > 0 still has a loop."""
    import warnings

    from workbench.app.views.loop_bode import NO_LOOP_TEXT, loop_bode
    from workbench.ship.vessels import CARGO

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        svg, text, m = loop_bode(CARGO.with_(k_p=0.0))
    assert text == NO_LOOP_TEXT and "bode-magnitude" not in svg and "no loop to plot" in svg
    svg, text, _ = loop_bode(CARGO.with_(k_p=0.0), ap.Autopilot("pid", k_i=1e-3))
    assert "bode-magnitude" in svg and text != NO_LOOP_TEXT
