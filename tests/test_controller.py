"""The per-sample law (:mod:`workbench.simulation.controller`) and the loops that run it. Truth: a
reference law written here from Eq. 5 and the digital PD/PID equations (filtered derivative,
back-calculation anti-windup, the zigzag's switch at the samples and within a step), applied to
the headings each loop recorded: every recorded command must be that law's, to 1e-12 rad."""

from __future__ import annotations

import math

import numpy as np
import pytest

from workbench.experiments.excitation import Zigzag as ZigzagManoeuvre
from workbench.ship import autopilot as ap
from workbench.ship.environment import Environment
from workbench.ship.fleet import vessel_named
from workbench.ship.gear import RudderLimits
from workbench.simulation.controller import ControllerState, SampledController, Zigzag
from workbench.simulation.hull_stream import HullSimulator
from workbench.simulation.streaming import StepSimulator

PATROL, MARINER = vessel_named("patrol"), vessel_named("mariner")
PID = ap.Autopilot("pid", k_d=12.0, k_i=0.004, T_f=1.5)


class ReferenceLaw:
    """δ_c[k] from ψ_set[k] and ψ_m[k], one sample at a time, as the equations read."""

    def __init__(self, p, h, autopilot, max_angle, rudder=0.0, threshold=0.0, psi0=0.0):
        self.s, self.k_p, self.h, self.a, self.max = math.copysign(1.0, p.K), p.k_p, h, autopilot, max_angle
        self.t_t = autopilot.tracking_time(p.k_p)
        self.integral, self.deriv, self.last = 0.0, 0.0, None
        self.zig, self.rudder, self.threshold, self.psi0 = 1.0, rudder, threshold, psi0

    def clip(self, u):
        return min(max(u, -self.max), self.max)

    def heading(self, psi_set, meas):
        a, e = self.a, psi_set - meas
        u = self.s * self.k_p * e
        if a.has_derivative:
            if self.last is not None:
                self.deriv = (a.T_f * self.deriv + (meas - self.last)) / (a.T_f + self.h)
            u -= self.s * a.k_d * self.deriv
        self.last = meas
        if a.has_integral:
            u += self.integral
        c = self.clip(u)
        if a.has_integral:
            self.integral += self.h * (self.s * a.k_i * e + (c - u) / self.t_t)
        return c, u

    def zigzag(self, meas):
        change = meas - self.psi0
        if (self.zig > 0 and change >= self.threshold) or (self.zig < 0 and change <= -self.threshold):
            self.zig = -self.zig
        u = self.zig * self.rudder * self.s
        return self.clip(u), u

    def zigzag_step(self, psi_next, seen):
        """The reversal within the step: the heading at its end past ψ0 − error ± ψz."""
        if (psi_next - (self.psi0 - seen + self.zig * self.threshold)) * self.zig >= 0.0:
            self.zig = -self.zig


@pytest.mark.parametrize("autopilot", [ap.P, ap.Autopilot("pd", k_d=8.0, T_f=2.0), PID,
                                       ap.Autopilot("pid", k_i=0.01, tracking_s=math.inf)])
def test_the_law_is_the_reference_law_sample_by_sample(autopilot):
    p, h, max_angle = PATROL.params, 0.05, math.radians(12.0)
    rng = np.random.default_rng(7)
    drive = np.repeat(rng.uniform(-1.0, 1.0, 40), 50)  # set-point steps that saturate the rudder
    meas = np.cumsum(rng.normal(0.0, 0.01, drive.size))
    ref = ReferenceLaw(p, h, autopilot, max_angle)
    expected = np.array([ref.heading(s, m) for s, m in zip(drive, meas)])
    # The same samples in three chunks, the memory carried between them.
    got, memory = [], ControllerState()
    for part in np.array_split(np.arange(drive.size), 3):
        law = SampledController(p, h, autopilot, "heading", max_angle, memory)
        got += [law.command(drive[k], meas[k]) for k in part]
        memory, zig = law.memory()
        assert zig is None
    got = np.array(got)
    assert np.array_equal(got, expected)
    assert (got[:, 0] != got[:, 1]).any() and (got[:, 0] == got[:, 1]).any()  # saturated, and not
    if autopilot.has_integral:
        assert memory.integral == ref.integral and memory.integral != 0.0


