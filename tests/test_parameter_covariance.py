"""The identification result's covariance of (K, T1, T2, T3) and the frequency band drawn from it.

Truths: the covariance's diagonal is the square of the standard errors the same fit reports (one
computation, not two); the JSON keeps every field it had and adds the matrix; the delta-method
band of ln G(jω) equals the 2.5 / 97.5 % quantiles of |G| and ∠G over draws from N(θ̂, Σ) (a second
method) to 5 % of its half-width where the propagation is nearly linear; and, over noise seeds,
the true ship's |G(jω)| lies inside the band at the nominal rate within the 99 % binomial band —
which the band of the standard errors taken as independent (what the result carried before)
exceeds: it covers the truth far more often than it says.
"""

import json

import numpy as np
import pytest
from scipy import stats

from workbench.experiments import excitation
from workbench.identification import identify
from workbench.identification.assembly import finish
from workbench.identification.models.structures import SecondOrderModel
from workbench.identification.quality import frequency as fq
from workbench.identification.quality.uncertainty import Z95
from workbench.identification.result import Estimate, Intervals
from workbench.ship.sensors import SensorModel
from workbench.ship.vessels import CARGO, PATROL
from workbench.simulation import run as simulation

NAMES = fq.PARAMETER_NAMES
#: The 50 % band's ±z (the level at which a band that is too wide shows at 20 seeds).
Z50 = stats.norm.ppf(0.75)


@pytest.fixture(scope="module")
def patrol_result():
    exc = excitation.from_name("multisine", PATROL, seed=1)
    log = simulation.run(PATROL, exc, 300.0, 0.05, sensor=SensorModel(0.2, 0.1, seed=11))[1]
    return identify(log, "output-error")


@pytest.mark.parametrize("method", ["output-error", "first-order", "svf-iv"])
def test_the_covariance_diagonal_is_the_square_of_the_standard_errors(method, patrol_result):
    if method == "output-error":
        result = patrol_result
    else:
        exc = excitation.from_name("multisine", PATROL, seed=1)
        noise = (0.2, 0.1) if method == "first-order" else (0.02, 0.02)  # the regression needs a cleaner log
        log = simulation.run(PATROL, exc, 300.0, 0.02, sensor=SensorModel(*noise, seed=11))[1]
        result = identify(log, method)
    cov = result.covariance
    assert cov is not None and cov.shape == (4, 4)
    np.testing.assert_allclose(cov, cov.T, rtol=1e-12, atol=0.0)
    assert np.all(np.linalg.eigvalsh(cov) >= -1e-12 * np.max(np.diag(cov)))
    determined = [k for k in NAMES if k in result.stderr]
    np.testing.assert_allclose(np.sqrt(np.diag(cov))[[NAMES.index(k) for k in determined]],
                               [result.stderr[k] for k in determined], rtol=1e-12)
    # Var(T) = gᵀΣg, g = ∂T/∂θ = [0, 1, 1, −1] for T = T1 + T2 − T3
    if method != "first-order":
        g = np.array([0.0, 1.0, 1.0, -1.0])
        assert np.sqrt(g @ cov @ g) == pytest.approx(result.stderr["T"], rel=1e-9)


def test_the_json_keeps_its_fields_and_adds_the_covariance(patrol_result):
    without = finish(patrol_result, Intervals(stderr={"K": patrol_result.stderr["K"]}))
    assert without.covariance is None  # new standard errors without their covariance drop the old one
    old, new = without.to_dict(), patrol_result.to_dict()
    assert old["covariance"] is None
    assert set(new) == set(old) and {k: new[k] for k in old if k != "covariance"} == {
        k: old[k] for k in old if k != "covariance"}
    block = json.loads(json.dumps(new))["covariance"]
    assert block["names"] == list(NAMES)
    np.testing.assert_array_equal(np.array(block["matrix"]), patrol_result.covariance)
    with pytest.raises(ValueError, match="4×4"):
        finish(Estimate("output-error", SecondOrderModel(0.1, 40.0, 5.0, 8.0)), Intervals(covariance=np.eye(3)))


