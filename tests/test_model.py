"""Vessel presets and the closed-loop model against independent constructions."""

import control
import numpy as np
import pytest

from workbench.ship import autopilot as ap, model
from workbench.errors import InvalidParametersError, UnstableParametersError
from workbench.ship.vessels import CARGO, MARINER, PATROL, PRESETS
from workbench.ship.fleet import vessel_named


def test_closed_loop_equals_python_control_feedback_interconnection():
    # Independent build: Nomoto TF * gear TF, closed with control.feedback.
    for p in PRESETS.values():
        gear = control.tf([1.0], [p.T_m, 1.0])
        yaw = control.tf([p.K * p.T3, p.K], [p.T1 * p.T2, p.T1 + p.T2, 1.0, 0.0])  # ψ/δ
        loop = control.feedback(p.loop_gain * gear * yaw, 1)
        expected = np.sort_complex(control.poles(loop))
        got = np.sort_complex(ap.closed_loop_poles(p))
        np.testing.assert_allclose(got, expected, rtol=1e-8, atol=1e-12)
        # same set-point → heading response
        sys = model.closed_loop(p)
        np.testing.assert_allclose(
            control.dcgain(sys[0, 0]), control.dcgain(loop), rtol=1e-9)


def test_poles_match_method_notes():
    # method.md §7: cargo −0.206, −0.161, −0.011 ± 0.011j; patrol −3.14, −1.10, −0.19 ± 0.13j
    np.testing.assert_allclose(
        np.sort_complex(ap.closed_loop_poles(CARGO)),
        np.sort_complex([-0.206, -0.161, -0.011 + 0.011j, -0.011 - 0.011j]), atol=1e-3)
    np.testing.assert_allclose(
        np.sort_complex(ap.closed_loop_poles(PATROL)),
        np.sort_complex([-3.14, -1.10, -0.19 + 0.13j, -0.19 - 0.13j]), atol=0.01)
    assert all(ap.is_stable(p) for p in PRESETS.values())


def test_patrol_as_printed_is_unstable():
    # The article's sign (δ_c = +k_p·e with K < 0) is the loop with a positive pole +0.0917.
    p = PATROL
    gear = control.tf([1.0], [p.T_m, 1.0])
    yaw = control.tf([p.K * p.T3, p.K], [p.T1 * p.T2, p.T1 + p.T2, 1.0, 0.0])
    poles = control.poles(control.feedback(p.k_p * gear * yaw, 1))
    assert poles.real.max() == pytest.approx(0.0917, abs=2e-4)


def test_unstable_set_is_reported_with_its_poles():
    fast = CARGO.with_(k_p=50.0)
    with pytest.raises(UnstableParametersError, match="unstable: pole") as info:
        ap.require_stable(fast)
    assert info.value.poles is not None and info.value.poles.real.max() > 0


def test_nomoto_tf_and_theta():
    tf = model.rudder_to_yaw_rate(MARINER)
    assert control.dcgain(tf) == pytest.approx(MARINER.K)
    # θ satisfies ψ''' = θ·[ψ'', ψ', δ', δ]: at s, r/δ = (θ3 s + θ4)/(s² − θ1 s − θ2)
    th = MARINER.theta
    s = 0.37j
    lhs = (th[2] * s + th[3]) / (s**2 - th[0] * s - th[1])
    assert lhs == pytest.approx(complex(tf(s)), rel=1e-12)


@pytest.mark.parametrize("field, value, message", [
    ("T1", -1.0, "T1 must be a positive time constant"),
    ("K", 0.0, "K must be non-zero"),
    ("k_p", -0.1, "k_p is a gain magnitude"),
    ("T3", float("nan"), "T3 must be a finite number"),
])
def test_invalid_parameters(field, value, message):
    with pytest.raises(InvalidParametersError, match=message):
        CARGO.with_(**{field: value})


def test_preset_lookup():
    assert vessel_named("Cargo").params is CARGO
    with pytest.raises(InvalidParametersError, match="unknown vessel 'ferry'"):
        vessel_named("ferry").params


@pytest.mark.parametrize("p", [CARGO, PATROL, MARINER], ids=lambda p: p.name)
def test_r_ddot_is_the_state_space_row_of_eq1(p):
    """Truth: the r'' output of the python-control open-loop system at random states and inputs."""
    p = p.with_(n3=0.0)  # the state-space system is the linear model (the mariner's cubic term is not in it)
    rng = np.random.default_rng(3)
    x = rng.normal(size=(4, 20)) * [[0.3], [0.01], [0.001], [0.2]]
    cmd, bias = rng.normal(size=20) * 0.2, rng.normal(size=20) * 0.05
    sys = model.open_loop(p)
    y = np.asarray(sys.C) @ x + np.asarray(sys.D) @ np.vstack([cmd, bias])
    delta_dot = (cmd - x[3]) / p.T_m
    np.testing.assert_allclose(model.r_ddot(p, x[1], x[2], x[3], delta_dot, bias), y[4], rtol=1e-12, atol=1e-15)


def test_manoeuvring_term_and_its_linearisation():
    """Truth: H(r) = n1·r + n3·r³ by hand; the linear systems use H'(0) = n1."""
    p = CARGO.with_(n1=-0.5, n3=400.0)
    assert model.manoeuvring_term(p, 0.01) == pytest.approx(-0.005 + 400.0 * 1e-6)
    assert not p.is_linear and CARGO.is_linear
    tt = p.T1 * p.T2
    assert model.plant_matrices(p)[0][2, 1] == pytest.approx(-p.n1 / tt)
    # Open-loop poles of a directionally unstable ship: one in the right half plane.
    den = model.rudder_to_yaw_rate(p).den[0][0]
    assert np.max(np.roots(den).real) > 0
    with pytest.raises(InvalidParametersError, match="n3"):
        CARGO.with_(n3=-1.0)


def test_particulars_and_nondimensional_constants():
    """Truth: K' = K·L/U, T' = T·U/L by hand; SOLAS II-1 Reg. 29 gives 65° in 28 s."""
    from workbench.ship.vessels import PARTICULARS

    cargo = vessel_named("cargo (modified)").particulars
    assert cargo is PARTICULARS["cargo"]
    assert np.rad2deg(cargo.rudder_rate_limit) == pytest.approx(65 / 28)
    assert np.rad2deg(cargo.rudder_limit) == pytest.approx(35.0)
    nd = cargo.nondimensional(CARGO)
    assert nd["K'"] == pytest.approx(0.09 * 150 / (15 * 0.5144))
    assert nd["T'"] == pytest.approx(41.0 * 15 * 0.5144 / 150)
    assert vessel_named("mariner").particulars.length_m == pytest.approx(160.93)
    assert np.rad2deg(vessel_named("patrol").particulars.rudder_rate_limit) > 3 * 65 / 28
    with pytest.raises(InvalidParametersError, match="unknown vessel"):
        vessel_named("tanker").particulars
