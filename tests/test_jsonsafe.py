"""Strict JSON: what json.loads with NaN/Infinity forbidden accepts, and every replaced value accounted for."""

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench.data.jsonsafe import NON_FINITE_KEY, dumps, to_jsonable


def strict_loads(text):
    def refuse(constant):
        raise AssertionError(f"{constant} in JSON")
    return json.loads(text, parse_constant=refuse)


def test_non_finite_values_become_null_with_where_and_what():
    result = {"K": 0.09, "ci95": {"T2": (1.0, np.inf), "T3": [-np.inf, np.nan]},
              "metrics": {"fit": np.float64("nan")}, "theta": np.array([1.0, np.nan])}
    back = strict_loads(dumps(result))
    assert back["K"] == 0.09 and back["ci95"]["T2"] == [1.0, None] and back["ci95"]["T3"] == [None, None]
    assert back["metrics"]["fit"] is None and back["theta"] == [1.0, None]
    assert back[NON_FINITE_KEY] == {"ci95.T2[1]": "Infinity", "ci95.T3[0]": "-Infinity", "ci95.T3[1]": "NaN",
                                    "metrics.fit": "NaN", "theta[1]": "NaN"}


def test_finite_results_are_unchanged_and_carry_no_report():
    result = {"n": np.int64(3), "ok": np.bool_(True), "x": np.float32(0.5), "path": Path("/a/b.csv"),
              "names": ("a", "b"), "none": None}
    back = strict_loads(dumps(result))
    assert back == {"n": 3, "ok": True, "x": 0.5, "path": "/a/b.csv", "names": ["a", "b"], "none": None}


def test_objects_with_to_dict_and_dataclasses_are_converted():
    @dataclass
    class Interval:
        lo: float
        hi: float

    class Result:
        def to_dict(self):
            return {"K": float("nan"), "ci": Interval(0.0, math.inf)}

    value, replaced = to_jsonable([Result()])
    assert value == [{"K": None, "ci": {"lo": 0.0, "hi": None}}]
    assert replaced == {"[0].K": "NaN", "[0].ci.hi": "Infinity"}


def test_a_bare_non_finite_value_is_null():
    assert dumps(float("nan")) == "null" and to_jsonable(math.inf) == (None, {"value": "Infinity"})


json_leaves = st.one_of(st.floats(), st.integers(), st.text(max_size=5), st.none(), st.booleans())
json_trees = st.recursive(json_leaves, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=3), inner, max_size=4)), max_leaves=20)


@settings(max_examples=100, deadline=None, derandomize=True, database=None)
@given(json_trees)
def test_any_tree_gives_strict_json_that_matches_it_where_finite(tree):
    back = strict_loads(dumps({"root": tree}))

    def same(a, b):
        if isinstance(a, float) and not math.isfinite(a):
            return b is None
        if isinstance(a, list):
            return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
        if isinstance(a, dict):
            return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
        return a == b

    assert same(tree, back["root"])


@pytest.mark.parametrize("text", ["NaN", "Infinity", "-Infinity"])
def test_strict_loads_really_refuses_what_json_dumps_writes(text):
    with pytest.raises(AssertionError):
        strict_loads(f'{{"x": {text}}}')
