"""The steering-physics controls reach the simulator, the Loop tab follows the controller,
and the manoeuvre scenarios show their measures (real viser server, no browser).

Truths: the autopilot's own closed-loop poles (``autopilot.closed_loop_poles``),
the gear limits themselves (a clamp is a bound, not a fit), the heading a
calm sea gives with the same seed (waves add exactly the wave heading), and
``manoeuvres.run_manoeuvre`` — an independent offline run of the same
manoeuvre — for the measures read off the live run.
"""

from __future__ import annotations

import types

import numpy as np
import pytest

from support import FakeClient, run_ticks
from workbench.ship import autopilot as ap
from workbench.experiments import manoeuvres
from workbench.app.controls.panel import Controls
from workbench.app.session import Session
from workbench.app.state.settings import LIMITS
from workbench.app.controls.steering import PHYSICS_CONTROLS, nondimensional_text
from workbench.experiments.responses import closed_loop_map, closed_loop_step, critical_gain
from workbench.ship.fleet import FLEET, vessel_named
from workbench.ship.vessels import CARGO


def _session(server, vessel):
    s = Session(FakeClient(server), vessel, scenario=None)
    yield s
    s.stop()
    server.gui.reset()
    server.scene.reset()


@pytest.fixture
def cargo(server):
    yield from _session(server, "cargo")


@pytest.fixture
def patrol(server):
    yield from _session(server, "patrol")


def move(handle, value) -> None:
    """Set a handle as a client would and run its callbacks (viser runs them on the client's update)."""
    handle.value = value
    for cb in handle._impl.update_cb:
        cb(types.SimpleNamespace(client=None, client_id=None, target=handle))


def test_every_physics_field_has_a_control_with_the_preset_default(cargo):
    c = cargo.controls
    gear = vessel_named("cargo").gear
    for field in PHYSICS_CONTROLS:
        assert getattr(c, field) is not None, field
        assert getattr(c, field).value == pytest.approx(getattr(cargo.settings, field)), field
    assert c.rudder_limit_deg.value == pytest.approx(gear.max_angle_deg)
    assert c.rudder_rate_deg_s.value == pytest.approx(65 / 28)
    for field in ("rudder_limit_deg", "disturbance_deg", "wave_std_deg", "wave_frequency"):
        assert (getattr(c, field).min, getattr(c, field).max) == LIMITS[field]
    assert "gear_state" in Controls.__dataclass_fields__


def test_preset_switch_moves_the_gear_sliders(cargo):
    cargo.set_preset("patrol")
    assert cargo.controls.rudder_rate_deg_s.value == pytest.approx(vessel_named("patrol").gear.max_rate_deg_s)
    assert cargo.live.sim.limits.max_rate_deg_s == pytest.approx(10.0)


def test_nondimensional_gains_beside_k_and_t(cargo):
    text = cargo.controls.poles.content
    nd = vessel_named("cargo").particulars.nondimensional(CARGO)
    k_prime, t_prime = nd["K'"], nd["T'"]
    assert f"{k_prime:.3g}" in text and f"{t_prime:.3g}" in text
    # K' = K·L/U by hand: 0.09 · 150 / (15 · 0.5144)
    assert nd["K'"] == pytest.approx(0.09 * 150 / (15 * 0.5144))
    assert "K' = K·L/U = **1.75**" in nondimensional_text(CARGO.with_(k_p=0.2, name="cargo (modified)"), FLEET["cargo"])


def test_only_the_gains_the_controller_reads_are_shown(cargo):
    c = cargo.controls
    assert not (c.k_d.visible or c.k_i.visible or c.T_f.visible)  # the article's P has no other gains
    move(c.controller, "pd")
    assert c.k_d.visible and c.T_f.visible and not c.k_i.visible
    move(c.controller, "pid")
    assert c.k_d.visible and c.k_i.visible and c.T_f.visible
    move(c.controller, "p")
    assert not (c.k_d.visible or c.k_i.visible or c.T_f.visible)


