"""Model structures, the typed result and the options (workbench.identification.models.structures/result/options).

Truths: closed-form responses of the first-order model, python-control's
``forced_response`` on each model's own ``to_control()`` object, a finer RK4
step for the nonlinear model, and JSON's own parser (no NaN allowed).
"""

import json

import control
import numpy as np
import pytest

from workbench.errors import InvalidParametersError
from workbench.identification import (STRUCTURES, FirstOrderModel, IdentificationResult, IdentifyOptions, NonlinearModel, OutputErrorOptions, SecondOrderModel)

H = 0.05
T_GRID = np.arange(4000) * H


@pytest.mark.parametrize("a", [0.05, 0.0, -0.01])
def test_first_order_step_response_is_the_closed_form(a):
    # r' = g·(δ + δ0) − a·r, δ a unit step at t = 0, r(0) = r0: r = u/a·(1 − e^{−at}) + r0·e^{−at}
    g, d0, r0 = 0.002, 0.01, 0.003
    model = FirstOrderModel(K_over_T=g, inv_T=a, rudder_offset=d0)
    psi = model.heading(T_GRID, np.ones_like(T_GRID), psi0=0.1, r0=r0)
    u, t = g * (1.0 + d0), T_GRID
    if a == 0.0:
        exact = 0.1 + r0 * t + u * t ** 2 / 2
    else:
        exact = 0.1 + u / a * (t - (1 - np.exp(-a * t)) / a) + r0 * (1 - np.exp(-a * t)) / a
    # the rate is exact; the heading is its trapezoidal integral, O(Δt²)
    assert np.max(np.abs(psi - exact)) < 1e-6 * np.max(np.abs(exact))


@pytest.mark.parametrize("model", [FirstOrderModel(0.002, 0.04), SecondOrderModel(0.09, 45.0, 6.0, 10.0)])
def test_linear_models_agree_with_their_python_control_objects(model):
    delta = 0.1 * np.sin(0.05 * T_GRID) + 0.05 * np.sin(0.21 * T_GRID)
    psi = model.heading(T_GRID, delta, psi0=0.0, r0=0.0, r_dot0=0.0)
    ref = control.forced_response(model.to_control(), T_GRID, delta).outputs
    assert np.max(np.abs(psi - ref)) < 1e-4 * np.max(np.abs(ref))


def test_nonlinear_model_converges_to_a_finer_step_and_reduces_to_the_linear_one():
    delta = np.deg2rad(20.0) * np.sign(np.sin(2 * np.pi * T_GRID / 60.0))
    m = NonlinearModel(K_over_T=0.003, n1_over_T=-0.007, n3_over_T=60.0)
    coarse = m.heading(T_GRID, delta, 0.0, 0.0)
    fine_t = np.arange(4000 * 8 - 7) * H / 8
    fine = m.heading(fine_t, np.interp(fine_t, T_GRID, delta), 0.0, 0.0)[::8]
    assert np.max(np.abs(coarse - fine)) < 1e-3 * np.max(np.abs(fine))
    assert m.directionally_unstable and m.n1 == -1.0 and m.T == pytest.approx(1 / 0.007)
    linear = FirstOrderModel(0.003, 0.02)
    smooth = 0.05 * np.sin(0.05 * T_GRID)
    as_nonlinear = NonlinearModel(0.003, 0.02, 0.0).heading(T_GRID, smooth, 0.0, 0.0)
    assert np.max(np.abs(as_nonlinear - linear.heading(T_GRID, smooth, 0.0, 0.0))) < 1e-6


def test_result_fields_and_json_safety():
    integrator = FirstOrderModel(K_over_T=0.01, inv_T=0.0, rudder_offset=0.002)
    res = IdentificationResult(method="first-order", model=integrator, rudder_offset=0.002,
                               determined=("K/T1",), metrics={"r2": float("nan")})
    out = res.to_dict()
    text = json.dumps(out, allow_nan=False)  # raises on NaN or infinity
    assert out["K"] is None and "only K/T1" in out["non_finite"]["K"]
    assert out["metrics"]["r2"] is None and "metrics.r2" in out["non_finite"]
    assert out["K_over_T1"] == 0.01 and out["rudder_offset_rad"] == 0.002 and out["intercept_rad_s3"] is None
    assert json.loads(text)["structure"] == "first-order"
    second = IdentificationResult(method="svf-ls", model=SecondOrderModel(0.1, 40.0, 5.0, 8.0), intercept=1e-6)
    assert second.T == pytest.approx(37.0) and second.rudder_offset is None


