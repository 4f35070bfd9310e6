"""The evidence controls of a session without a browser: refusals say why and leave the tab usable.

Truths: the core's binomial band, and the run count the check was asked for.
"""

import time

from support import finish_job

from workbench.identification.quality.evidence import binomial_band


def _wait(session, timeout=120.0):
    deadline = time.monotonic() + timeout
    while session.evidence.job.running and time.monotonic() < deadline:
        time.sleep(0.05)
    session.tick()


def test_a_bad_run_count_is_refused_with_its_reason_and_a_good_one_runs(session):
    view = session.evidence.view
    assert view.coverage.disabled and view.quality.disabled  # nothing to check yet
    session.configure(heading_noise_deg=0.05)
    session.advance(4000)
    session.configure(method="first-order")
    assert session.start_identification()
    finish_job(session, 60)
    assert session.evidence.last is not None and not view.coverage.disabled
    for bad, reason in ((0, "1 to 200 runs"), (2.5, "whole number"), (float("nan"), "whole number")):
        assert not session.evidence.start_coverage(bad)
        session.tick()
        assert reason in view.status.content, view.status.content
    assert session.evidence.start_coverage(3)
    _wait(session)
    lo, hi = binomial_band(3)
    assert f"in {lo}–{hi} of 3 runs" in view.coverage_table.content
    assert "| K |" in view.coverage_table.content and "/ 3 |" in view.coverage_table.content
    assert not view.coverage.disabled  # ready for another check