def test_the_zigzag_switches_at_the_samples_and_within_steps():
    p, rudder, threshold = PATROL.params, math.radians(20.0), math.radians(10.0)
    s = math.copysign(1.0, p.K)  # the patrol boat's K < 0: the rudder that turns it to starboard is negative
    law = SampledController(p, 0.1, ap.P, "zigzag", math.radians(15.0), zigzag=Zigzag(1.0, 0.2, rudder, threshold))
    # Below the threshold: the first rudder, limited to 15°; no reversal within a step that stays below.
    assert law.command(0.0, 0.2 + 0.5 * threshold) == (s * math.radians(15.0), s * rudder)
    assert law.switch(0.2 + 0.9 * threshold, 0.0) is None
    # A step whose end, with its error, reaches ψ0 + ψz: reversed at level ψ0 − error + ψz, crossed upwards.
    level, direction, new = law.switch(0.2 + threshold - 0.001 + 1e-9, 0.001)
    assert (level, direction, new) == (pytest.approx(0.2 + threshold - 0.001, abs=1e-15), 1.0,
                                       -s * math.radians(15.0))
    assert law.command(0.0, 0.2 + threshold)[1] == -s * rudder  # the new sign holds at the next sample
    # A sample beyond −ψz (the error jumped past it) switches at the sample itself.
    assert law.command(0.0, 0.2 - 1.1 * threshold)[1] == s * rudder
    assert law.memory()[1] == Zigzag(1.0, 0.2, rudder, threshold)


def _recorded_commands_follow(traj, p, h, autopilot, limits, kind, zig=None):
    max_angle = limits.max_angle if limits else math.inf
    seen = traj.wave_psi + NOISE[:traj.t.size]
    if kind == "zigzag":
        ref = ReferenceLaw(p, h, autopilot, max_angle, math.radians(zig.rudder_deg), math.radians(zig.heading_deg),
                           float(traj.psi[0]))
        expected = []
        for k in range(traj.t.size):
            expected.append(ref.zigzag(traj.psi[k] + seen[k])[0])
            if k + 1 < traj.t.size:
                ref.zigzag_step(traj.psi[k + 1], seen[k])
    else:
        ref = ReferenceLaw(p, h, autopilot, max_angle)
        expected = [ref.heading(s, m)[0] for s, m in zip(traj.psi_set, traj.psi + seen)]
    assert np.max(np.abs(traj.delta_cmd - np.array(expected))) < 1e-12
    return np.array(expected)


NOISE = np.random.default_rng(11).normal(0.0, 0.002, 6000)
ENVIRONMENT = Environment(offset_deg=2.0, gust_deg=1.0, wave_std_deg=0.3, seed=2)


def _stream(sim, psi_set, n=6000, sizes=(1, 99, 2400, 3500)):
    assert sum(sizes) == n
    trajs, k = [], 0
    for m in sizes:
        trajs.append(sim.step(m, psi_set=psi_set, psi_noise=NOISE[k:k + m]))
        k += m
    cat = {name: np.concatenate([getattr(t, name) for t in trajs])
           for name in ("t", "psi", "psi_set", "delta_cmd", "wave_psi", "saturated", "rate_limited")}
    return type("Run", (), cat)


def square(t):
    return np.deg2rad(40.0) * np.sign(np.sin(t / 35.0))


@pytest.mark.parametrize("autopilot", [ap.P, ap.Autopilot("pd", k_d=8.0, T_f=2.0), PID])
@pytest.mark.parametrize("vectorise", [False, True])
def test_the_nomoto_loop_commands_are_the_reference_law(autopilot, vectorise):
    limits = RudderLimits(15.0, 4.0)
    sim = StepSimulator(PATROL.params, 0.05, limits=limits, autopilot=autopilot, environment=ENVIRONMENT)
    sim.vectorise = vectorise
    run = _stream(sim, square)
    cmd = _recorded_commands_follow(run, sim.plant, 0.05, autopilot, limits, "heading")
    assert run.saturated.any() and run.rate_limited.any() and np.ptp(cmd) > 0


@pytest.mark.parametrize("autopilot", [ap.P, PID])
def test_the_hull_loop_commands_are_the_reference_law(autopilot):
    limits = RudderLimits(3.0, 2.32)  # the Mariner's k_p is 0.1: a 40° error asks for 4°
    sim = HullSimulator(MARINER.params, 0.1, limits=limits, autopilot=autopilot, environment=ENVIRONMENT,
                        allow_unstable=True)
    run = _stream(sim, square)
    _recorded_commands_follow(run, MARINER.params, 0.1, autopilot, limits, "heading")
    assert run.saturated.any()


@pytest.mark.parametrize("kind", [StepSimulator, HullSimulator])
def test_both_loops_zigzag_by_the_reference_law(kind):
    vessel = PATROL if kind is StepSimulator else MARINER
    zig = ZigzagManoeuvre(10.0, 10.0)
    sim = kind(vessel.params, 0.05, excitation=zig, limits=vessel.gear, environment=ENVIRONMENT)
    run = _stream(sim, None)
    cmd = _recorded_commands_follow(run, vessel.params, 0.05, ap.P, vessel.gear, "zigzag", zig)
    assert np.count_nonzero(np.diff(np.sign(cmd))) >= 3  # the run holds at least three reversals
