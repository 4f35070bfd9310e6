"""Fuzzing: generated hostile logs never cause a traceback, and every refusal is one good line.

Truths: a refusal is a LogFormatError whose message is one printable line of
at most 300 characters (with ``error: ``) naming a line or a column; an
accepted log satisfies the invariants the identifiers rely on; through the
whole ``identify`` command a case ends with status 0 and strict JSON, or 2 and
one ``error:`` line. Cases come from :mod:`hostile_logs` (deterministic
mutations of simulated logs) and from hypothesis (arbitrary text, random
tables, a bad cell put at a random place).
"""

import numpy as np
import pytest
from hostile_logs import case, check_identify_outcome, check_read, error_line_problems, run_identify
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from workbench.errors import LogFormatError
from workbench.data.logio import read_log_csv

N_READ_CASES = 1500
N_IDENTIFY_CASES = 30
PROPERTY = settings(max_examples=200, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def test_mutated_logs_never_raise_anything_but_a_good_log_format_error():
    failures, outcomes = [], {"ok": 0, "error": 0}
    for k in range(N_READ_CASES):
        data, what = case(k)
        try:
            outcomes[check_read(data)] += 1
        except Exception as exc:  # noqa: BLE001 - every failure is listed below
            failures.append(f"case {k} [{what}]: {type(exc).__name__}: {str(exc)[:300]}")
    assert not failures, "\n".join(failures[:20])
    assert outcomes["ok"] > 0.1 * N_READ_CASES and outcomes["error"] > 0.5 * N_READ_CASES  # both kinds tried


def test_mutated_logs_through_the_identify_command(tmp_path):
    from workbench.identification import DEFAULT_METHOD, methods

    names = sorted(methods())
    outcomes = []
    for k in range(N_IDENTIFY_CASES):
        data, what = case(k, gentle=True)
        path = tmp_path / f"case{k}.csv"
        path.write_bytes(data)
        method = DEFAULT_METHOD if k % 3 == 0 else names[k % len(names)]
        argv = ["identify", str(path), "--json", "--no-abc", "--method", method]
        status, out, err = run_identify(argv)
        try:
            outcomes.append(check_identify_outcome(status, out, err))
        except AssertionError as exc:
            raise AssertionError(f"case {k} [{what}] {method}: {exc}") from None
    assert outcomes.count("ok") >= 3, outcomes  # the identifiers were reached, not only the reader


alphabet = st.sampled_from(list('0123456789.,-+e"#\n\r \tnaif_x') + ["time_s", "heading_deg", "rudder_deg",
                                                                       "\x1b", "\x00", "é", "1e400"])


@PROPERTY
@given(st.lists(alphabet, max_size=400).map("".join))
def test_arbitrary_text_is_read_or_refused_in_one_good_line(text):
    try:
        read_log_csv(text, min_samples=1)
    except LogFormatError as exc:
        assert not error_line_problems(str(exc)), str(exc)


finite = st.floats(min_value=-80, max_value=80, allow_nan=False, allow_subnormal=True)
number_text = st.sampled_from(["{!r}", "{:.3f}", "{:e}", " {!r} ", "{:+.17g}"])


@PROPERTY
@given(st.lists(st.tuples(finite, finite), min_size=3, max_size=60), number_text)
def test_numbers_are_read_exactly_as_python_reads_them(pairs, fmt):
    rows = [f"{0.5 * k},{fmt.format(h)},{fmt.format(r)}" for k, (h, r) in enumerate(pairs)]
    log = read_log_csv("time_s,heading_rad,rudder_deg\n" + "\n".join(rows), min_samples=3)
    expected_rudder = np.array([float(fmt.format(r)) for _, r in pairs]) * (np.pi / 180)
    np.testing.assert_array_equal(log.rudder, expected_rudder)
    expected_heading = np.unwrap(np.array([float(fmt.format(h)) for h, _ in pairs]))
    np.testing.assert_array_equal(log.heading, expected_heading)


@PROPERTY
@given(st.integers(0, 299), st.integers(0, 2),
       st.sampled_from(["x", "1..2", "--1", "0x1", "1_0", "١", "\x1b[0m", "1e", "nan", "inf", "1e999", "", " "]),
       st.lists(st.integers(0, 299), max_size=5))
def test_a_bad_cell_is_named_by_its_line_and_column(row, column, cell, comment_rows):
    names = ["time_s", "heading_deg", "rudder_deg"]
    lines = [[f"{0.1 * k:.1f}", f"{k * 0.01:.2f}", "1.5"] for k in range(300)]
    lines[row][column] = cell
    text_lines = [",".join(c) for c in lines]
    for k in sorted(set(comment_rows), reverse=True):
        text_lines.insert(k, "# comment")
    file_line = 2 + row + sum(1 for k in set(comment_rows) if k <= row)
    with pytest.raises(LogFormatError) as info:
        read_log_csv(",".join(names) + "\n" + "\n".join(text_lines))
    assert f"line {file_line}, column {names[column]} is " in str(info.value)
    assert not error_line_problems(str(info.value))
