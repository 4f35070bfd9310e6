"""Pure helpers behind the page: axis units, slider steps, result digits, noise floor, views' numbers.

Truths: hand-counted indices; powers of ten; the presets' printed values;
the RMS of white noise; the pole positions the SVG is drawn from.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from workbench.app.controls.panel import LOG_OMEGA0, exact_step, omega0_text, slider_range
from workbench.app.views.observer import truth_range
from workbench.observers.tuning import detail_span
from workbench.app.views.plots import decimate_index, engineering_exponent, unit_label
from workbench.app.state.results import significant_digits
from workbench.data.metrics import noise_floor_fit
from workbench.app.state.scenarios import DEFAULT_SCENARIO, SCENARIOS
from workbench.app.views.teaching import modes_markdown, pole_zero_svg
from workbench.experiments.excitation import NAMES
from workbench.ship.autopilot import closed_loop_poles
from workbench.ship.vessels import CARGO, PRESETS


def test_decimation_is_bounded_and_ends_at_the_newest_sample():
    for n in (1, 2, 699, 700, 701, 30_000):
        idx = decimate_index(n, 700)
        assert len(idx) <= 700 and idx[-1] == n - 1 and np.all(np.diff(idx) > 0)


def test_axis_exponent_reads_one_to_999_and_does_not_flicker():
    assert engineering_exponent([np.array([0.0, 2e-4])]) == -6  # 200 × 10⁻⁶
    assert engineering_exponent([np.array([2e-3])]) == -3       # 2 × 10⁻³, never "2,000 × 1e-6"
    assert engineering_exponent([np.array([3.0, np.nan])]) == 0
    assert engineering_exponent([np.array([5e-7])], current=-6) == -6  # 0.5 × 10⁻⁶ still reads well
    assert engineering_exponent([np.array([2e-3])], current=-6) == -3
    assert unit_label("deg/s³", -6) == "10⁻⁶ deg/s³" and unit_label("deg", 0) == "deg"


def test_preset_values_lie_on_their_slider_grid_unrounded():
    for p in PRESETS.values():
        for field in ("K", "T1", "T2", "T3", "T_m", "k_p"):
            value = getattr(p, field)
            lo, hi, step = slider_range(field, value)
            assert lo <= value <= hi
            assert abs(round(value / step) * step - value) < 1e-9 * abs(value), (p.name, field, step)
            if field != "k_p":  # ends that read well under the slider: 0.2 … 11, not 0.20875 … 10.4375
                assert float(f"{lo:.1g}") == lo and float(f"{hi:.2g}") == hi, (p.name, field, lo, hi)
    assert exact_step(2.0875) == pytest.approx(1e-4)  # the patrol boat's T1, not 2.09
    assert exact_step(45.0) == 1.0


def test_log_omega0_slider_covers_every_preset_need_and_says_the_lag():
    assert 10 ** LOG_OMEGA0[0] <= 0.05 and 10 ** LOG_OMEGA0[1] >= 100  # cargo under noise … patrol noise-free
    assert "ω0 = **1 rad/s**" in omega0_text(0.0) and "4/ω0 = 4 s" in omega0_text(0.0)
    assert detail_span(1.0, 600.0) == pytest.approx(120.0) and detail_span(45.0, 600.0) == pytest.approx(2.667, 1e-3)


def test_truth_range_covers_the_truth_with_margin():
    lo, hi = truth_range(np.array([-1.0, 3.0, np.nan]))
    assert lo < -1.0 and hi > 3.0 and hi - lo == pytest.approx(6.0)
    assert truth_range(np.array([np.nan])) is None


def test_result_digits_follow_the_interval():
    assert significant_digits(0.09003, (0.08963, 0.09043)) == 3   # ±4e-4 → 0.0900
    assert significant_digits(0.09003, (0.08993, 0.09013)) == 4   # ±1.0e-4 → 0.09003
    assert significant_digits(45.17, (43.97, 46.37)) == 3         # ±1.2 → 45.2
    assert significant_digits(45.17, (45.1699, 45.1701)) == 6     # capped
    assert significant_digits(6.0, (1.0, 11.0)) == 2


def test_noise_floor_is_the_fit_of_the_truth_itself():
    rng = np.random.default_rng(0)
    t = np.linspace(0, 100, 20_000)
    truth = np.sin(0.3 * t)
    measured = truth + 0.05 * rng.standard_normal(t.size)
    floor = noise_floor_fit(measured, 0.05)
    exact = 100 * (1 - np.linalg.norm(measured - truth) / np.linalg.norm(measured - measured.mean()))
    assert floor == pytest.approx(exact, abs=0.2)


def test_scenarios_name_real_settings():
    assert DEFAULT_SCENARIO in SCENARIOS and SCENARIOS[DEFAULT_SCENARIO].heading_noise_deg > 0
    for sc in SCENARIOS.values():
        assert sc.vessel in PRESETS and sc.excitation in NAMES and LOG_OMEGA0[0] <= sc.log10_omega0 <= LOG_OMEGA0[1]


def test_pole_zero_svg_marks_unstable_poles_and_modes_table_lists_them():
    stable = pole_zero_svg(closed_loop_poles(CARGO), np.array([-0.1 + 0j]))
    assert stable.count('class="pole"') == 2 * 4 and "pole-unstable" not in stable  # two panels, four poles
    hot = CARGO.with_(k_p=9.0)
    svg = pole_zero_svg(closed_loop_poles(hot), np.array([-0.1 + 0j]))
    assert svg.count('class="pole-unstable"') == 2 * 2  # the pair, in both panels
    table = modes_markdown(hot)
    assert "**unstable**" in table and re.search(r"stability limit \*\*k_p = 4\.\d+\*\*", table)


def test_a_flat_truth_gets_a_readable_axis_and_a_zero_state_no_absurd_share():
    """A calm sea's disturbance is exactly 0: its axis must not be 10⁻¹³ wide ("0, 0, −0")."""
    from workbench.app.views.observer import MIN_SPAN, _percent

    lo, hi = truth_range(np.zeros(50))
    assert hi - lo >= MIN_SPAN and lo == pytest.approx(-hi)
    lo, hi = truth_range(np.zeros(50), floor=4.0)  # the estimate's spread around a flat truth
    assert hi - lo >= 4.0
    assert "8637006" not in _percent(8637006.0) and "≈ 0" in _percent(8637006.0)
    assert _percent(91.23) == "91.2" and _percent(117.4) == "117"


