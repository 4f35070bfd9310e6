"""The heading ESO, rudder channel and state-variable filter against independent truths.

Truths: the article's Table 3 gains, Vieta's formulas, analytic derivatives
of a sine plus a polynomial, the continuous observer's frequency response
(scipy.signal.freqresp), the observer ODE stepped sample by sample, python-
control's FOH simulation, and the Nomoto regression identity Eq. 29.
"""

from itertools import combinations

import control
import numpy as np
import pytest
from scipy import signal

from workbench.simulation import run as simulation
from workbench.errors import InvalidParametersError, LogFormatError
from workbench.experiments.excitation import default_excitation
from workbench.observers.eso import (ExtendedStateObserver, bandwidth_poles, eso_estimate, eso_gains, rudder_rate)
from workbench.observers.svf import state_variable_filter
from workbench.ship.vessels import CARGO


# ----------------------------------------------------------------------------- gains

def test_bandwidth_gains_are_article_table3_exactly():
    gains = eso_gains(bandwidth_poles(45.0))
    assert gains.tolist() == [180.0, 12150.0, 364500.0, 4100625.0]


def test_gains_from_distinct_poles_follow_vieta():
    poles = np.array([-0.7, -2.0, -3.0 + 1.5j, -3.0 - 1.5j])
    expected = [(-1) ** k * sum(np.prod(c) for c in combinations(poles, k)) for k in range(1, 5)]
    np.testing.assert_allclose(eso_gains(poles), np.real(expected), rtol=1e-13)
    np.testing.assert_allclose(eso_gains(poles), np.poly(poles)[1:].real, rtol=1e-13)


@pytest.mark.parametrize("poles, words", [
    ([-1.0, -2.0, -3.0, 0.5], "negative real parts"),
    ([-1.0, -2.0, -3.0, 0.0], "negative real parts"),
    ([-1.0, -2.0, -3.0 + 1j, -3.0 + 1j], "conjugate pairs"),
    ([-1.0, -2.0, -3.0], "needs 4 poles"),
    ([-1.0, -2.0, -3.0, -np.inf], "finite"),
])
def test_bad_poles_are_rejected_with_a_reason(poles, words):
    with pytest.raises(InvalidParametersError, match=words):
        eso_gains(poles)


def test_bad_bandwidth_and_gains_are_rejected():
    with pytest.raises(InvalidParametersError, match="omega0"):
        bandwidth_poles(-1.0)
    with pytest.raises(InvalidParametersError, match="left half plane"):
        ExtendedStateObserver([1.0, -2.0, 3.0, 4.0], 0.02)


# ----------------------------------------------------------------------------- accuracy on an analytic signal

A, W, C0, C1, C2 = 0.2, 0.5, 0.3, 0.01, -1e-4


def _signal(t):
    """ψ = A sin ωt + quadratic, and its exact derivatives 0..3."""
    return np.column_stack([
        A * np.sin(W * t) + C0 + C1 * t + C2 * t ** 2,
        A * W * np.cos(W * t) + C1 + 2 * C2 * t,
        -A * W ** 2 * np.sin(W * t) + 2 * C2,
        -A * W ** 3 * np.cos(W * t),
    ])


def _continuous_observer(gains, t):
    """Steady state of the continuous ESO on the test signal, from its frequency response.

    A quadratic passes a 4-integrator ESO without error (its error s⁴/P(s)·ψ
    vanishes), so only the sine sees the observer's gain and phase.
    """
    f = np.diag(np.ones(3), 1)
    f[:, 0] -= gains
    out = _signal(t)
    out[:, 0] -= A * np.sin(W * t)
    for i in range(1, 4):
        out[:, i] -= A * W ** i * np.sin(W * t + i * np.pi / 2)   # keep the polynomial part only
    for i in range(4):
        num, den = signal.ss2tf(f, gains.reshape(4, 1), np.eye(4)[[i]], [[0.0]])
        num = np.where(np.abs(num[0]) < 1e-9 * np.abs(num[0]).max(), 0.0, num[0])
        _, h = signal.freqresp((np.trim_zeros(num, "f"), den), w=[W])
        out[:, i] += np.abs(h[0]) * A * np.sin(W * t + np.angle(h[0]))
    return out


