"""The page's gear-law selector: the SOLAS servo reaches the simulator and the Loop tab (real viser
server, no browser). Truths: the analytic swing of the rate-limited gear (``gear.swing_time``: 65°/ρ
for the servo, the ramp then the lag's exponential for the article's gear) and the autopilot's own
closed-loop poles of the vessel with the servo's lag (``gear_params``)."""

from __future__ import annotations

import numpy as np
import pytest

from support import run_ticks
from workbench.ship import autopilot as ap
from workbench.ship.gear import SERVO_LAG_S, gear_params, swing_time
from workbench.ship.model import format_poles
from workbench.ship.vessels import CARGO


def _first_swing(session) -> float:
    """Time from the first +35° → −35° order to the rudder at −30°, s (the SOLAS test)."""
    h = session.live.history
    t, delta, cmd = h.column("t").astype(float), np.rad2deg(h.column("delta")), np.rad2deg(h.column("delta_cmd"))
    k = int(np.flatnonzero((cmd[:-1] > 34.9) & (cmd[1:] < -34.9))[0]) + 1  # the first sample of the new order
    assert delta[k - 1] == pytest.approx(35.0, abs=1e-4)  # the rudder was hard over when the order came
    j = k + int(np.argmax(delta[k:] <= -30.0))
    crossing = t[j - 1] + (t[j] - t[j - 1]) * (delta[j - 1] + 30.0) / (delta[j - 1] - delta[j])
    return float(crossing - t[k])  # the gear moves from the sample the order changes at


@pytest.mark.parametrize("law, lag, solas", [("SOLAS servo", SERVO_LAG_S, True), ("article gear", CARGO.T_m, False)])
def test_the_chosen_gear_law_swings_the_recorded_rudder(session, law, lag, solas):
    session.set_preset("cargo")
    session.configure(gear_law=law, excitation="rudder-steps", amplitude_deg=35.0, period_s=300.0)
    limits = session.settings.limits()
    assert (limits.servo_lag_s == SERVO_LAG_S) is solas
    session.advance(int(1500.0 / session.dt))
    swing = _first_swing(session)
    assert swing == pytest.approx(swing_time(limits, lag), abs=session.dt)
    assert (swing <= 28.0 + session.dt / 2) is solas  # SOLAS II-1 Reg. 29.3.2: at most 28 s
    assert session.live.sim.plant.T_m == lag


def test_the_loop_tab_follows_the_servo(session):
    session.set_preset("cargo")
    run_ticks(session, 1)
    article = ap.closed_loop_poles(CARGO, session.settings.autopilot())
    session.configure(gear_law="SOLAS servo")
    run_ticks(session, 1)
    limits = session.settings.limits()
    truth = ap.closed_loop_poles(gear_params(CARGO, limits), session.settings.autopilot())
    assert not np.allclose(np.sort_complex(truth), np.sort_complex(article))  # the gear's pole moved
    assert session.page.loop_view._shown == gear_params(CARGO, limits)
    assert format_poles(truth) in session.controls.poles.content
    assert np.allclose(np.sort_complex(session.live.sim.poles), np.sort_complex(truth))
    assert session.controls.gear_law.value == "SOLAS servo"
    session.configure(gear_law="no such gear")  # a client's bad choice is refused: the servo stays
    assert session.settings.gear_law == "SOLAS servo"