def test_pid_changes_the_poles_shown_and_the_loop_tab(cargo):
    run_ticks(cargo, 2)
    p_map = cargo.page.loop_view.map.content
    p_count = p_map.count('<g class="pole')
    move(cargo.controls.controller, "pid")
    s = cargo.settings
    assert s.controller == "pid" and s.k_i > 0 and s.k_d > 0  # suggested gains, shown in the number boxes
    assert cargo.controls.k_i.value == pytest.approx(s.k_i)
    assert cargo.live.sim.autopilot.kind == "pid"
    run_ticks(cargo, 1)
    truth = ap.closed_loop_poles(CARGO, s.autopilot())
    assert truth.size == 6
    pid_map = cargo.page.loop_view.map.content
    # 6 poles in each of the two panels, against 4 of the P loop
    assert pid_map.count('<g class="pole') == 2 * 6 and p_count == 2 * 4
    assert "PID autopilot" in cargo.page.loop_view.modes.content
    assert "PID autopilot" in cargo.controls.poles.content
    slowest = truth[np.argmax(truth.real)]
    assert f"{slowest.real:.3g}" in cargo.controls.poles.content.replace("−", "-") or \
        f"{slowest.real:.4g}" in cargo.controls.poles.content.replace("−", "-")
    move(cargo.controls.k_i, 0.05)  # far too much integral action: the loop goes unstable
    run_ticks(cargo, 1)
    assert not np.all(ap.closed_loop_poles(CARGO, cargo.settings.autopilot()).real < 0)
    assert 'class="pole-unstable"' in cargo.page.loop_view.map.content
    assert "unstable" in cargo.page.loop_view.modes.content


def test_loop_responses_follow_the_controller():
    """P through the new state space equals the article's closed loop; PID removes the offset
    a constant disturbance leaves and has its poles from the autopilot module."""
    m_p = closed_loop_map(CARGO)
    assert np.allclose(np.sort_complex(m_p.poles), np.sort_complex(ap.closed_loop_poles(CARGO)))
    assert np.allclose(m_p.zeros.real, [-1 / CARGO.T3], rtol=1e-6)
    pid = ap.suggested(CARGO, "pid")
    m = closed_loop_map(CARGO, pid)
    assert np.allclose(np.sort_complex(m.poles), np.sort_complex(ap.closed_loop_poles(CARGO, pid)))
    # zeros: the plant's −1/T3, the PI zero and the derivative filter's
    assert any(abs(z + 1 / CARGO.T3) < 1e-6 for z in m.zeros)
    t, psi = closed_loop_step(CARGO, 3000.0, autopilot=pid)
    assert psi[-1] == pytest.approx(1.0, abs=2e-3)
    k = critical_gain(CARGO, autopilot=ap.suggested(CARGO, "pd"))
    assert k is not None and k > CARGO.k_p
    worst = ap.closed_loop_poles(CARGO.with_(k_p=k), ap.suggested(CARGO, "pd")).real.max()
    assert abs(worst) < 1e-4


def test_gear_limit_change_clamps_the_rudder(patrol):
    move(patrol.controls.controller, "p")
    patrol.configure(excitation="steps", amplitude_deg=35.0)
    move(patrol.controls.rudder_limit_deg, 5.0)
    assert patrol.live.sim.limits.max_angle_deg == 5.0
    run_ticks(patrol, 60)
    delta = np.rad2deg(patrol.live.history.column("delta"))
    assert np.max(np.abs(delta)) <= 5.0 + 1e-4
    assert np.max(np.abs(delta)) > 4.9  # it does reach the limit
    run_ticks(patrol, 6)
    assert "saturated" in patrol.controls.gear_state.content or "rate-limited" in patrol.controls.gear_state.content


def test_waves_change_the_measured_heading(patrol):
    patrol.reset()
    run_ticks(patrol, 30)
    calm = patrol.live.history.column("psi_meas") - patrol.live.history.column("psi")
    assert np.max(np.abs(calm)) < 1e-5
    move(patrol.controls.wave_std_deg, 2.0)
    assert patrol.live.sim.environment.wave_std_deg == 2.0
    patrol.live.history.clear()
    run_ticks(patrol, 150)
    h = patrol.live.history
    seen = np.rad2deg(h.column("psi_meas") - h.column("psi"))
    assert np.allclose(seen, np.rad2deg(h.column("wave_psi")), atol=1e-3)  # the compass sees ψ + ψ_w
    assert 0.3 < np.std(seen) < 6.0  # of the order of the 2° asked for (short run: loose)