@pytest.mark.parametrize("omega0, dt", [(45.0, 0.02), (5.0, 0.02)])
def test_tustin_eso_matches_the_continuous_observer_and_its_lag(omega0, dt):
    t = np.arange(int(60 / dt)) * dt
    gains = eso_gains(bandwidth_poles(omega0))
    z = eso_estimate(_signal(t)[:, 0], dt, gains, "tustin").z
    cont, exact = _continuous_observer(gains, t), _signal(t)
    late = t > 20
    scale = A * W ** np.arange(4)
    err_cont = np.abs(z[late] - cont[late]).max(axis=0) / scale
    lag = np.abs(exact[late] - cont[late]).max(axis=0) / scale
    # Tustin warps frequency by (ω·Δt)²/12, about (ω·Δt)²/4 on ψ''' (~s³).
    assert np.all(err_cont < 0.5 * (W * dt) ** 2)
    # ψ''' differs from the truth by the observer lag ≈ 4ω/ω0, much more than the tolerance.
    assert lag[3] > 100 * 0.5 * (W * dt) ** 2
    np.testing.assert_allclose(lag[3], 4 * W / omega0, rtol=0.15)


def test_euler_and_tustin_are_close_to_the_continuous_observer_at_small_step():
    omega0, dt = 5.0, 0.002
    t = np.arange(int(40 / dt)) * dt
    gains = eso_gains(bandwidth_poles(omega0))
    cont = _continuous_observer(gains, t)
    late = t > 20
    scale = A * W ** np.arange(4)
    errs = {}
    for method in ("euler", "tustin"):
        z = eso_estimate(_signal(t)[:, 0], dt, gains, method).z
        errs[method] = np.abs(z[late] - cont[late]).max(axis=0) / scale
    # Forward Euler is first order (z ↦ 1 + sΔt) and strictly causal: error O(ω·Δt).
    assert np.all(errs["euler"] < 3 * W * dt)
    assert np.all(errs["tustin"] < 0.5 * (W * dt) ** 2)


# ----------------------------------------------------------------------------- discretisation choices

@pytest.mark.parametrize("name, words", [("zoh", "staircase"), ("ZOH", "staircase"),
                                         ("foh", "first-order hold"), ("rk4", "unknown")])
def test_rejected_discretisations_say_why(name, words):
    with pytest.raises(InvalidParametersError, match=words):
        ExtendedStateObserver(45.0, 0.02, name)


def _euler_recursion(gains, dt, y, z0):
    """The article's Eq. 13: z[k+1] = z[k] + Δt·(A·z[k] + L·(y[k] − z1[k]))."""
    z = np.empty((y.size, 4))
    z[0] = z0
    for k in range(y.size - 1):
        e = y[k] - z[k, 0]
        dz = np.append(z[k, 1:], 0.0) + gains * e
        z[k + 1] = z[k] + dt * dz
    return z


def test_unstable_forward_euler_is_rejected_at_its_true_limit():
    dt = 0.02
    with pytest.raises(InvalidParametersError, match=r"ω0·Δt < 2"):
        ExtendedStateObserver(2.1 / dt, dt, "euler")
    ExtendedStateObserver(1.9 / dt, dt, "euler")         # stable, accepted
    ExtendedStateObserver(2.1 / dt, dt, "tustin")        # Tustin is stable at any step
    # The limit is real: the recursion itself diverges above it and decays below.
    y = np.zeros(400)
    for ratio, grows in ((2.1, True), (1.9, False)):
        gains = eso_gains(bandwidth_poles(ratio / dt))
        z = _euler_recursion(gains, dt, y, [1e-3, 0.0, 0.0, 0.0])
        assert (np.abs(z[-1, 0]) > 1.0) == grows


# ----------------------------------------------------------------------------- implementation

