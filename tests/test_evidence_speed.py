"""Evidence computed the cheap way equals the evidence computed the plain way, within stated tolerances.

* The validation of a model fits its free run's start twice (whole record, training part) from
  one set of simulated sensitivity columns; the truth is two separate
  :func:`~workbench.identification.quality.validation.whole_record_run` calls, each simulating
  its own columns: equal to the last bit.
* The model-quality comparison of a long log (over ``LONG_LOG_SAMPLES``) fits the structures on the decimated log
  (:func:`~workbench.identification.quality.evidence.decimated_structures`); the truth is each
  structure identified alone at the full rate: every fit % within 0.25 points.
"""

from __future__ import annotations

import numpy as np
import pytest

from workbench.experiments import excitation
from workbench.identification import IdentifyOptions, identify
from workbench.identification.models.structures import FirstOrderModel, NonlinearModel, SecondOrderModel
from workbench.identification.quality import evidence
from workbench.identification.quality.evidence import STRUCTURE_METHODS, compare_structures
from workbench.identification.quality.validation import held_out_fit, validate, whole_record_run
from workbench.ship.vessels import CARGO
from workbench.simulation import run as simulation

#: Largest difference, in points of fit %, between a structure fitted on the decimated log and
#: fitted alone at the full rate, both scored at the full rate (0.03 seen on such logs).
FIT_TOLERANCE = 0.25


@pytest.fixture(scope="module")
def long_log():
    """25 min of the cargo ship at 20 Hz under a multisine and sensor noise: long enough to decimate."""
    exc = excitation.from_name("multisine", CARGO, seed=1)
    sensor = simulation.SensorModel(heading_sigma_deg=0.2, rudder_sigma_deg=0.1, seed=1)
    return simulation.run(CARGO, exc, 1500.0, dt=0.05, sensor=sensor)[1]


@pytest.mark.parametrize("model", [SecondOrderModel(0.09, 45.0, 6.0, 10.0, 0.001),
                                   NonlinearModel(0.002, 0.025, 3.0, -0.002)])
def test_validation_shares_its_columns_without_changing_a_bit(long_log, model):
    log = long_log
    t, psi, delta = log.t, log.heading, log.rudder
    n_train, window = int(0.6 * len(log)), 40
    checked = validate(model, t, psi, delta, n_train, window=window)
    whole, start = whole_record_run(model, t, psi, delta, window)
    held = whole_record_run(model, t, psi, delta, window, fit_samples=n_train, fit_offset=False)[0]
    meas = psi[n_train:]
    fit = 100.0 * (1.0 - np.linalg.norm(meas - held[n_train:]) / np.linalg.norm(meas - np.mean(meas)))
    assert np.array_equal(checked.overlay.heading_predicted, whole)
    assert checked.settings["whole_run_start"] == start
    assert checked.metrics["heading_fit_percent"] == held_out_fit(model, t, psi, delta, n_train, window)
    assert checked.metrics["heading_fit_percent"] == pytest.approx(fit, abs=1e-9)
    # the held-out run keeps the model's rudder offset: a different run from the whole-record one
    assert not np.allclose(held, whole, rtol=0, atol=1e-9)


def test_long_log_structures_fitted_decimated_score_like_full_rate_fits(long_log, monkeypatch):
    monkeypatch.setattr(evidence, "LONG_LOG_SAMPLES", len(long_log) - 1)  # this log counts as long
    names = ("first-order", "nonlinear", "second-order")
    progress = []
    rows = compare_structures(long_log, IdentifyOptions(), names, progress=lambda done, total: progress.append(
        (done, total)))
    assert [r["structure"] for r in rows] == list(names)
    assert progress[0] == (0, 3) and progress[-1] == (3, 3)
    assert all(a[0] <= b[0] for a, b in zip(progress, progress[1:]))
    for row in rows:
        q = row["decimated_by"]
        assert q > 1
        assert row["t"].size == -(-len(long_log) // q)  # every q-th instant of the log
        alone = identify(long_log, STRUCTURE_METHODS[row["structure"]])
        assert row["fit_percent"] == pytest.approx(alone.metrics["heading_fit_percent"], abs=FIT_TOLERANCE)


def test_long_log_keeps_the_known_result_and_its_own_fit(long_log, monkeypatch):
    monkeypatch.setattr(evidence, "LONG_LOG_SAMPLES", len(long_log) - 1)
    known = identify(long_log, "output-error")
    rows = compare_structures(long_log, IdentifyOptions(), ("first-order", "second-order"), known=known)
    second = rows[1]
    assert second["result"] is known
    assert second["fit_percent"] == known.metrics["heading_fit_percent"]
    assert second["t"].size == len(long_log)
    assert rows[0]["decimated_by"] > 1
    monkeypatch.setattr(evidence, "LONG_LOG_SAMPLES", len(long_log))  # not long: each fitted alone, as before
    alone = compare_structures(long_log, IdentifyOptions(), ("first-order",))[0]
    assert "decimated_by" not in alone and alone["t"].size == len(long_log)
    assert alone["fit_percent"] == identify(long_log, "first-order").metrics["heading_fit_percent"]


def test_the_bode_band_drawn_after_the_result_is_the_one_computed_with_it(session):
    """The page's Bode and pole–zero views come after the table and overlay, computed on the job's
    thread; the truth is the same evidence computed here from the session's result: the same SVG."""
    from support import finish_job, run_ticks
    from workbench.app.state import jobs, results
    from workbench.app.views import validation_frequency as vf

    session.controls.warp.value = 200
    run_ticks(session, 40)
    request = jobs.request_for(session.live, session.settings, None)
    assert session.job.start(request)
    finish_job(session, timeout=120)
    view = session.page.validation
    assert session.result is not None and "Done" in session.controls.identify_status.content
    later = view._later  # the table and overlay went up first: the views say they are coming
    assert later is not None and view.frequency.shown is None
    assert "computing" in view.frequency.caption.content
    assert later.wait(60)
    run_ticks(session, 1)
    ev, truth = results.frequency_pair(session.result, request.nominal)
    assert truth is not None and view.frequency.shown is not None
    assert view.frequency.bode.content == vf.bode_svg(ev, truth)
    assert view.frequency.pole_zero.content == vf.pole_zero_svg(ev, truth)
    assert view.frequency.caption.content == vf.frequency_caption(ev, truth)
    assert view._later is None


@pytest.mark.parametrize("model", [SecondOrderModel(0.09, 45.0, 6.0, 10.0, 0.001),
                                   FirstOrderModel(0.002, 0.025, -0.002)])
def test_runs_of_one_filtered_rudder_equal_fresh_simulations_bit_for_bit(long_log, model):
    """Every start and offset from one filtering of the rudder, against a fresh simulation of each:
    nothing of one run leaks into the next."""
    from dataclasses import replace

    t, delta = long_log.t, long_log.rudder
    runs = model.free_runs(t, delta)
    for psi0, r0, r_dot0, offset in ((0.1, 0.0, 0.0, 0.0), (0.0, 0.003, -1e-4, 0.01), (-0.2, -0.001, 2e-5, -0.004)):
        fresh = replace(model, rudder_offset=offset).heading(t, delta, psi0, r0, r_dot0)
        assert np.array_equal(runs(psi0, r0, r_dot0, offset), fresh)
        assert fresh[0] == pytest.approx(psi0, abs=1e-12)
