"""The manoeuvre views name the ship they measured: with the 3-DOF hull as the true ship, the hull and
its own linearised constants, not the Nomoto constants of the sliders (a real session, no browser).

Truth: :func:`workbench.ship.linearised.linearise` of a hull built here from the MMG coefficients
(:data:`workbench.ship.mmg.KVLCC2` at its approach speed), apart from the session; its K, T1, T2
and T3 read back from the label, the table's note and the downloaded IMO summary within the 3
significant digits they are printed with (0.5 %).
"""

from __future__ import annotations

import json
import re

import pytest

from workbench.app.state.manoeuvre import live_measures
from workbench.experiments import manoeuvres
from workbench.ship import mmg
from workbench.ship.hulls import KVLCC2_SPEED_MPS, MMGHull
from workbench.ship.linearised import linearise


def _constants(text: str) -> dict:
    """{K, T1, T2, T3} as printed in ``text`` ("K 0.0123 1/s, T1 … T2 … T3 … s")."""
    m = re.search(r"K (\S+) 1/s, T1 (\S+) T2 (\S+) T3 (\S+) s", text)
    assert m, text
    return dict(zip(("K", "T1", "T2", "T3"), (float(v) for v in m.groups())))


def _check(text: str, truth) -> None:
    got = _constants(text)
    for name, value in got.items():
        assert value == pytest.approx(getattr(truth, name), rel=5e-3), (name, text)


def _start_zigzag_on_this_vessel(session) -> None:
    """The set-up of the 10/10 zigzag scenario (:func:`workbench.app.controls.lessons.apply_scenario`),
    on the tab's own vessel instead of the scenario's cargo ship: rudder ±10° from rest, measured."""
    session.configure(excitation="zigzag", amplitude_deg=10.0)
    session.reset()
    with session.lock:
        s = session.settings
        session.manoeuvre = ("zigzag10", session.live.time_offset, (s.excitation, s.amplitude_deg, s.period_s))


def test_a_hull_zigzag_is_labelled_with_the_hull_and_its_linearised_constants(session):
    session.set_preset("kvlcc2")
    assert session.settings.true_ship == "3-DOF hull"
    session.controls.vessel["K"].value = 1.5 * session.params.K  # the sliders' K: the hull keeps its own
    _start_zigzag_on_this_vessel(session)
    truth = linearise(MMGHull(mmg.KVLCC2, KVLCC2_SPEED_MPS))
    assert session.live.params.K == pytest.approx(1.5 * truth.K, rel=1e-3)  # what the label showed before
    duration = manoeuvres.duration_for("zigzag10", session.live.params)
    steps = int(duration / session.dt) + 2
    session.advance(steps)
    with session.lock:
        report = live_measures(session)
    assert report.done and "3-DOF hull" in report.label
    _check(report.label, truth)
    assert "True ship: the 3-DOF hull" in report.markdown and "not the Nomoto constants" in report.markdown
    _check(report.markdown.split("True ship:")[1], truth)
    assert "linear Nomoto model carries K" not in report.markdown

    # the page's own view draws it (as a push does; the test client has no camera for a push after a
    # preset switch) and the finished report enters the IMO summary
    session.page.manoeuvre_view.show(report)
    session.page.manoeuvre_view.plots.send(session.client)
    name, content = session.client.downloads[-1]
    entry = json.loads(content)["vessels"]["kvlcc2"]["manoeuvres"]["zigzag10"]
    assert "3-DOF hull" in entry["true_ship"]
    _check(entry["true_ship"], truth)


def test_a_nomoto_zigzag_keeps_the_sliders_constants(session):
    session.set_preset("cargo")
    session.apply_scenario("10/10 zigzag")
    assert session.settings.true_ship == "Nomoto model"
    session.advance(200)
    with session.lock:
        report = live_measures(session)
    _check(report.label, session.live.params)
    assert "3-DOF hull" not in report.label and "linear Nomoto model carries K" in report.markdown
