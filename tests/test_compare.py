"""Monte Carlo comparison (workbench.compare) on a tiny grid."""

import json
import math

import pytest

from workbench import compare


def test_tiny_grid_returns_finite_numbers_table_and_plot(tmp_path):
    result = compare.run_comparison(vessels=("patrol",), noise_deg=(0.0, 0.1), excitations=("multisine",),
                                    seeds=range(2), methods=("svf-ls", "output-error"), outliers=(0.0,),
                                    duration_scale=0.2)
    json.dumps(result)  # JSON-ready
    assert len(result["cases"]) == 2
    noisy = [c for c in result["cases"] if c["noise_deg"] > 0][0]
    assert all(v > 0 and math.isfinite(v) for v in noisy["crb_percent"].values())
    oe = noisy["methods"]["output-error"]
    assert oe["n"] == 2 and oe["failures"] == 0
    for key in ("bias_percent", "rmse_percent", "rmse_over_crb"):
        assert all(math.isfinite(v) for v in oe[key].values())
    assert oe["structures"] == {"second-order": 2}
    # the noise-free case: every method exact to 0.01 %, no CRB ratio
    clean = [c for c in result["cases"] if c["noise_deg"] == 0][0]
    for m in ("svf-ls", "output-error"):
        assert max(clean["methods"][m]["rmse_percent"].values()) < 0.01
        assert all(v is None for v in clean["methods"][m]["rmse_over_crb"].values())
    table = compare.format_table(result)
    assert "output-error" in table and "CRB" in table
    path = tmp_path / "plot.html"
    compare.write_plot(result, path)
    text = path.read_text()
    assert text.startswith("<!doctype html>") and "<svg" in text and "polyline" in text


def test_quick_grid_is_small():
    # the grid itself, not a run of it: two cases, two seeds, four methods, a quarter of the duration
    g = compare.comparison_grid(seeds=range(20), quick=True)
    assert g["vessels"] == ("patrol",) and g["noise_deg"] == (0.0, 0.1) and g["excitations"] == ("multisine",)
    assert g["outliers"] == (0.0,) and len(g["seeds"]) == 2 and g["duration_scale"] == 0.25
    assert g["methods"] == ["svf-ls", "svf-iv", "output-error", "auto"]
    full = compare.comparison_grid()
    assert {"auto", "first-order", "nonlinear", "output-error"} <= set(full["methods"])


def test_first_order_structures_are_scored_on_k_and_t_only():
    from workbench.identification import IdentificationResult, FirstOrderModel
    from workbench.vessels import CARGO

    T = CARGO.T1 + CARGO.T2 - CARGO.T3
    res = IdentificationResult(method="first-order", model=FirstOrderModel(1.1 * CARGO.K / T, 1.0 / T))
    err = compare._relative_errors(res, CARGO)
    assert err[0] == pytest.approx(10.0) and err[4] == pytest.approx(0.0, abs=1e-9)
    assert all(math.isnan(e) for e in err[1:4])
