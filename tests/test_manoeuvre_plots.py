"""The manoeuvre plots draw their marks where the measures put them, and the summary round-trips.

Runs from :func:`workbench.experiments.manoeuvres.run_manoeuvre` (each preset with its own
gear). Truths: the measures themselves. A zigzag's overshoot bars run from ±y° to
±(y + overshoot)°, read back from the SVG's pixel coordinates through the plot's own axis
(to half a pixel); the turning plot's dimension lines span advance, transfer and tactical
diameter in ship lengths (half a pixel); the JSON summary gives the measures back exactly.
"""

from __future__ import annotations

import json
import re

import pytest

from workbench.app.views import manoeuvre_plots as mp
from workbench.experiments.manoeuvres import run_manoeuvre
from workbench.ship.gear import gear_params
from workbench.ship.vessels import PRESETS
from workbench.ship.fleet import FLEET, vessel_named


def _run(vessel: str, name: str):
    limits = vessel_named(vessel).gear
    return run_manoeuvre(name, gear_params(PRESETS[vessel], limits), vessel_named(vessel).particulars, limits)


def _line(svg: str, cls: str) -> list[tuple[float, float, float, float]]:
    return [tuple(float(v) for v in m) for m in re.findall(
        rf'<line class="{cls}" x1="([-\d.]+)" y1="([-\d.]+)" x2="([-\d.]+)" y2="([-\d.]+)"', svg)]


@pytest.mark.parametrize("vessel", ["cargo", "mariner"])
def test_zigzag_overshoot_bars_span_the_measured_overshoots(vessel):
    traj, m = _run(vessel, "zigzag10")
    svg = mp.zigzag_svg(traj.t, traj.psi, traj.delta, m)
    # The ±y° lines give the plot's degree scale.
    levels = [float(y) for y in re.findall(r'<line x1="44" y1="([-\d.]+)" x2="538"', svg)]
    up, down = levels[0], levels[1]  # +y°, −y°
    per_degree = (down - up) / (2 * m.heading_deg)
    bars = _line(svg, "overshoot")
    assert len(bars) == 2
    for (_, y1, _, y2), overshoot in zip(bars, (m.first_overshoot_deg, m.second_overshoot_deg)):
        assert abs(y2 - y1) / per_degree == pytest.approx(overshoot, abs=0.5 / per_degree)
    assert f"1st overshoot {m.first_overshoot_deg:.3g}°" in svg
    assert f"3rd execute {m.time_to_third_execute_s:.3g} s" in svg


def test_turning_dimension_lines_span_the_measures():
    traj, m = _run("cargo", "turning")
    length = vessel_named("cargo").particulars.length_m
    svg = mp.turning_svg(traj.t, traj.psi, traj.north, traj.east, m, length)
    (ax1, ay1, ax2, ay2), = _line(svg, "advance")
    (tx1, _, tx2, _), = _line(svg, "transfer")
    (dx1, _, dx2, _), = _line(svg, "tactical-diameter")
    # One scale for both axes: the transfer line's pixels per ship length.
    per_length = (tx2 - tx1) / (m.transfer_m / length)
    assert (ay1 - ay2) / per_length == pytest.approx(m.advance_m / length, abs=0.5 / per_length)
    assert (dx2 - dx1) / per_length == pytest.approx(m.tactical_diameter_m / length, abs=0.5 / per_length)
    assert ax1 == ax2 == tx1 == dx1  # all from the start's across-position


def test_summary_json_gives_the_measures_back():
    summary = {}
    for name in ("zigzag10", "turning"):
        _, m = _run("cargo", name)
        summary.setdefault(FLEET["cargo"], {})[name] = mp.summary_entry(m)
    data = json.loads(mp.summary_json(summary))
    _, zz = _run("cargo", "zigzag10")
    got = data["vessels"]["cargo"]["manoeuvres"]["zigzag10"]
    assert got["measures"]["first_overshoot_deg"] == zz.first_overshoot_deg
    assert [c["passed"] for c in got["criteria"]] == [c.passed for c in zz.criteria]
    assert data["vessels"]["cargo"]["length_m"] == vessel_named("cargo").particulars.length_m
