"""One verdict: the page's results table and the command line say the same thing about a fit.

Truth: the command line's own text for the same log (``identify`` prints the verdict line), so the
page cannot tell a user to trust intervals the command line calls untrustworthy, or the reverse.
"""

from __future__ import annotations

from workbench.app.state.results import results_markdown
from workbench.app.state.text import escape_markdown
from workbench.cli.studies import format_identification
from workbench.experiments import excitation
from workbench.identification import identify
from workbench.ship.sensors import SensorModel
from workbench.ship.vessels import PATROL
from workbench.simulation import run as simulation


def test_the_page_and_the_command_line_print_the_same_verdict():
    sensor = SensorModel(heading_sigma_deg=0.05, rudder_sigma_deg=0.1, seed=2)
    _, log = simulation.run(PATROL, excitation.from_name("multisine", PATROL, seed=2), 300.0, dt=0.02,
                            sensor=sensor)
    result = identify(log)
    verdict = result.settings["verdict"]
    out = result.to_dict()
    out["log"] = {"path": "x.csv", "samples": len(log), "dt_s": log.dt}
    assert f"verdict: {verdict}" in format_identification(out)
    page = results_markdown(result, PATROL, {}, "a recording", len(log))
    assert f"**Verdict:** {escape_markdown(verdict)}" in page