def test_interval_ends_share_the_value_decimals():
    """Truth: the decimals that give the value its significant digits, applied to both ends."""
    from workbench.app.state.results import shown_with

    fmt = shown_with(0.1034, 2)
    assert (fmt(0.1034), fmt(0.095), fmt(0.12)) == ("0.10", "0.10", "0.12")
    fmt = shown_with(45.12, 3)
    assert (fmt(45.12), fmt(44.61), fmt(45.98)) == ("45.1", "44.6", "46.0")


def test_chart_data_assigned_directly_is_what_viser_itself_would_send(server):
    """The fast data path queues the message, and keeps the props, that ``handle.data = …`` does."""
    from viser.infra._async_message_buffer import AsyncMessageBuffer

    from workbench.app.views.plots import assign_data

    plot = server.gui.add_uplot(data=(np.arange(3.0), np.zeros(3)), series=({}, {}))
    sent = []
    original = AsyncMessageBuffer.push
    AsyncMessageBuffer.push = lambda buffer, message: (sent.append(message), original(buffer, message))[1]
    try:
        x, y = np.arange(5, dtype=np.float32), np.array([1, 2, 3, 4, 5])  # not float64: both must cast
        plot.data = (x, y)
        assign_data(plot, (x, y))
    finally:
        AsyncMessageBuffer.push = original
    by_viser, direct = sent
    assert type(by_viser) is type(direct) and by_viser.uuid == direct.uuid
    assert by_viser.updates.keys() == direct.updates.keys() == {"data"}
    for a, b in zip(by_viser.updates["data"], direct.updates["data"], strict=True):
        assert a.dtype == b.dtype == np.float64 and np.array_equal(a, b)
    x[0] = 99.0  # the caller's arrays are copied, not kept
    assert plot.data[0][0] == 0.0 and all(a.dtype == np.float64 for a in plot.data)
    plot.remove()
    with pytest.raises(RuntimeError, match="removed"):
        assign_data(plot, (x, y))


