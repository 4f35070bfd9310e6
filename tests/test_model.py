"""Vessel presets and the closed-loop model against independent constructions."""

import control
import numpy as np
import pytest

from workbench import model
from workbench.errors import InvalidParametersError, UnstableParametersError
from workbench.vessels import CARGO, MARINER, PATROL, PRESETS, preset


def test_closed_loop_equals_python_control_feedback_interconnection():
    # Independent build: Nomoto TF * gear TF, closed with control.feedback.
    for p in PRESETS.values():
        gear = control.tf([1.0], [p.T_m, 1.0])
        yaw = control.tf([p.K * p.T3, p.K], [p.T1 * p.T2, p.T1 + p.T2, 1.0, 0.0])  # ψ/δ
        loop = control.feedback(p.loop_gain * gear * yaw, 1)
        expected = np.sort_complex(control.poles(loop))
        got = np.sort_complex(model.closed_loop_poles(p))
        np.testing.assert_allclose(got, expected, rtol=1e-8, atol=1e-12)
        # same set-point → heading response
        sys = model.closed_loop(p)
        np.testing.assert_allclose(
            control.dcgain(sys[0, 0]), control.dcgain(loop), rtol=1e-9)


def test_poles_match_method_notes():
    # method.md §7: cargo −0.206, −0.161, −0.011 ± 0.011j; patrol −3.14, −1.10, −0.19 ± 0.13j
    np.testing.assert_allclose(
        np.sort_complex(model.closed_loop_poles(CARGO)),
        np.sort_complex([-0.206, -0.161, -0.011 + 0.011j, -0.011 - 0.011j]), atol=1e-3)
    np.testing.assert_allclose(
        np.sort_complex(model.closed_loop_poles(PATROL)),
        np.sort_complex([-3.14, -1.10, -0.19 + 0.13j, -0.19 - 0.13j]), atol=0.01)
    assert all(model.is_stable(p) for p in PRESETS.values())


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
        model.require_stable(fast)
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
    assert preset("Cargo") is CARGO
    with pytest.raises(InvalidParametersError, match="unknown vessel 'ferry'"):
        preset("ferry")
