"""The Validation tab's Bode and pole–zero views in headless Chromium, after Identify.

Truths, computed here apart from the page: the core's frequency evidence
(:func:`workbench.identification.quality.frequency.frequency_evidence`) of the session's
own result on the same ω grid, and the true ship's response r/δ from
scipy.signal.freqs on the polynomials of the request's nominal parameters.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import signal

from support import identify_in_page
from workbench.identification.quality import frequency as fq

pytestmark = pytest.mark.browser


def _numbers(svg, name: str) -> np.ndarray:
    return np.array(json.loads(svg.get_attribute(f"data-{name}")), dtype=float)


def test_identified_bode_and_poles_are_drawn_with_their_band_beside_the_truth(workbench_page, shots):
    page, session, _ = workbench_page
    result, request = identify_in_page(page, session)
    assert request.nominal is not None  # the demo's data are simulated: the truth is drawn

    bode = page.locator("svg.identified-bode").first
    bode.wait_for(timeout=30_000)
    omega = _numbers(bode, "omega")
    expected = fq.frequency_evidence(result, omega)
    np.testing.assert_allclose(_numbers(bode, "magnitude"), expected.magnitude, rtol=1e-12)
    np.testing.assert_allclose(_numbers(bode, "phase"), expected.phase_deg, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(_numbers(bode, "magnitude-lo"), expected.magnitude_band[0], rtol=1e-12)
    np.testing.assert_allclose(_numbers(bode, "magnitude-hi"), expected.magnitude_band[1], rtol=1e-12)
    p = request.nominal
    _, h = signal.freqs([p.K * p.T3, p.K], [p.T1 * p.T2, p.T1 + p.T2, p.n1], worN=omega)
    np.testing.assert_allclose(_numbers(bode, "true-magnitude"), np.abs(h), rtol=1e-9)
    assert bode.locator("polygon.band-magnitude").count() == 1 and bode.locator("polyline.true-phase").count() == 1

    pz = page.locator("svg.identified-pole-zero").first
    pz.wait_for(timeout=10_000)
    poles = np.array(json.loads(pz.get_attribute("data-poles")))
    np.testing.assert_allclose(poles[:, 0] + 1j * poles[:, 1], expected.poles, rtol=1e-12)
    lo = np.array(json.loads(pz.get_attribute("data-pole-lo")))
    np.testing.assert_allclose(lo[:, 0], expected.pole_spread[0].real, rtol=1e-12)
    true_poles = np.array(json.loads(pz.get_attribute("data-true-poles")))
    np.testing.assert_allclose(np.sort(true_poles[:, 0]), np.sort(np.roots([p.T1 * p.T2, p.T1 + p.T2, p.n1]).real),
                               rtol=1e-9)
    assert pz.locator("path.identified-pole").count() == expected.poles.size
    assert pz.locator("line.pole-spread").count() == expected.poles.size
    page.get_by_text("Identified poles").first.wait_for(timeout=10_000)
    bode.scroll_into_view_if_needed()
    page.screenshot(path=str(shots / "validation-frequency.png"))
    pz.scroll_into_view_if_needed()
    page.screenshot(path=str(shots / "validation-pole-zero.png"))