def _tustin_recursion(gains, dt, y, z0):
    """Trapezoidal rule on z' = F·z + L·y, solved sample by sample."""
    f = np.diag(np.ones(3), 1)
    f[:, 0] -= gains
    h = dt / 2
    left, right = np.eye(4) - h * f, np.eye(4) + h * f
    z = np.empty((y.size, 4))
    z[0] = z0
    for k in range(y.size - 1):
        z[k + 1] = np.linalg.solve(left, right @ z[k] + h * gains * (y[k] + y[k + 1]))
    return z


@pytest.mark.parametrize("method, reference", [("tustin", _tustin_recursion), ("euler", _euler_recursion)])
@pytest.mark.parametrize("omega0", [45.0, 0.3])
def test_filter_equals_the_observer_stepped_sample_by_sample(method, reference, omega0):
    dt = 0.02
    rng = np.random.default_rng(3)
    y = np.cumsum(rng.standard_normal(3000)) * 1e-3 + 0.5
    gains = eso_gains(bandwidth_poles(omega0))
    z0 = np.array([0.49, 1e-3, -2e-4, 3e-5])
    got = eso_estimate(y, dt, gains, method, z0=z0).z
    want = reference(gains, dt, y, z0)
    relative = np.abs(got - want).max(axis=0) / np.abs(want).max(axis=0)
    assert np.all(relative < 1e-9), relative
    assert np.all(np.abs(got[0] - z0) < 1e-9 * np.abs(want).max(axis=0))


@pytest.mark.parametrize("method", ["tustin", "euler"])
def test_chunked_run_equals_one_batch(method):
    dt = 0.02
    t = np.arange(5000) * dt
    y = _signal(t)[:, 0] + 1e-4 * np.random.default_rng(0).standard_normal(t.size)
    z0 = [0.25, 0.0, 0.0, 0.0]
    batch = eso_estimate(y, dt, 45.0, method, z0=z0).z
    eso = ExtendedStateObserver(45.0, dt, method)
    eso.reset(z0=z0)
    cuts = [0, 1, 8, 300, 2999, 5000]
    parts = [eso.run(y[a:b]) for a, b in zip(cuts[:-1], cuts[1:])]
    difference = np.abs(np.vstack(parts) - batch).max(axis=0) / np.abs(batch).max(axis=0)
    assert np.all(difference < 1e-13), difference
    np.testing.assert_array_equal(eso.z, batch[-1])


def test_default_start_has_no_spike():
    # Starting at the first measurement: a constant heading gives constant estimates.
    z = eso_estimate(np.full(500, 3.0), 0.02, 45.0).z
    np.testing.assert_allclose(z, np.tile([3.0, 0, 0, 0], (500, 1)), atol=1e-9)


def test_bad_measurements_are_named():
    y = np.zeros(10)
    y[4] = np.nan
    with pytest.raises(LogFormatError, match="sample 4"):
        eso_estimate(y, 0.02)


# ----------------------------------------------------------------------------- rudder channel

def test_rudder_rate_from_gear_is_exact_and_observer_lags_as_predicted():
    dt, t_m, omega_d, w = 0.02, 5.0, 10.0, 0.3
    t = np.arange(6000) * dt
    delta = 0.1 * np.sin(w * t)
    delta_dot = 0.1 * w * np.cos(w * t)
    cmd = delta + t_m * delta_dot                       # Eq. 3 solved for δ_c
    est = rudder_rate(delta, dt, delta_cmd=cmd, T_m=t_m, omega_delta=omega_d)
    np.testing.assert_allclose(est.delta_dot_gear, delta_dot, atol=1e-15)
    late = t > 10
    # Observer δ̂'/δ' = ω_δ²/(s² + 2ω_δ s + ω_δ²): phase lag 2ω/ω_δ at low frequency.
    err = np.abs(est.delta_dot[late] - delta_dot[late]).max() / (0.1 * w)
    assert err < 1.2 * 2 * w / omega_d
    assert err > 0.8 * 2 * w / omega_d
    assert rudder_rate(delta, dt).delta_dot_gear is None