def test_zigzag_scenario_shows_its_measures_beside_the_imo_criteria(cargo):
    cargo.apply_scenario("10/10 zigzag")
    assert cargo.manoeuvre[0] == "zigzag10"
    duration = manoeuvres.duration_for("zigzag10", CARGO)
    cargo.configure(warp=200)
    for _ in range(60):  # 25 ticks × 200 × 0.04 s = 200 s of ship time per round
        run_ticks(cargo, 25)
        report = cargo.page.manoeuvre_view.report
        if report is not None and report.done:
            break
    assert report is not None and report.done and cargo.page.manoeuvre_view.text.visible
    # the same gear as the page's (its limits and gear law)
    _, offline = manoeuvres.run_manoeuvre("zigzag10", CARGO, vessel_named("cargo").particulars, cargo.settings.limits(),
                                          dt=cargo.dt, duration_s=duration)
    live = report.measures
    assert np.isfinite(offline.second_overshoot_deg)
    assert live.first_overshoot_deg == pytest.approx(offline.first_overshoot_deg, abs=0.05)
    assert live.second_overshoot_deg == pytest.approx(offline.second_overshoot_deg, abs=0.05)
    assert live.time_to_second_execute_s == pytest.approx(offline.time_to_second_execute_s, abs=0.1)
    text = cargo.page.manoeuvre_view.text.content
    assert "IMO MSC.137(76)" in text and "10/10 first overshoot" in text
    assert f"{offline.first_overshoot_deg:.3g} °" in text
    assert ("meets" in text) or ("exceeds" in text)


def test_turning_circle_scenario_runs_on_a_constant_hard_over_rudder(cargo):
    cargo.apply_scenario("turning circle")
    assert cargo.manoeuvre[0] == "turning"
    run_ticks(cargo, 30)
    cmd = np.rad2deg(cargo.live.history.column("delta_cmd"))
    assert np.allclose(np.abs(cmd), 35.0)
    assert cargo.page.manoeuvre_view.text.visible
    assert "Turning circle" in cargo.page.manoeuvre_view.text.content
    cargo.configure(excitation="multisine")  # the manoeuvre ends with its excitation
    run_ticks(cargo, 25)
    assert cargo.manoeuvre is None and "stopped" in cargo.page.manoeuvre_view.text.content


def test_turning_circle_measures_match_an_offline_run(cargo):
    cargo.apply_scenario("turning circle")
    cargo.configure(warp=200)
    for _ in range(12):  # 200 s of ship time per round; the run is 1459 s
        run_ticks(cargo, 25)
        report = cargo.page.manoeuvre_view.report
        if report is not None and report.done:
            break
    assert report.done
    live = report.measures
    duration = manoeuvres.duration_for("turning", CARGO)
    _, offline = manoeuvres.run_manoeuvre("turning", CARGO, vessel_named("cargo").particulars, cargo.settings.limits(),
                                          dt=cargo.dt, duration_s=duration)
    # The live run turns whichever way its first rudder step points; the measures do not care.
    for name in ("advance_m", "tactical_diameter_m", "steady_radius_m"):
        assert getattr(live, name) == pytest.approx(getattr(offline, name), rel=2e-3), name
    # The linear steady turn: r = K·δ, radius U/r (the independent truth).
    radius = vessel_named("cargo").particulars.speed_mps / (CARGO.K * np.deg2rad(35.0))
    assert live.steady_radius_m == pytest.approx(radius, rel=0.01)
    text = cargo.page.manoeuvre_view.text.content
    assert "tactical diameter" in text and f"≤ {5 * 150:.3g} m" in text


@pytest.mark.parametrize("field, sent, shown", [("rudder_limit_deg", 500.0, 90.0), ("wave_std_deg", float("nan"), 0.0),
                                                ("k_i", -3.0, 0.0)])
def test_hostile_values_on_the_physics_controls_are_cleaned(patrol, field, sent, shown):
    move(getattr(patrol.controls, field), sent)
    assert getattr(patrol.settings, field) == pytest.approx(shown)
    assert getattr(patrol.controls, field).value == pytest.approx(shown)
    run_ticks(patrol, 5)
    assert patrol.last_error is None and np.all(np.isfinite(patrol.live.history.column("psi")))


