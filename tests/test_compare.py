"""Monte Carlo comparison (workbench.studies.compare) on a tiny grid."""

import json
import math

import numpy as np
import pytest

from workbench.studies import compare
from workbench.errors import InvalidParametersError
from workbench.identification.quality.loop_bound import crb_closed_loop_exact
from workbench.ship.vessels import PATROL


def test_tiny_grid_scores_against_truth_and_the_exact_bound(tmp_path):
    result = compare.run_comparison(vessels=("patrol",), noise_deg=(0.0, 0.1), excitations=("multisine",),
                                    seeds=1, methods=("svf-ls", "output-error"), outliers=(0.0,),
                                    duration_scale=0.1)
    json.dumps(result)  # JSON-ready
    assert result["settings"]["train_fraction"] == compare.TRAIN_FRACTION
    clean, noisy = sorted(result["cases"], key=lambda c: c["noise_deg"])
    # noise-free: both methods exact to 0.01 %, no bound and no ratio
    for m in ("svf-ls", "output-error"):
        assert max(clean["methods"][m]["rmse_percent"].values()) < 0.01
        assert all(v is None for v in clean["methods"][m]["rmse_over_crb"].values())
    # the bound is the exact closed-loop one over the same first 60 % the methods fit on
    traj, _ = compare._simulate("patrol", "multisine", 0.1, 0.0, 0, noisy["duration_s"])
    n = round(compare.TRAIN_FRACTION * len(traj))
    sigma = np.deg2rad(0.1)
    std = crb_closed_loop_exact(PATROL, traj.t[:n], traj.psi_set[:n], sigma, sigma, train_fraction=1.0)
    oe = noisy["methods"]["output-error"]
    for k in ("K", "T1", "T2", "T3"):
        assert noisy["crb_percent"][k] == pytest.approx(100 * std[k] / abs(getattr(PATROL, k)), rel=1e-9)
        assert oe["rmse_over_crb"][k] == pytest.approx(oe["rmse_percent"][k] / noisy["crb_percent"][k], rel=1e-9)
    assert oe["n"] == 1 and oe["failures"] == 0 and oe["structures"] == {"second-order": 1}
    # one log of the default method: its K error within 4 bound standard deviations
    assert oe["rmse_over_crb"]["K"] < 4.0
    table = compare.format_table(result)
    assert "output-error" in table and "CRB" in table and "first 60 % train" in table
    path = tmp_path / "plot.html"
    compare.write_plot(result, path)
    text = path.read_text()
    assert text.startswith("<!doctype html>") and "<svg" in text and "polyline" in text


@pytest.mark.parametrize("seeds, text", [(0, "got 0"), (-3, "got -3"), (range(0), "got 0"), (range(-3), "got -3"),
                                         ([1, -2], "non-negative"), ([], "non-negative"), ("abc", "non-negative"),
                                         (2.5, "positive count")])
def test_bad_seeds_are_refused_with_one_line(seeds, text):
    with pytest.raises(InvalidParametersError, match=text) as info:
        compare.comparison_grid(seeds=seeds)
    assert "\n" not in str(info.value)


def test_seeds_as_a_count_or_a_list():
    assert compare.comparison_grid(seeds=3)["seeds"] == [0, 1, 2]
    assert compare.comparison_grid(seeds=[4, 7])["seeds"] == [4, 7]
    assert compare.comparison_grid(seeds=5, quick=True)["seeds"] == [0, 1]


def test_cli_seeds_zero_is_an_error_line_not_a_traceback():
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "workbench", "compare", "--quick", "--seeds", "-3"],
                         capture_output=True, text=True)
    assert out.returncode == 2 and out.stderr.strip().splitlines() == [
        "error: the number of seeds must be a positive integer, got -3"]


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
    from workbench.ship.vessels import CARGO

    T = CARGO.T1 + CARGO.T2 - CARGO.T3
    res = IdentificationResult(method="first-order", model=FirstOrderModel(1.1 * CARGO.K / T, 1.0 / T))
    err = compare._relative_errors(res, CARGO)
    assert err[0] == pytest.approx(10.0) and err[4] == pytest.approx(0.0, abs=1e-9)
    assert all(math.isnan(e) for e in err[1:4])
