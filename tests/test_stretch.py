"""Vectorised paths equal the per-sample ones where both apply: PD/PID stretches, the lifted recursion,
the environment's filters."""

import numpy as np
import pytest

from workbench.ship import autopilot as ap
from workbench.ship import environment as envmod
from workbench.simulation import stretch
from workbench.simulation.discrete import lift, run_lifted
from workbench.ship.environment import Environment, EnvironmentStream
from workbench.experiments.excitation import Steps
from workbench.ship.gear import RudderLimits
from workbench.simulation.streaming import StepSimulator
from workbench.ship.vessels import CARGO, PATROL

FIELDS = ("psi", "r", "r_dot", "delta", "delta_dot", "delta_cmd", "r_ddot", "wave_psi", "north")
FLAGS = ("saturated", "rate_limited", "diverged")


def _both(p, h, sizes, **kw):
    """The same stream run per sample and vectorised, and the samples the stretches took."""
    out, taken = {}, []
    original = stretch._stretch

    def counting(*args):
        got = original(*args)
        taken.append(0 if got is None else got[0])
        return got

    for vectorise in (False, True):
        sim = StepSimulator(p, h, **kw)
        sim.vectorise = vectorise
        stretch._stretch = counting
        try:
            out[vectorise] = [sim.step(n) for n in sizes]
        finally:
            stretch._stretch = original
    return out[False], out[True], sum(taken)


def _assert_equal(loop, vec, atol):
    for name in FIELDS:
        a = np.concatenate([getattr(c, name) for c in loop])
        b = np.concatenate([getattr(c, name) for c in vec])
        np.testing.assert_allclose(b, a, rtol=0, atol=atol, err_msg=name)
    for name in FLAGS:
        a = np.concatenate([getattr(c, name) for c in loop])
        b = np.concatenate([getattr(c, name) for c in vec])
        np.testing.assert_array_equal(b, a, err_msg=name)


def test_pid_with_cubic_term_limits_and_environment_equals_the_per_sample_loop():
    """Truth: the per-sample loop. Steps big enough that the rate limit binds now and then, so
    stretches end at limit events and the loop takes over there."""
    env = Environment(offset_deg=2.0, variation_deg=1.0, gust_deg=1.0, wave_std_deg=0.5, seed=4)
    p = CARGO.with_(n1=0.8, n3=100.0)
    kw = dict(excitation=Steps(60.0, 40.0, seed=2), limits=RudderLimits(35.0, 2.3),
              autopilot=ap.suggested(CARGO, "pid"), environment=env)
    sizes = [1, 200, 37, 256, 300, 5, 200] * 4
    loop, vec, taken = _both(p, 0.05, sizes, **kw)
    _assert_equal(loop, vec, atol=1e-10)
    rate_limited = np.concatenate([c.rate_limited for c in loop])
    assert rate_limited.any() and not rate_limited.all()
    assert taken > 0.5 * sum(sizes)  # most samples went through the stretches


@pytest.mark.parametrize("kind", ["pd", "pid"])
def test_linear_ship_without_limits_equals_the_per_sample_loop(kind):
    p = PATROL
    kw = dict(excitation=Steps(10.0, 20.0, seed=5), autopilot=ap.suggested(p, kind))
    loop, vec, taken = _both(p, 0.02, [200] * 10, **kw)
    _assert_equal(loop, vec, atol=1e-11)
    assert taken >= 1990


def test_a_cubic_iteration_that_does_not_settle_hands_the_stretch_to_the_loop(monkeypatch):
    """With one Picard iteration allowed none settles: every sample goes per sample, same result."""
    monkeypatch.setattr(stretch, "MAX_ITERATIONS", 1)
    p = CARGO.with_(n1=0.8, n3=300.0)
    kw = dict(excitation=Steps(20.0, 100.0, seed=1), limits=RudderLimits(35.0, 2.3),
              autopilot=ap.suggested(CARGO, "pid"))
    loop, vec, taken = _both(p, 0.05, [200] * 5, **kw)
    _assert_equal(loop, vec, atol=0)
    assert taken == 0


def test_an_unstable_loop_stops_where_the_per_sample_loop_stops():
    """Truth: the per-sample loop's stop (a state leaves its physical range) and its held state."""
    p = PATROL.with_(n1=-1.0, n3=0.0)
    kw = dict(excitation=Steps(5.0, 30.0, seed=3), autopilot=ap.Autopilot("pd", k_d=0.0, T_f=1.0),
              allow_unstable=True)
    loop, vec, _ = _both(p, 0.02, [200] * 40, **kw)
    diverged = np.concatenate([c.diverged for c in loop])
    assert diverged.any()
    _assert_equal(loop, vec, atol=1e-9)


def test_lifted_recursion_equals_the_plain_recursion():
    rng = np.random.default_rng(0)
    phi = np.linalg.qr(rng.standard_normal((5, 5)))[0] * 0.97
    w = rng.standard_normal((203, 5))
    xi = np.empty((203, 5))
    x = rng.standard_normal(5)
    start = x.copy()
    for k in range(203):
        xi[k] = x
        x = phi @ x + w[k]
    for block in (1, 20, 32, 300):
        got, end = run_lifted(lift(phi, block), w, start)
        np.testing.assert_allclose(got, xi, rtol=0, atol=1e-12)
        np.testing.assert_allclose(end, x, rtol=0, atol=1e-12)


@pytest.mark.parametrize("damping", [0.1, 1.5])  # underdamped: the complex mode; overdamped: modal run
def test_environment_filters_equal_the_plain_loop(monkeypatch, damping):
    env = Environment(offset_deg=1.0, gust_deg=1.0, wave_std_deg=0.7, wave_damping=damping, seed=6)
    t = np.arange(3000) * 0.05
    filtered = EnvironmentStream(env, 0.05)
    parts = [filtered.take(t[i:i + 300]) for i in range(0, 3000, 300)]
    monkeypatch.setattr(envmod, "_SHORT", 10 ** 9)
    looped = EnvironmentStream(env, 0.05)
    whole = looped.take(t)
    for i in range(2):
        np.testing.assert_allclose(np.concatenate([p[i] for p in parts]), whole[i], rtol=0, atol=1e-14)
    assert np.std(whole[1]) > 0
