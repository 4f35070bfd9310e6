"""``assembly.finish``: the one step that builds a frozen result from its parts, in the order given."""

import dataclasses
import pickle

import pytest

from workbench.identification.assembly import finish
from workbench.identification.models.structures import SecondOrderModel
from workbench.identification.result import Estimate, Findings, FrozenDict, Intervals, PARAMETER_NAMES


def test_parts_join_in_order_and_the_result_is_frozen():
    estimate = Estimate("output-error", SecondOrderModel(0.1, 40.0, 5.0, 8.0), rudder_offset=0.001)
    fitted = Findings(settings={"sigma_heading": 1e-3, "input": "measured"}, warnings=("prepared",))
    spread = Intervals(settings={"covariance": "GN"}, warnings=("T2 is not identifiable",),
                       stderr={"K": 0.01}, ci95={"K": [0.08, 0.12]})
    limit = Intervals(leading=("SIGN OF K DISAGREES",), stderr={"K/T1": 1e-4}, ci95={"K/T1": [0.002, 0.003]},
                      determined=("K/T1", "T2", "T3"))
    checked = Findings(metrics={"heading_fit_percent": 97.0}, settings={"input": "command"}, warnings=("held-out",))
    res = finish(estimate, fitted, None, spread, limit, checked, runtime_s=1.5)
    assert res.warnings == ("SIGN OF K DISAGREES", "prepared", "T2 is not identifiable", "held-out")
    assert list(res.settings) == ["sigma_heading", "input", "covariance"] and res.settings["input"] == "command"
    assert res.stderr == {"K": 0.01, "K/T1": 1e-4} and res.ci95["K/T1"] == [0.002, 0.003]
    assert res.determined == ("K/T1", "T2", "T3") and res.runtime_s == 1.5
    # the parts are not changed, and neither can the result be
    assert fitted.settings["input"] == "measured" and spread.stderr == {"K": 0.01}
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.determined = PARAMETER_NAMES
    for mutate in (lambda: res.settings.update(x=1), lambda: res.stderr.pop("K"),
                   lambda: res.metrics.setdefault("x", 1), lambda: res.ci95.__setitem__("T", [0, 1])):
        with pytest.raises(TypeError, match="frozen"):
            mutate()
    assert isinstance(pickle.loads(pickle.dumps(res.settings)), FrozenDict)


def test_building_on_a_result_leaves_it_as_it_was_and_adds_the_verdict():
    first = finish(Estimate("first-order", SecondOrderModel(0.1, 40.0, 5.0, 8.0)),
                   Findings(metrics={"heading_fit_percent": 99.0, "noise_floor_deg": 0.01}))
    table = {"chosen": "second-order", "rows": []}
    auto = finish(first, Findings(warnings=("later caveat",)), method="auto", selection=table, verdict=True)
    assert first.method == "first-order" and first.warnings == () and "verdict" not in first.settings
    assert auto.method == "auto" and auto.warnings == ("later caveat",)
    assert auto.settings["verdict"] == auto.selection["verdict"] and auto.settings["verdict"].startswith("second-order")
    assert "verdict" not in table
