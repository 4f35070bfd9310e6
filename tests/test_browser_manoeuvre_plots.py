"""The Ship tab's manoeuvre plots and the IMO summary download, in headless Chromium at 1280×720.

A user sets up the 10/10 zigzag, then the turning circle, from the Run
tab; the Ship tab plots each run with its measures annotated, and the
summary downloads as JSON. Truth: :func:`workbench.experiments.manoeuvres.measure`
on the same run, read here from the session's plot history between the
manoeuvre's start and its duration (the page paused first so the history
holds it); the annotated values (exact in the SVG's data attributes, 3
digits in its labels) and the downloaded ones equal it to 1e-9 relative.
"""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from workbench.bench.browser import open_tab, type_value, wait_for
from workbench.experiments import manoeuvres


pytestmark = pytest.mark.browser


def _run(page, session, scenario: str, name: str, warp: float):
    """Set ``scenario`` up as a user would, run it at ``warp`` until measured, pause; the truth."""
    session.controls.scenario.value = scenario  # the dropdown, set as the page would
    open_tab(page, "Run")
    page.get_by_role("button", name="Set up / reset to scenario").click()
    wait_for(lambda: session.manoeuvre is not None and session.manoeuvre[0] == name, 15)
    start = session.manoeuvre[1]
    type_value(page, session.controls.warp, warp)
    open_tab(page, "Ship")
    view = session.page.manoeuvre_view

    def measured_then_paused() -> bool:
        # Paused from the server side the moment the measures are done: a click through the page
        # lands seconds later on a loaded machine, hundreds of simulated seconds on at this warp,
        # and the truth below is read from the plot history, which keeps only its window.
        if view.report is not None and view.report.done and view.report.name == name:
            session.pause()
            return True
        return False

    wait_for(measured_then_paused, 120)
    wait_for(lambda: not session.running, 15)
    duration = manoeuvres.duration_for(name, session.params)
    with session.lock:
        h = session.live.history
        t = h.column("t").copy()
        assert t[0] <= start + 1.5 * session.dt, "the run's start left the history"
        end = int(np.searchsorted(t, start + duration + session.dt, side="right"))
        cols = {k: np.array(h.column(k, 0, end), dtype=float) for k in ("psi", "r", "delta_cmd", "north", "east")}
    traj = SimpleNamespace(t=t[:end] - t[0], **cols)
    return manoeuvres.measure(name, traj, session.vessel.particulars)


def _attributes(page, selector: str, names) -> dict:
    svg = page.locator(selector).first
    svg.wait_for(timeout=15000)
    return {n: float(svg.get_attribute(f"data-{n}")) for n in names}


def test_zigzag_and_turning_plots_annotate_the_core_measures_and_the_summary_downloads(page_720, shots):
    page, session = page_720
    zz = _run(page, session, "10/10 zigzag", "zigzag10", 200)
    open_tab(page, "Ship")
    shown = _attributes(page, "svg.zigzag-plot", ("first-overshoot", "second-overshoot", "second-execute",
                                                  "third-execute"))
    assert shown["first-overshoot"] == pytest.approx(zz.first_overshoot_deg, rel=1e-9)
    assert shown["second-overshoot"] == pytest.approx(zz.second_overshoot_deg, rel=1e-9)
    assert shown["second-execute"] == pytest.approx(zz.time_to_second_execute_s, rel=1e-9)
    assert shown["third-execute"] == pytest.approx(zz.time_to_third_execute_s, rel=1e-9)
    labels = page.locator("svg.zigzag-plot").first.inner_html()
    for text in (f"1st overshoot {zz.first_overshoot_deg:.3g}°", f"2nd overshoot {zz.second_overshoot_deg:.3g}°",
                 f"2nd execute {zz.time_to_second_execute_s:.3g} s", f"3rd execute {zz.time_to_third_execute_s:.3g} s"):
        assert text in labels
    page.locator("svg.zigzag-plot").first.scroll_into_view_if_needed()
    page.screenshot(path=str(shots / "manoeuvre-zigzag-plot.png"))
    # Kept, the zigzag is drawn dashed over the plot.
    page.get_by_role("button", name="Keep this zigzag").click()
    page.locator("svg.zigzag-plot .kept-zigzag").first.wait_for(state="attached", timeout=15000)

    open_tab(page, "Run")
    page.get_by_role("button", name="Run").click()
    wait_for(lambda: session.running, 15)
    turn = _run(page, session, "turning circle", "turning", 200)
    open_tab(page, "Ship")
    shown = _attributes(page, "svg.turning-plot", ("advance-m", "transfer-m", "tactical-diameter-m", "length-m"))
    length = session.vessel.particulars.length_m
    assert shown["length-m"] == length
    assert shown["advance-m"] == pytest.approx(turn.advance_m, rel=1e-9)
    assert shown["transfer-m"] == pytest.approx(turn.transfer_m, rel=1e-9)
    assert shown["tactical-diameter-m"] == pytest.approx(turn.tactical_diameter_m, rel=1e-9)
    labels = page.locator("svg.turning-plot").first.inner_html()
    assert f"advance {turn.advance_m / length:.3g} L ({turn.advance_m:.4g} m)" in labels
    assert f"tactical diameter {turn.tactical_diameter_m / length:.3g} L" in labels
    page.locator("svg.turning-plot").first.scroll_into_view_if_needed()
    page.screenshot(path=str(shots / "manoeuvre-turning-plot.png"))

    with page.expect_download() as download:
        page.get_by_role("button", name="Download IMO summary (JSON)").click()
    summary = json.loads(open(download.value.path(), encoding="utf-8").read())
    cargo = summary["vessels"]["cargo"]
    assert cargo["length_m"] == length
    got_zz = cargo["manoeuvres"]["zigzag10"]["measures"]
    assert got_zz["first_overshoot_deg"] == pytest.approx(zz.first_overshoot_deg, rel=1e-9)
    assert got_zz["second_overshoot_deg"] == pytest.approx(zz.second_overshoot_deg, rel=1e-9)
    got_turn = cargo["manoeuvres"]["turning"]
    assert got_turn["measures"]["advance_m"] == pytest.approx(turn.advance_m, rel=1e-9)
    assert got_turn["measures"]["tactical_diameter_m"] == pytest.approx(turn.tactical_diameter_m, rel=1e-9)
    verdicts = {c["name"]: c["passed"] for c in got_turn["criteria"]}
    assert verdicts == {c.name: c.passed for c in turn.criteria}