def test_a_motion_chart_shows_each_series_in_degrees_as_float64_rows_of_the_samples_given(server):
    """The block the charts fill is what the series say: float32 history × 180/π in float64, the
    x axis relative to the newest sample; a tiny yaw rate in a power-of-ten unit. Truth: the same
    products computed here, and the relative axis by hand."""
    from workbench.app.views.plots import LivePlots

    plots = LivePlots(server.gui, server.gui.add_folder("Motion"), window_s=10.0, max_points=50)
    t = np.arange(20) * 0.5 + 100.0
    rng = np.random.default_rng(1)
    history = {k: rng.normal(size=20).astype(np.float32) for k in plots.keys}
    history["t"] = t
    history["r"] = np.linspace(-2e-5, 4e-5, 20, dtype=np.float32)  # peak 2.3·10⁻³ deg/s
    history["psi_set"] = None  # no set-point: the heading chart draws two series
    plots.show(history)
    heading = plots.charts["heading"].handle.data
    assert len(heading) == 3 and all(a.dtype == np.float64 for a in heading)
    np.testing.assert_array_equal(heading[0], t - t[-1])
    np.testing.assert_array_equal(heading[1], history["psi"].astype(np.float64) * (180 / np.pi))
    np.testing.assert_array_equal(heading[2], history["psi_meas"].astype(np.float64) * (180 / np.pi))
    yaw = plots.charts["yaw_rate"]
    assert yaw.exponent == -3
    np.testing.assert_allclose(yaw.handle.data[1], history["r"].astype(np.float64) * (180 / np.pi) * 1e3,
                               rtol=1e-12)
    history["psi"] = history["psi"] + np.float32(1.0)
    plots.show(history)  # an update of the same series: new values, the same chart
    np.testing.assert_array_equal(plots.charts["heading"].handle.data[1],
                                  history["psi"].astype(np.float64) * (180 / np.pi))
    for chart in plots.charts.values():
        chart.remove()


def test_an_estimates_chart_is_given_its_range_ends_and_middle_as_its_y_labels(server):
    """uPlot's own label step comes from the pixels and may span the whole range (two labels); the
    Estimates charts are given theirs: the range's round ends, two round steps apart, and the middle.
    Truth: the ends read back as whole multiples of a 1, 2 or 5 × 10^k step."""
    from workbench.app.views.observer import ObserverView, _show_on_truth_range

    view = ObserverView(server.gui, server.gui.add_folder("Estimates"), window_s=10.0)
    chart = view.charts["psi"]
    x = np.linspace(-10.0, 0.0, 50)
    for peak_deg in (6.9, 21.0):
        truth = np.deg2rad(np.linspace(-peak_deg, peak_deg * 0.9, 50))
        _show_on_truth_range(chart, x, {"psi": truth, "z1": truth, "err_psi": np.zeros(50)}, "psi")
        lo, hi = chart.y_range
        step = (hi - lo) / 2
        mantissa = step / 10.0 ** np.floor(np.log10(step))
        assert any(np.isclose(mantissa, m) for m in (1.0, 2.0, 5.0)), (lo, hi)
        assert np.isclose(lo / step, round(lo / step)) and lo <= -peak_deg and hi >= 0.9 * peak_deg
        assert chart.handle.axes[1]["splits"] == [lo, (lo + hi) / 2, hi]
    chart.set_y_range(None)  # an automatic range: uPlot's own labels again
    assert chart.y_splits is None and "splits" not in chart.handle.axes[1]
    chart.remove()
