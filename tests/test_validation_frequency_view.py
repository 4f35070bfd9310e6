"""The Validation tab's Bode and pole–zero SVGs (workbench.app.views.validation_frequency) without a browser.

Truths: the evidence the SVG is drawn from, read back from its data-* attributes; an
uploaded log (no true ship) draws no true curve, a result without intervals no band;
the view refuses a model that is not finite with a message and leaves nothing stale.
"""

import json
import re
import types

import numpy as np

from workbench.app.views import validation_frequency as vf
from workbench.identification.models.structures import SecondOrderModel
from workbench.identification.quality import frequency as fq
from workbench.identification.result import IdentificationResult

MODEL = SecondOrderModel(K=0.09, T1=45.0, T2=6.0, T3=10.0)


def _attr(svg: str, name: str):
    return json.loads(re.search(rf"data-{name}='([^']*)'", svg).group(1))


def test_svg_carries_the_evidence_and_draws_no_truth_or_band_it_does_not_have():
    result = IdentificationResult("output-error", MODEL, stderr={"K": 0.004, "T1": 3.0, "T2": 0.8, "T3": 1.2})
    ev = fq.frequency_evidence(result)
    svg = vf.bode_svg(ev)
    np.testing.assert_allclose(_attr(svg, "magnitude-hi"), ev.magnitude_band[1], rtol=1e-15)
    assert "band-magnitude" in svg and "data-true-magnitude" not in svg and "true-phase" not in svg
    bare = fq.frequency_evidence(IdentificationResult("kempf", MODEL))
    svg = vf.bode_svg(bare, fq.evidence_of(MODEL.params(), None, bare.omega))
    assert "<polygon" not in svg and "true-magnitude" in svg
    pz = vf.pole_zero_svg(bare)
    assert pz.count('class="identified-pole"') == 2 and "pole-spread" not in pz
    assert "no intervals" in vf.frequency_caption(bare, None)


class _Gui:
    def add_markdown(self, content):
        return types.SimpleNamespace(content=content)

    add_html = add_markdown


class _Container:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def test_view_says_why_it_draws_nothing_for_a_model_that_is_not_finite():
    view = vf.FrequencyView(_Gui(), _Container())
    view.show(IdentificationResult("output-error", MODEL), None)
    assert view.bode.content.startswith("<svg") and view.shown is not None
    view.show(IdentificationResult("output-error", SecondOrderModel(K=0.09, T1=float("inf"), T2=6.0, T3=0.0)), None)
    assert "not finite" in view.caption.content and view.bode.content == "" and view.shown is None


def test_caption_says_whether_the_band_has_the_covariance_or_independent_errors():
    stderr = {"K": 0.004, "T1": 3.0, "T2": 0.8, "T3": 1.2}
    cov = np.diag([v ** 2 for v in stderr.values()])
    cov[2, 3] = cov[3, 2] = 0.9 * 0.8 * 1.2
    with_cov = fq.frequency_evidence(IdentificationResult("output-error", MODEL, stderr=stderr, covariance=cov))
    only_errors = fq.frequency_evidence(IdentificationResult("output-error", MODEL, stderr=stderr))
    assert with_cov.source == "covariance" and only_errors.source == "stderr"
    assert "covariance of K, T1, T2, T3" in vf.frequency_caption(with_cov, None)
    assert "taken as independent" in vf.frequency_caption(only_errors, None)