# ----------------------------------------------------------------------------- state-variable filter

def _chain_reference(dt, omega0, n, x0):
    """y = ω0ⁿ/(s+ω0)ⁿ in controllable form, outputs y..y^(n−1), at rest at x0 (DC gain 1)."""
    den = np.poly(np.full(n, -omega0))
    a = np.diag(np.ones(n - 1), 1)
    a[-1] = -den[:0:-1]
    b = np.zeros((n, 1))
    b[-1] = omega0 ** n
    state = np.zeros(n)
    state[0] = x0
    return control.ss(a, b, np.eye(n), np.zeros((n, 1))), state


def test_foh_state_variable_filter_equals_python_control_simulation():
    # python-control's forced_response treats the input as linear between samples (FOH).
    dt, omega0, n = 0.05, 2.0, 4
    x = np.cumsum(np.random.default_rng(1).standard_normal(800)) * 0.01 + 1.0
    out = state_variable_filter(x, dt, omega0, order=n, derivatives=3, discretisation="foh")
    sys, x0 = _chain_reference(dt, omega0, n, x[0])
    ref = control.forced_response(sys, T=np.arange(x.size) * dt, U=x, X0=x0).outputs
    relative = np.abs(out - ref.T).max(axis=0) / np.abs(ref).max(axis=1)
    assert np.all(relative < 1e-10), relative


def test_spline_state_variable_filter_equals_fine_simulation_of_the_spline():
    # The spline hold is the exact response to the cubic spline: simulate that spline on grids
    # 50× and 100× finer (FOH there errs by O(h²)) and extrapolate (Richardson) to h → 0.
    from scipy.interpolate import CubicSpline
    dt, omega0, n = 0.05, 2.0, 4
    x = np.cumsum(np.random.default_rng(2).standard_normal(200)) * 0.01 + 1.0
    t = np.arange(x.size) * dt
    out = state_variable_filter(x, dt, omega0, order=n, derivatives=3, discretisation="spline")
    sys, x0 = _chain_reference(dt, omega0, n, x[0])
    refs = []
    for fine in (50, 100):
        t_fine = np.arange((x.size - 1) * fine + 1) * (dt / fine)
        y = control.forced_response(sys, T=t_fine, U=CubicSpline(t, x)(t_fine), X0=x0).outputs
        refs.append(np.asarray(y)[:, ::fine])
    ref = (4 * refs[1] - refs[0]) / 3
    relative = np.abs(out - ref.T).max(axis=0) / np.abs(ref).max(axis=1)
    assert np.all(relative < 1e-7), relative


@pytest.mark.parametrize("method", ["spline", "foh", "tustin"])
def test_state_variable_filter_dc_gain_and_derivatives(method):
    dt, omega0 = 0.02, 1.5
    out = state_variable_filter(np.full(200, 2.5), dt, omega0, discretisation=method)
    np.testing.assert_allclose(out, np.tile([2.5, 0, 0, 0], (200, 1)), atol=1e-12)
    t = np.arange(5000) * dt
    out = state_variable_filter(np.sin(0.4 * t) + 0.5 * np.sin(1.3 * t), dt, omega0, discretisation=method)
    for k in range(3):
        num = np.gradient(out[:, k], dt)
        # central difference error ≈ Δt²/6·|y^(k+3)|
        tol = dt ** 2 / 6 * np.abs(np.gradient(np.gradient(out[:, k + 1], dt), dt)).max() + 1e-9
        assert np.abs(num[2:-2] - out[2:-2, k + 1]).max() < 2 * tol


@pytest.mark.parametrize("omega0, method, bound", [(0.5, "spline", 1e-9), (5.0, "spline", 1e-8),
                                                  (0.5, "foh", 1e-6), (5.0, "tustin", 1e-5)])
