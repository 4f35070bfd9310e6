"""Teaching responses (workbench.experiments.responses) against closed-form truths.

Truths: the analytic step responses of K/(1+Ts) and of the second-order
Nomoto model (partial fractions), the analytic frequency response, the
damping ratio of a textbook second-order polynomial, the plant zero −1/T3,
the final value of a type-1 loop, and the sign change of the largest real
part at the critical gain.
"""

from __future__ import annotations

import numpy as np
import pytest

from workbench.errors import InvalidParametersError
from workbench.ship.autopilot import closed_loop_poles
from workbench.experiments.responses import (closed_loop_map, closed_loop_step, critical_gain, modes, open_loop_bode, open_loop_step)
from workbench.ship.vessels import CARGO, MARINER, PATROL


@pytest.mark.parametrize("p", [CARGO, PATROL, MARINER], ids=lambda p: p.name)
def test_step_responses_match_their_closed_forms(p):
    step = open_loop_step(p, n=500)
    t, K, T1, T2, T3 = step.t, p.K, p.T1, p.T2, p.T3
    first = K * (1 - np.exp(-t / p.T_first_order))
    second = K * (1 - (T1 - T3) / (T1 - T2) * np.exp(-t / T1) - (T2 - T3) / (T2 - T1) * np.exp(-t / T2))
    assert np.max(np.abs(step.r_first - first)) < 1e-9 * abs(K)
    assert np.max(np.abs(step.r_second - second)) < 1e-9 * abs(K)
    # Both settle at K; the approximation is worst early, where the fast pole and zero act.
    assert step.r_second[-1] == pytest.approx(K, rel=1e-2)


def test_bode_matches_the_analytic_frequency_response_and_agrees_at_low_frequency():
    w = np.logspace(-4, 1, 50)
    b = open_loop_bode(CARGO, w)
    p = CARGO
    h2 = p.K * (1 + 1j * w * p.T3) / ((1 + 1j * w * p.T1) * (1 + 1j * w * p.T2))
    h1 = p.K / (1 + 1j * w * p.T_first_order)
    assert np.allclose(b.mag_db_second, 20 * np.log10(np.abs(h2)), atol=1e-9)
    assert np.allclose(b.mag_db_first, 20 * np.log10(np.abs(h1)), atol=1e-9)
    assert np.allclose(b.phase_deg_second, np.rad2deg(np.angle(h2)), atol=1e-9)
    # The approximation is exact to first order in ω: within 0.01 dB below a tenth of 1/T1.
    low = w < 0.1 / p.T1
    assert np.max(np.abs(b.mag_db_second[low] - b.mag_db_first[low])) < 0.01


def test_negative_gain_phase_starts_at_minus_180_degrees():
    p = PATROL
    b = open_loop_bode(p)
    w = b.omega
    lag = np.rad2deg(np.angle((1 + 1j * w * p.T3) / ((1 + 1j * w * p.T1) * (1 + 1j * w * p.T2))))
    assert np.allclose(b.phase_deg_second, -180.0 + lag, atol=1e-9)


def test_modes_damping_ratio_and_natural_frequency_of_a_textbook_pair():
    zeta, wn = 0.3, 2.0
    pair = np.roots([1, 2 * zeta * wn, wn ** 2])
    out = modes(np.concatenate([pair, [-5.0]]))
    assert len(out) == 2  # one real pole, one pair listed once
    osc = [m for m in out if m.oscillatory][0]
    assert osc.zeta == pytest.approx(zeta, rel=1e-12) and osc.omega_n == pytest.approx(wn, rel=1e-12)
    real = [m for m in out if not m.oscillatory][0]
    assert real.zeta == 1.0 and real.omega_n == 5.0
    assert modes([0.1 + 1j, 0.1 - 1j])[0].zeta < 0  # unstable pair: negative damping


@pytest.mark.parametrize("p", [CARGO, PATROL, MARINER], ids=lambda p: p.name)
def test_closed_loop_map_zero_is_the_plant_zero_and_step_settles_on_the_set_point(p):
    m = closed_loop_map(p)
    assert m.stable
    assert np.allclose(np.sort_complex(m.poles), np.sort_complex(closed_loop_poles(p)))
    assert m.zeros.size == 1 and m.zeros[0] == pytest.approx(-1 / p.T3, rel=1e-8)
    t, psi = closed_loop_step(p, duration_s=60 / min(abs(mm.pole.real) for mm in m.modes))
    assert psi[0] == pytest.approx(0.0, abs=1e-12) and psi[-1] == pytest.approx(1.0, abs=1e-3)


def test_critical_gain_puts_a_pole_on_the_imaginary_axis():
    k = critical_gain(CARGO)
    assert k is not None and CARGO.k_p < k
    below = closed_loop_poles(CARGO.with_(k_p=k * (1 - 1e-4))).real.max()
    above = closed_loop_poles(CARGO.with_(k_p=k * (1 + 1e-4))).real.max()
    assert below < 0 < above


def test_first_order_needs_a_positive_time_constant():
    with pytest.raises(InvalidParametersError, match="T = \\(T1 \\+ T2\\)/n1 − T3 > 0"):
        open_loop_step(CARGO.with_(T3=60.0))
