"""Spiral tests on a directionally unstable Norrbin ship, against the steady-state curve δ = (n1·r + n3·r³)/K."""

import numpy as np
import pytest

from workbench.errors import InvalidParametersError
from workbench.experiments.spiral import bech, dieudonne, dieudonne_sequence
from workbench.ship.fleet import vessel_named
from workbench.ship.vessels import CARGO

#: Cargo made directionally unstable: n1 = −0.5, the S's turning points at r_h = √(−n1/(3·n3)) = 0.005 rad/s.
UNSTABLE = CARGO.with_(n1=-0.5, n3=6667.0, name="cargo (modified)")


def steady_roots(p, delta):
    """Real roots r of n3·r³ + n1·r − K·δ = 0: the steady turns at rudder δ (the independent truth)."""
    roots = np.roots([p.n3, 0.0, p.n1, -p.K * delta])
    return np.sort(roots[np.abs(roots.imag) < 1e-12].real)


def test_dieudonnes_spiral_traces_the_stable_branches_and_the_hysteresis_loop():
    p = UNSTABLE
    r_h = np.sqrt(-p.n1 / (3 * p.n3))
    delta_h = abs(p.n1 * r_h + p.n3 * r_h ** 3) / p.K  # the rudder where a branch ends (1.06°)
    assert np.rad2deg(delta_h) == pytest.approx(1.06, abs=0.01)
    seq = dieudonne_sequence()
    res = dieudonne(p, seq, 600.0, 0.2, vessel_named("cargo").gear)
    assert np.all(res.settled)
    half = len(seq) // 2
    for i, (d, r) in enumerate(zip(res.delta, res.r)):
        roots = steady_roots(p, d)
        # Coming down from starboard the ship stays on the upper branch while it exists (the largest
        # root; the only one once it has ended), and going back up on the lower one.
        expected = roots[-1] if i <= half else roots[0]
        assert r == pytest.approx(expected, rel=1e-4), (np.rad2deg(d), i)
    # The loop: at δ = 0 the turn keeps its sense, the sense flips only once |δ| passes δ_h.
    zero_down, zero_up = np.flatnonzero(seq == 0.0)
    assert res.r[zero_down] > 0 > res.r[zero_up]
    flips = np.flatnonzero(np.diff(np.sign(res.r)))
    assert len(flips) == 2
    for k in flips:
        assert abs(res.delta[k]) < delta_h < abs(res.delta[k + 1])


def test_bechs_reverse_spiral_holds_the_unstable_branch_too():
    p = UNSTABLE
    rates = np.array([-0.011, -0.009, -0.0068, -0.004, 0.004, 0.0068, 0.009, 0.011])
    res = bech(p, rates, 400.0, 20.0, 0.2, vessel_named("cargo").gear)
    assert np.all(res.settled)
    expected = (p.n1 * res.r + p.n3 * res.r ** 3) / p.K
    np.testing.assert_allclose(res.delta, expected, atol=np.deg2rad(1e-3))
    # The unstable middle branch: between the turning points more rudder to starboard means a turn to port.
    inner = np.abs(res.r) < np.sqrt(-p.n1 / (3 * p.n3))
    assert inner.sum() >= 2 and np.all(np.sign(res.delta[inner]) == -np.sign(res.r[inner]))


def test_bad_spiral_settings_are_refused():
    with pytest.raises(InvalidParametersError, match="hold_s"):
        dieudonne(UNSTABLE, [10.0], 1.0, 0.2)
    with pytest.raises(InvalidParametersError, match="gain_s"):
        bech(UNSTABLE, [0.01], 100.0, 0.0)


def test_pull_out_decays_on_the_slowest_pole_or_leaves_the_residual_turn():
    from workbench.experiments.spiral import pull_out

    stable = pull_out(CARGO, 20.0, 600.0, 900.0, 0.2, vessel_named("cargo").gear)
    assert stable.r_steady_turn == pytest.approx(CARGO.K * np.deg2rad(20.0), rel=1e-4)
    # Truth: with δ back at 0 the linear turn decays as e^(−t/T1) once the T2 mode has gone.
    late = stable.t > 300.0
    slope = np.polyfit(stable.t[late], np.log(stable.r[late]), 1)[0]
    assert -1.0 / slope == pytest.approx(CARGO.T1, rel=1e-3)
    unstable = pull_out(UNSTABLE, 20.0, 600.0, 900.0, 0.2, vessel_named("cargo").gear)
    assert unstable.residual_r == pytest.approx(np.sqrt(-UNSTABLE.n1 / UNSTABLE.n3), rel=1e-4)


def test_the_3dof_mariners_spiral_lands_on_its_steady_turns_and_shows_its_asymmetry():
    """Truth: the steady turns of the 3-DOF equations found by root finding (u̇ = v̇ = ṙ = 0 at each
    rudder), not by running them; the Mariner is directionally stable, so down and up agree."""
    from scipy.optimize import fsolve

    from workbench.experiments.spiral import dieudonne_mariner
    from workbench.ship import mariner as m3

    seq = [10.0, 2.0, 0.0, -3.0, -10.0, -3.0, 0.0, 2.0, 10.0]
    res = dieudonne_mariner(seq, 1500.0, 0.5, vessel_named("mariner").gear)
    assert np.all(res.settled)
    for d, r in zip(seq, res.r):
        guess = [-1.0, -np.sign(r) * 0.5, r]
        u, v, r_eq = fsolve(lambda s: m3.accelerations(s[0], s[1], s[2], np.deg2rad(d)), guess, xtol=1e-13)
        assert r == pytest.approx(r_eq, rel=1e-4, abs=1e-8), d
    half = len(seq) // 2
    np.testing.assert_allclose(res.r[:half], res.r[::-1][:half], rtol=1e-4)  # no hysteresis loop
    # The propeller's asymmetry (Y0, N0): on a straight rudder the Mariner turns to starboard.
    assert res.r[seq.index(0.0)] > 0