def test_filtered_nomoto_trajectory_satisfies_eq29(omega0, method, bound):
    dt = 0.02
    t = np.arange(int(800 / dt)) * dt
    traj = simulation.simulate_exact(CARGO, t, default_excitation(CARGO).setpoint(t))
    psi = state_variable_filter(traj.psi, dt, omega0, derivatives=3, discretisation=method)
    delta = state_variable_filter(traj.delta, dt, omega0, derivatives=1, discretisation=method)
    theta = CARGO.theta
    predicted = theta[0] * psi[:, 2] + theta[1] * psi[:, 1] + theta[2] * delta[:, 1] + theta[3] * delta[:, 0]
    residual = np.sqrt(np.mean((psi[:, 3] - predicted) ** 2)) / np.sqrt(np.mean(psi[:, 3] ** 2))
    assert residual < bound
    # Without the common filter the ESO's lag breaks the identity at the percent level.
    eso = eso_estimate(traj.psi, dt, 45.0)
    rr = rudder_rate(traj.delta, dt, delta_cmd=traj.delta_cmd, T_m=CARGO.T_m)
    pred_eso = theta[0] * eso.r_dot + theta[1] * eso.r + theta[2] * rr.delta_dot_gear + theta[3] * traj.delta
    late = t > 50
    eso_residual = np.sqrt(np.mean((eso.r_ddot - pred_eso)[late] ** 2)) / np.sqrt(np.mean(eso.r_ddot[late] ** 2))
    assert eso_residual > 0.01 > 100 * residual


def test_state_variable_filter_rejects_bad_settings():
    with pytest.raises(InvalidParametersError, match="derivatives"):
        state_variable_filter(np.zeros(10), 0.02, 1.0, order=4, derivatives=4)
    with pytest.raises(InvalidParametersError, match="omega0"):
        state_variable_filter(np.zeros(10), 0.02, 0.0)
    with pytest.raises(InvalidParametersError, match="spline"):
        state_variable_filter(np.zeros(10), 0.02, 1.0, discretisation="zoh")


def test_reset_with_both_psi0_and_z0_starts_at_z0():
    dt = 0.02
    y = 0.1 + 1e-3 * np.cumsum(np.random.default_rng(5).standard_normal(400))
    z0 = [0.1, 2e-3, 0.0, 0.0]
    eso = ExtendedStateObserver(45.0, dt)
    eso.reset(psi0=0.1, z0=z0)
    got = eso.run(y)
    want = _tustin_recursion(eso_gains(bandwidth_poles(45.0)), dt, y, z0)
    relative = np.abs(got - want).max(axis=0) / np.abs(want).max(axis=0)
    assert np.all(relative < 1e-9), relative
    with pytest.raises(InvalidParametersError, match="z0"):
        eso.reset(z0=[0.0, 1.0])


@pytest.mark.parametrize("discretisation", ["tustin", "euler"])
@pytest.mark.parametrize("order,gains", [(4, 0.2), (4, 45.0), (2, 8.0)])
def test_chunked_runs_equal_scipys_own_sosfilt_bit_for_bit(monkeypatch, discretisation, order, gains):
    """The observer's direct filter loop gives what ``signal.sosfilt`` (with its checks) gives, chunk after chunk."""
    from workbench.observers import eso as eso_module
    from workbench.observers.eso import ChainObserver

    if eso_module._sos_kernel is None:
        pytest.skip("this SciPy has no separate sosfilt kernel: the public function is used anyway")
    rng = np.random.default_rng(7)
    y = np.cumsum(rng.normal(size=2000)) * 1e-3 + 0.3
    cuts = np.cumsum(rng.integers(1, 300, size=40))
    chunks = np.split(y, cuts[cuts < len(y)])

    def run_all():
        obs = ChainObserver(gains, 0.02, discretisation, order=order)
        return np.vstack([obs.run(c) for c in chunks])

    fast = run_all()
    monkeypatch.setattr(eso_module, "_sos_kernel", None)
    assert np.array_equal(fast, run_all())
    assert np.all(np.isfinite(fast)) and fast.shape == (len(y), order)
