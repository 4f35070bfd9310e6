"""Switching the true ship under way (real viser server, a session driven by run_ticks): the Nomoto
ship and the 3-DOF hull hand over mid-run. Truths: the outgoing simulator's own next state (what the
next sample would have been), and the run's own sample-to-sample steps before the switch (a switch
moves ψ, r, δ and the position no more than a regular step does); the recording's clock Δt."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.simulation.hull_stream import HullSimulator
from workbench.simulation.streaming import StepSimulator


@pytest.fixture
def mariner_tab(server):
    from support import FakeClient
    from workbench.app.session import Session

    s = Session(FakeClient(server), "mariner", scenario=None)
    s.configure(excitation="zigzag", amplitude_deg=10.0)
    yield s
    s.stop()
    server.gui.reset()
    server.scene.reset()


def _switch(session, true_ship):
    """Switch, and return the outgoing simulator's next [ψ, r, r', δ] and position, and the new simulator."""
    old = session.live.sim
    state = np.array(old.state, dtype=float)
    position = old.next_position if isinstance(old, StepSimulator) else old.position
    t = old.t
    session.configure(true_ship=true_ship)
    new = session.live.sim
    assert new is not old and new.t == t
    return state, position, new


def _jump_within_steps(series, k, factor=1.5, before=200):
    """|x[k] − x[k−1]| no larger than ``factor`` × the largest sample step over ``before`` samples."""
    steps = np.abs(np.diff(series[k - before:k]))
    assert abs(series[k] - series[k - 1]) <= factor * steps.max() + 1e-12


def test_switching_both_ways_continues_the_run(mariner_tab):
    from support import run_ticks

    s = mariner_tab
    dt = s.dt
    s.advance(15_000)  # 300 s of the zigzag with the Nomoto ship
    state, position, hull = _switch(s, "3-DOF hull")
    assert isinstance(hull, HullSimulator)
    # carried over exactly: ψ, r, δ and the position of the sample the Nomoto ship would have made next
    assert np.allclose(np.array(hull.state)[[0, 1, 3]], state[[0, 1, 3]], rtol=0, atol=1e-12)
    assert np.allclose(hull.position, position, rtol=0, atol=1e-9)
    # r' through the sway that gives the hull the Nomoto ship's yaw acceleration
    assert abs(hull.state[2] - state[2]) <= 1e-9 * abs(state[2])
    assert abs(hull.hull_state[1]) > 0  # (a real drift, not the default v = 0)
    k1 = len(s.live.record)
    s.advance(15_000)  # 300 s with the hull
    state, position, nomoto = _switch(s, "Nomoto model")
    assert isinstance(nomoto, StepSimulator)
    assert np.allclose(nomoto.state, state, rtol=0, atol=1e-12)  # [ψ, r, r', δ] all carried
    assert np.allclose(nomoto.position, position, rtol=0, atol=1e-9)  # (its first sample's: none made yet)
    k2 = len(s.live.record)
    s.advance(5_000)
    run_ticks(s, 2)  # the page draws on (the 3D view follows the ship)

    live = s.live
    record, history = live.record, live.history
    n = len(record)
    assert n >= 35_000  # (the ticks advanced a little more, by wall time)
    # one clock, every sample kept: t = k·Δt from the first sample to the last
    t = record.column("t")
    assert np.max(np.abs(t - t[0] - dt * np.arange(n))) < 1e-9
    assert [seg.label.split(":")[0] for seg in record.segments].count("true ship") == 2
    assert len(history) == n  # the plots were not cleared
    heading, north, east = record.column("heading"), history.column("north"), history.column("east")
    r, delta = history.column("r").astype(float), history.column("delta").astype(float)
    for k in (k1, k2):
        for series in (heading, r, delta, north, east):
            _jump_within_steps(series, k)


def test_the_kvlcc2_hands_its_hull_to_its_nomoto_model_and_back(server):
    """The KVLCC2 starts on its MMG hull: hull → Nomoto → hull, every sample kept, nothing jumps."""
    from support import FakeClient
    from workbench.app.session import Session

    s = Session(FakeClient(server), "kvlcc2", scenario=None)
    try:
        s.configure(excitation="zigzag", amplitude_deg=10.0)
        assert isinstance(s.live.sim, HullSimulator)
        s.advance(10_000)
        state, position, nomoto = _switch(s, "Nomoto model")
        assert np.allclose(nomoto.state, state, rtol=0, atol=1e-12)
        assert np.allclose(nomoto.position, position, rtol=0, atol=1e-9)
        k1 = len(s.live.record)
        s.advance(10_000)
        state, position, hull = _switch(s, "3-DOF hull")
        assert np.allclose(np.array(hull.state)[[0, 1, 3]], state[[0, 1, 3]], rtol=0, atol=1e-12)
        assert abs(hull.state[2] - state[2]) <= 1e-9 * abs(state[2])
        assert np.allclose(hull.position, position, rtol=0, atol=1e-9)
        k2 = len(s.live.record)
        s.advance(5_000)
        record, history = s.live.record, s.live.history
        n = len(record)
        assert n == 25_000 and len(history) == n
        assert np.max(np.abs(record.column("t") - s.dt * np.arange(n))) < 1e-9
        for k in (k1, k2):
            for series in (record.column("heading"), history.column("r").astype(float),
                           history.column("delta").astype(float), history.column("north"), history.column("east")):
                _jump_within_steps(series, k)
    finally:
        s.stop()
        server.gui.reset()
        server.scene.reset()
