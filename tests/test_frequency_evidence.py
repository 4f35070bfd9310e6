"""The identified model's Bode data and poles with their band (workbench.identification.quality.frequency).

Truths: scipy.signal.freqs on the model's own python-control system ψ/δ (times jω
for r/δ), the true ship's response inside the band of a near noise-free output-error
identification, a band that narrows tenfold with σ (first-order propagation), the
95 % intervals read as ±1.96 σ giving the same band as the standard errors, and
numpy's roots of the true denominator inside the poles' spread.
"""

import numpy as np
import pytest
from scipy import signal

from workbench.identification.models.structures import SecondOrderModel
from workbench.identification.quality import frequency as fq
from workbench.identification.quality.uncertainty import Z95
from workbench.identification.result import IdentificationResult

MODEL = SecondOrderModel(K=0.09, T1=45.0, T2=6.0, T3=10.0)
SIGMA = {"K": 0.004, "T1": 3.0, "T2": 0.8, "T3": 1.2}


def _result(**kw):
    return IdentificationResult(method="output-error", model=MODEL, **kw)


def test_magnitude_and_phase_are_scipy_freqs_of_the_models_own_system():
    omega = fq.omega_grid(MODEL.params())
    ev = fq.frequency_evidence(_result(stderr=SIGMA), omega)
    tf = MODEL.to_control()  # ψ/δ = (r/δ)/s
    _, h = signal.freqs(tf.num[0][0], tf.den[0][0], worN=omega)
    g = 1j * omega * h
    np.testing.assert_allclose(ev.magnitude, np.abs(g), rtol=1e-9, atol=0.0)
    wrapped = np.angle(np.exp(1j * np.deg2rad(ev.phase_deg - np.rad2deg(np.angle(g)))))
    np.testing.assert_allclose(wrapped, 0.0, atol=1e-9)
    assert ev.phase_deg[0] == pytest.approx(0.0, abs=1.0) and ev.phase_deg[-1] == pytest.approx(-90.0, abs=1.0)
    np.testing.assert_allclose(np.sort(ev.poles.real), [-1 / 6.0, -1 / 45.0], rtol=1e-12)
    np.testing.assert_allclose(ev.zeros, [-0.1], rtol=1e-12)


def test_band_narrows_with_the_covariance_and_intervals_give_the_stderr_band():
    omega = fq.omega_grid(MODEL.params())
    cov = np.diag([SIGMA[k] ** 2 for k in fq.PARAMETER_NAMES])
    wide = fq.frequency_evidence(_result(), omega, covariance=cov)
    narrow = fq.frequency_evidence(_result(), omega, covariance=0.01 * cov)
    w_wide = wide.magnitude_band[1] - wide.magnitude_band[0]
    w_narrow = narrow.magnitude_band[1] - narrow.magnitude_band[0]
    assert np.all(w_narrow < w_wide)
    # σ/10: a tenfold narrower band where the propagation is nearly linear
    assert np.median(w_narrow / w_wide) == pytest.approx(0.1, abs=0.02)
    from_stderr = fq.frequency_evidence(_result(stderr=SIGMA), omega)
    ci95 = {k: [v - Z95 * SIGMA[k], v + Z95 * SIGMA[k]] for k, v in MODEL.params().items()}
    from_ci = fq.frequency_evidence(_result(ci95=ci95), omega)
    assert from_stderr.source == "stderr" and from_ci.source == "ci95"
    for a, b in zip(from_stderr.magnitude_band, from_ci.magnitude_band):
        np.testing.assert_allclose(a, b, rtol=1e-9)
    np.testing.assert_allclose(from_stderr.magnitude_band[0], wide.magnitude_band[0], rtol=1e-9)
    bare = fq.frequency_evidence(_result(), omega)
    assert bare.magnitude_band is None and bare.pole_spread is None and "no intervals" in bare.source
    unbounded = fq.frequency_evidence(_result(stderr={**SIGMA, "T1": float("inf")}), omega)
    assert unbounded.magnitude_band is None and "unbounded" in unbounded.source


def test_band_holds_the_true_ship_on_a_near_noise_free_identification():
    from workbench.experiments import excitation
    from workbench.identification import IdentifyOptions, OutputErrorOptions, identify
    from workbench.ship.sensors import SensorModel
    from workbench.ship.vessels import PATROL
    from workbench.simulation import run as simulation

    exc = excitation.from_name("multisine", PATROL, seed=1)
    log = simulation.run(PATROL, exc, 120.0, 0.02, sensor=SensorModel(0.02, 0.02, seed=501))[1]
    result = identify(log, "output-error", IdentifyOptions(output_error=OutputErrorOptions(starts=2)))
    true = {k: getattr(PATROL, k) for k in fq.PARAMETER_NAMES}
    omega = fq.omega_grid(true, result.params())
    ev = fq.frequency_evidence(result, omega)
    g_true = fq.response(true, omega)
    lo, hi = ev.magnitude_band
    assert np.all((lo <= np.abs(g_true)) & (np.abs(g_true) <= hi))
    lo, hi = ev.phase_band
    assert np.all((lo <= fq.phase_deg(g_true)) & (fq.phase_deg(g_true) <= hi))
    true_poles = np.sort(np.roots([PATROL.T1 * PATROL.T2, PATROL.T1 + PATROL.T2, 1.0]).real)
    p_lo, p_hi = ev.pole_spread
    assert np.all((p_lo.real <= true_poles) & (true_poles <= p_hi.real)), (p_lo, true_poles, p_hi)
    assert ev.zero_spread[0].real <= -1.0 / PATROL.T3 <= ev.zero_spread[1].real


def test_a_model_that_is_not_finite_is_refused():
    with pytest.raises(ValueError, match="not finite"):
        fq.evidence_of({"K": 0.1, "T1": float("inf"), "T2": 1.0, "T3": 0.0}, None)