def test_options_reject_typos_and_bad_values():
    with pytest.raises(TypeError):
        IdentifyOptions(trainfraction=0.5)
    with pytest.raises(TypeError):
        OutputErrorOptions(start=3)
    for bad in (0.0, 1.0, 1.5, float("nan"), -0.5):
        with pytest.raises(InvalidParametersError, match="train_fraction"):
            IdentifyOptions(train_fraction=bad)
    with pytest.raises(InvalidParametersError, match="structures"):
        IdentifyOptions(structures=("third-order",))
    with pytest.raises(InvalidParametersError, match="sigma_heading"):
        IdentifyOptions(sigma_heading=-1.0)
    assert IdentifyOptions().structures == STRUCTURES


def test_second_order_norrbin_model_reduces_to_eq_1_and_converges_with_its_step():
    from workbench.identification.models.structures import NonlinearSecondOrderModel, SecondOrderModel

    t = np.arange(3000) * 0.5
    rudder = np.deg2rad(5.0) * np.sin(2 * np.pi * t / 300.0) * np.sin(2 * np.pi * t / 47.0)
    linear = SecondOrderModel(K=0.09, T1=45.0, T2=6.0, T3=10.0, rudder_offset=0.001)
    cubic0 = NonlinearSecondOrderModel(K=0.09, T1=45.0, T2=6.0, T3=10.0, n3=0.0, rudder_offset=0.001)
    exact = linear.heading(t, rudder, 0.1, 0.002, -1e-4)
    assert np.max(np.abs(cubic0.heading(t, rudder, 0.1, 0.002, -1e-4) - exact)) < 1e-6 * np.ptp(exact)
    # with the cubic: halving the step changes the RK4 answer by ~2⁻⁴ of the coarse error
    cubic = NonlinearSecondOrderModel(K=0.09, T1=45.0, T2=6.0, T3=10.0, n3=3000.0)
    coarse = cubic.heading(t[::2], rudder[::2], 0.0, 0.0, 0.0)
    fine = cubic.heading(t, rudder, 0.0, 0.0, 0.0)[::2]
    assert np.max(np.abs(coarse - fine)) < 1e-4 * np.ptp(fine)
    assert np.max(np.abs(fine - linear.heading(t, rudder, 0.0, 0.0, 0.0)[::2] + 0.0)) > 1e-3 * np.ptp(fine)


@pytest.mark.parametrize("a1, a3, drive", [(1.0, 0.0, 0.3), (1.0, 2500.0, 0.05), (1.0, 1.6e5, 1.67),
                                           (-0.017, 119.0, 0.001), (0.0, 50.0, 0.02), (0.2, 8.0, 0.0)])
def test_steady_rate_bounds_the_largest_real_root_closely(a1, a3, drive):
    from workbench.identification.models.structures import _steady_rate

    # truth: numpy's companion-matrix roots of a3·r³ + a1·r − drive (or the linear root)
    roots = np.roots([a3, 0.0, a1, -drive]) if a3 > 0 else np.array([drive / a1])
    largest = max(float(r.real) for r in np.atleast_1d(roots) if abs(r.imag) <= 1e-9 * max(abs(r), 1e-300))
    bound = _steady_rate(a1, a3, drive)
    assert bound >= largest * (1 - 1e-12) - 1e-15
    assert bound <= largest * 1.01 + 1e-12  # a bound, and a close one (four Newton steps from above)


def test_stiff_norrbin_linearisation_takes_few_substeps_and_keeps_the_fine_answer():
    """A second-order Norrbin trial with a huge K whose turn the cubic alone limits (the kind the fit
    visits on a zigzag): the step count follows the actual turn rate, not K·δ, and the heading is the
    one of the capped 50-substep RK4 run to RK4 accuracy."""
    from workbench.identification.models.structures import (NonlinearSecondOrderModel, _rate_bound,
                                                            nonlinear_second_heading)
    from workbench.identification.models.response import hold_corrected

    t = np.arange(3001) * 0.1
    rudder = np.deg2rad(20.0) * np.sign(np.sin(2 * np.pi * t / 60.0)) * (1 - np.exp(-t / 3.0))
    model = NonlinearSecondOrderModel(K=4.6, T1=2120.0, T2=6.06, T3=3.77, n3=1.586e5, rudder_offset=0.001)
    r_bound = 1.0  # the old bound: |K|·max|δ| > 1 rad/s, clipped
    assert model.substeps(0.1, r_bound) == 50
    assert model.substeps(0.1, _rate_bound(1.0, model.n3, model.K, rudder, model.rudder_offset, 0.0)) == 1
    fine = nonlinear_second_heading(hold_corrected(rudder), 0.1, model.K, model.T1, model.T2, model.T3, model.n3,
                                    model.rudder_offset, 0.0, 0.0, 0.0, substeps=50)
    auto = model.heading(t, rudder, 0.0, 0.0, 0.0)
    assert np.max(np.abs(auto - fine)) < 1e-7 * np.ptp(fine)
    assert np.max(np.abs(np.gradient(fine, 0.1))) < 0.03  # the cubic holds the turn near 0.022 rad/s
