"""Pacing of a tab's loop, on fake clocks: steps owed to wall time, and the tick period under load.

Truths: the arithmetic of warp × elapsed / Δt (exact, up to the fraction
carried to the next tick), and a cost model of a server whose CPU per wall
second is a fixed part plus a cost per tick — the governor must bring that
model's load to its budget, and back to the nominal period when the load goes.
"""

from __future__ import annotations

import numpy as np
import pytest

from workbench.app.state.pacing import LATE_OK, LoadGovernor, Pacer

DT, TICK = 0.02, 1 / 15


def test_the_steps_taken_are_warp_times_elapsed_over_dt_however_the_ticks_fall():
    rng = np.random.default_rng(3)
    # on time, early wake-ups (control changes) and late ticks of an overloaded server
    elapsed = np.concatenate([np.full(50, TICK), rng.uniform(0.001, 0.01, 50), rng.uniform(0.1, 1.9, 50)])
    rng.shuffle(elapsed)
    for warp in (1.0, 5.0, 50.0, 200.0):
        pacer = Pacer(DT, TICK, governor=None)
        steps = [pacer.steps(e, warp) for e in elapsed]
        assert sum(steps) + pacer.owed == pytest.approx(warp * elapsed.sum() / DT, rel=1e-12)
        assert 0 <= pacer.owed < 2 and pacer.lost_s == 0.0
        assert all(n == 0 or n >= 2 for n in steps)  # never a one-sample chunk


def test_a_late_tick_catches_up_whole():
    pacer = Pacer(DT, TICK, governor=None)
    # One second late at 50×: the 2 500 steps fifteen on-time ticks would have taken.
    assert pacer.steps(1.0, 50.0) == 2500


def test_a_gap_beyond_the_catch_up_bound_is_counted_as_lost():
    pacer = Pacer(DT, TICK, governor=None, max_catch_up_s=2.0)
    assert pacer.steps(5.0, 50.0) == round(50.0 * 2.0 / DT)
    assert pacer.lost_s == pytest.approx(3.0)


class FakeServer:
    """Wall and CPU clocks of a process whose tabs each cost ``per_tick_s`` CPU per tick."""

    def __init__(self, tabs: int, per_tick_s: float = 0.003, base: float = 0.05):
        self.tabs, self.per_tick_s, self.base = tabs, per_tick_s, base
        self.wall = self.cpu = 0.0
        self.governor = LoadGovernor(budget=0.75, clock=lambda: self.wall, cpu_clock=lambda: self.cpu)

    def load(self, stretch: float) -> float:
        """CPU fraction of one core the tabs need at this stretch (at most one core: the GIL)."""
        return min(self.base + self.tabs * self.per_tick_s / (TICK * stretch), 1.0)

    def run(self, seconds: int, lateness: float = 1.0) -> float:
        for _ in range(seconds):
            self.governor.report(lateness)
            self.cpu += self.load(self.governor.stretch)
            self.wall += 1.0
            self.governor.current()
        return self.governor.stretch


def test_a_loaded_server_ticks_less_often_until_its_load_is_within_budget_then_recovers():
    server = FakeServer(tabs=30)
    assert server.load(1.0) == 1.0  # 30 tabs at 15 Hz would need 1.4 cores
    stretch = server.run(30)
    assert server.load(stretch) == pytest.approx(0.75, rel=0.05)
    assert stretch == pytest.approx(30 * 0.003 / (TICK * 0.70), rel=0.05)  # where the model meets the budget
    server.tabs = 1  # the class leaves
    assert server.run(30) == 1.0


def test_a_lightly_loaded_server_keeps_its_nominal_period():
    server = FakeServer(tabs=2)
    assert server.run(30) == 1.0
    pacer = Pacer(DT, TICK, governor=server.governor)
    assert pacer.period() == pytest.approx(TICK)


def test_ticks_that_come_late_on_a_starved_machine_stretch_the_period_too():
    server = FakeServer(tabs=2)  # little CPU of its own: other processes hold the cores
    late = server.run(10, lateness=3 * LATE_OK)
    assert late > 2.0
    assert server.run(30, lateness=1.0) == 1.0


def test_a_pacer_reports_how_late_its_ticks_come():
    clock = [0.0]
    governor = LoadGovernor(clock=lambda: clock[0], cpu_clock=lambda: 0.0, window_s=10.0)
    pacer = Pacer(DT, TICK, governor=governor)
    for _ in range(20):
        pacer.period()
        clock[0] += 2 * TICK  # every tick twice as long as asked for
    clock[0] = 10.0 + 1e-9
    governor.current()
    assert governor.lateness == pytest.approx(2.0, rel=1e-6)