def test_preset_switch_gives_pid_gains_suited_to_the_new_ship(cargo):
    move(cargo.controls.controller, "pid")
    cargo.set_preset("patrol")
    expected = ap.suggested(cargo.params, "pid")  # shown to three significant digits
    assert cargo.settings.k_i == pytest.approx(expected.k_i, rel=5e-3)
    assert cargo.controls.k_d.value == pytest.approx(expected.k_d, rel=5e-3)
    assert np.all(ap.closed_loop_poles(cargo.params, cargo.settings.autopilot()).real < 0)


def test_norrbin_sliders_reach_the_simulator_and_an_unstable_ship_turns_on_its_own(patrol):
    """The n1, n3 sliders reach the simulated ship; with n1 < 0 its straight course is
    unstable (Norrbin): with the rudder amidships a small yaw rate accelerates away
    (Eq. 1 with H(r) = n1·r + n3·r³), where a stable ship's decays."""
    c = patrol.controls
    assert c.vessel["n1"].value == 1.0 and c.vessel["n3"].value == 0.0
    lo, hi = c.vessel["n1"].min, c.vessel["n1"].max
    assert lo < 0 < 1 < hi  # a directionally unstable ship is on the slider
    assert c.vessel["n3"].max > 0
    move(c.vessel["n1"], -0.5)
    move(c.vessel["n3"], c.vessel["n3"].max / 2)
    assert patrol.live.params.n1 == -0.5 and patrol.live.params.n3 == pytest.approx(c.vessel["n3"].max / 2)
    assert patrol.params.name.endswith("(modified)")
    from workbench.ship.model import r_ddot

    p = patrol.live.params
    assert r_ddot(p, 0.01, 0.0, 0.0, 0.0) > 0  # yaw rate accelerates away with the rudder amidships
    assert r_ddot(CARGO, 0.01, 0.0, 0.0, 0.0) < 0  # a stable ship's decays


def test_switching_pd_to_pid_fills_k_i_and_every_gain_reads_three_digits(cargo):
    """Truth: the pole-placement gains of :func:`workbench.ship.autopilot.suggested`, to three
    significant digits; the loop they give is stable (no pole at 0 left by k_i = 0)."""
    move(cargo.controls.controller, "pd")
    assert cargo.settings.k_i == 0.0 and cargo.settings.k_d > 0
    move(cargo.controls.controller, "pid")
    expected = ap.suggested(cargo.params, "pid")
    for field in ("k_d", "k_i", "T_f"):
        value = getattr(cargo.settings, field)
        assert value == pytest.approx(getattr(expected, field), rel=5e-3) and value > 0, field
        assert value == float(f"{value:.3g}") and getattr(cargo.controls, field).value == value, field
        # the box shows those three digits: enough decimals, 0.000195 needs six
        assert getattr(cargo.controls, field).precision >= 2 - int(np.floor(np.log10(value))), field
    assert np.all(ap.closed_loop_poles(cargo.params, cargo.settings.autopilot()).real < 0)


def test_a_pole_exactly_at_zero_is_marginal_not_unstable(cargo):
    """PID with k_i = 0 leaves the integrator's pole at s = 0 (truth: that pole, by construction)."""
    from workbench.app.views.teaching import modes_markdown, pole_kinds, pole_zero_svg, stability_word

    assert pole_kinds([0.0, -1.0, complex(-0.1, 0.2), 1e-3]) == ["marginal", "stable", "stable", "unstable"]
    pid = ap.Autopilot("pid", k_d=ap.suggested(CARGO, "pd").k_d, k_i=0.0, T_f=1.0)
    poles = ap.closed_loop_poles(CARGO, pid)
    assert np.min(np.abs(poles)) < 1e-9 and stability_word(poles) == "marginal"
    text = modes_markdown(CARGO, pid)
    assert "marginal" in text and "**unstable**" not in text
    svg = pole_zero_svg(poles, np.array([]))
    assert "pole-marginal" in svg and "pole-unstable" not in svg
    # The zoom panel frames the slowest moving mode, not the pole at the origin.
    slowest = max((p for p in poles if abs(p) > 1e-9), key=lambda p: p.real)
    assert f"{-2.5 * abs(slowest):.3g}" in svg