def _correlated_covariance(scale):
    """σ of ``scale`` × (1 % of K and T1, 2 % of T2 and T3) with the correlations of an output-error fit of the cargo ship (T2 and T3 at
    0.987, K and T1 at 0.768; positive definite)."""
    sigma = scale * np.array([0.09 * 0.01, 45.0 * 0.01, 6.0 * 0.02, 10.0 * 0.02])
    corr = np.array([[1.0, 0.768, 0.222, 0.342], [0.768, 1.0, 0.68, 0.782],
                     [0.222, 0.68, 1.0, 0.987], [0.342, 0.782, 0.987, 1.0]])
    return corr * np.outer(sigma, sigma)


def test_the_delta_method_band_equals_draws_from_the_same_covariance():
    params = {k: getattr(CARGO, k) for k in NAMES}
    cov = _correlated_covariance(0.3)  # σ of 0.3–0.6 %: the propagation nearly linear
    omega = fq.omega_grid(params, points=60)
    ev = fq.evidence_of(params, cov, omega, draws=20_000, seed=5)
    # 20 000 draws: the 97.5 % quantile's standard error is 0.02 σ, 1 % of the 1.96 σ half-width
    for delta, sampled, centre, log in ((ev.magnitude_band, ev.sampled_magnitude_band, ev.magnitude, True),
                                        (ev.phase_band, ev.sampled_phase_band, ev.phase_deg, False)):
        f = np.log if log else (lambda x: x)
        for side in (0, 1):
            half_delta = np.abs(f(delta[side]) - f(centre))
            half_sampled = np.abs(f(sampled[side]) - f(centre))
            np.testing.assert_allclose(half_sampled, half_delta, rtol=0.05)
    # the cross terms matter: the same σ taken as independent give a band at least twice as wide somewhere
    diag = fq.evidence_of(params, np.diag(np.diag(cov)), omega, draws=10)
    ratio = np.log(diag.magnitude_band[1] / diag.magnitude_band[0]) / np.log(ev.magnitude_band[1] / ev.magnitude_band[0])
    assert np.all(ratio >= 1.0 - 1e-9) and ratio.max() > 2.0


def test_the_result_band_uses_its_covariance(patrol_result):
    omega = fq.omega_grid(patrol_result.params())
    ev = fq.frequency_evidence(patrol_result, omega)
    assert ev.source == "covariance"
    expected, _ = fq.linearised_band(patrol_result.params(), patrol_result.covariance, omega)
    for a, b in zip(ev.magnitude_band, expected):
        np.testing.assert_allclose(a, b, rtol=1e-12)


def test_the_true_magnitude_is_inside_the_band_at_the_nominal_rate_over_seeds():
    # the demo case's noise on the cargo ship, 20 min: the intervals are calibrated here
    seeds = 20
    true = {k: getattr(CARGO, k) for k in NAMES}
    omega = np.array([0.3, 1.0, 3.0]) / CARGO.T1
    g_true = np.abs(fq.response(true, omega))
    exc = excitation.from_name("multisine", CARGO, seed=1)
    hits = {(form, z): np.zeros(omega.size, dtype=int) for form in ("full", "independent") for z in (Z95, Z50)}
    for seed in range(seeds):
        log = simulation.run(CARGO, exc, 1200.0, 0.2, sensor=SensorModel(0.2, 0.1, seed=1000 + seed))[1]
        result = identify(log, "output-error")
        cov = result.covariance
        for form, sigma2 in (("full", cov), ("independent", np.diag(np.diag(cov)))):
            for z in (Z95, Z50):
                (lo, hi), _ = fq.linearised_band(result.params(), sigma2, omega, z)
                hits[form, z] += (lo <= g_true) & (g_true <= hi)
    print({f"{form} {2 * stats.norm.cdf(z) - 1:.0%}": h.tolist() for (form, z), h in hits.items()})
    for z in (Z95, Z50):
        level = 2 * stats.norm.cdf(z) - 1
        lo, hi = stats.binom.ppf([0.005, 0.995], seeds, level)
        assert np.all((lo <= hits["full", z]) & (hits["full", z] <= hi)), (level, hits["full", z], lo, hi)
    # the standard errors taken as independent over-cover: above the 50 % band's binomial range
    _, hi50 = stats.binom.ppf([0.005, 0.995], seeds, 0.5)
    assert np.any(hits["independent", Z50] > hi50), hits["independent", Z50]
