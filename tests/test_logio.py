"""CSV logs: round trip against the written arrays, and every malformed file gives a specific message."""

import io
from pathlib import Path

import numpy as np
import pytest

from workbench.errors import LogFormatError
from workbench.data import logio
from workbench.data.logio import log_to_csv_bytes, read_log_csv, write_log_csv
from workbench.data.records import Log


def make_log(n=500, dt=0.02):
    t = np.arange(n) * dt
    heading = np.deg2rad(350.0) + 0.5 * np.sin(0.3 * t)  # crosses 360° both ways
    rudder = np.deg2rad(5.0) * np.cos(0.3 * t)
    return Log(t=t, heading=heading, rudder=rudder, rudder_cmd=rudder * 1.1, heading_set=heading * 0.9)


def test_round_trip_with_wrapped_compass_heading(tmp_path):
    log = make_log()
    path = tmp_path / "log.csv"
    write_log_csv(log, path, wrap_heading=True)
    text = path.read_text()
    headings = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1)[:, 1]
    assert headings.min() >= 0 and headings.max() < 360 and np.ptp(headings) > 300  # really wrapped
    back = read_log_csv(path)
    # unwrapping restores the continuous heading up to one whole turn
    offset = back.heading[0] - log.heading[0]
    assert abs(offset / (2 * np.pi) - round(offset / (2 * np.pi))) < 1e-12
    np.testing.assert_allclose(back.heading - offset, log.heading, atol=1e-10)
    np.testing.assert_allclose(back.rudder, log.rudder, atol=1e-12)
    np.testing.assert_allclose(back.rudder_cmd, log.rudder_cmd, atol=1e-12)
    np.testing.assert_allclose(back.t, log.t, atol=1e-12)


def test_radian_columns_and_bytes_input():
    log = make_log()
    text = "time_s,heading_rad,rudder_rad,extra\n" + "\n".join(
        f"{t},{h},{r},x" for t, h, r in zip(log.t, log.heading, log.rudder)
    )
    back = read_log_csv(text.encode())
    np.testing.assert_allclose(back.heading, log.heading, rtol=1e-12)
    assert back.rudder_cmd is None and back.heading_set is None


def test_bytes_helper_round_trip():
    log = make_log()
    back = read_log_csv(log_to_csv_bytes(log))
    np.testing.assert_allclose(back.rudder, log.rudder, atol=1e-12)


def csv_text(rows, header="time_s,heading_deg,rudder_deg"):
    return header + "\n" + "\n".join(rows) + "\n"


GOOD = [f"{0.02 * k:.2f},{k * 0.01:.3f},1.0" for k in range(300)]


@pytest.mark.parametrize(
    "text, message",
    [
        (csv_text(GOOD, "time_s,heading_deg,rud"), "missing column rudder_deg"),
        (csv_text(GOOD, "t,heading_deg,rudder_deg"), "missing column time_s"),
        (csv_text(GOOD[:5] + ["0.10,abc,1.0"] + GOOD[6:]), "line 7, column heading_deg is not a number: 'abc'"),
        (csv_text(GOOD[:9] + ["0.18,nan,1.0"] + GOOD[10:]), "line 11, column heading_deg is 'nan'"),
        (csv_text(GOOD[:3] + ["0.06,0.03,"] + GOOD[4:]), "line 5, column rudder_deg is empty"),
        (csv_text(GOOD[:20] + ["0.30,0.2,1.0"] + GOOD[21:]), "line 22: time_s 0.3 does not increase"),
        (csv_text(GOOD[:50]), "50 data rows; at least 200"),
        (csv_text(GOOD[:100] + [f"{10 + 0.02 * k:.2f},1,1" for k in range(200)]), "gap of"),
        ("", "file is empty"),
    ],
)
def test_malformed_logs_name_the_problem(text, message):
    with pytest.raises(LogFormatError, match=None) as info:
        read_log_csv(text if text else b"")
    assert message in str(info.value)


def test_jittered_time_is_resampled_to_uniform_grid():
    rng = np.random.default_rng(1)
    t = np.arange(400) * 0.1 + rng.uniform(-0.01, 0.01, 400)
    heading = 2.0 * t  # degrees, linear: interpolation is exact
    text = csv_text([f"{a:.6f},{b:.8f},0" for a, b in zip(t, heading)])
    log = read_log_csv(text)
    steps = np.diff(log.t)
    assert np.ptp(steps) < 1e-9
    np.testing.assert_allclose(log.heading, np.deg2rad(2.0 * log.t), atol=1e-7)  # times printed to 1e-6 s
    assert "resampled_dt_s" in log.meta


def test_missing_file_and_binary_file(tmp_path):
    with pytest.raises(LogFormatError, match="no such file"):
        read_log_csv(tmp_path / "nope.csv")
    with pytest.raises(LogFormatError, match="not UTF-8"):
        read_log_csv(b"\xff\xfe\x00\x89PNG")


# --- hostile input: each case once failed with a traceback or a silently absurd log ---------------

H = "time_s,heading_deg,rudder_deg"


def with_row(k, row, rows=GOOD, header=H):
    """GOOD with data row ``k`` (0-based; file line k + 2) replaced by ``row``."""
    return csv_text(rows[:k] + [row] + rows[k + 1:], header)


def error_of(source, **kwargs) -> str:
    with pytest.raises(LogFormatError) as info:
        read_log_csv(source, **kwargs)
    message = str(info.value)
    # the CLI prints "error: " + message: one printable line of at most 300 characters
    assert message.isprintable() and len("error: " + message) <= 300, repr(message[:400])
    return message


@pytest.mark.parametrize("row, message", [
    ("0.10," + "9" * 200_000 + ",1", "line 7, column heading_deg is '9999"),  # > csv's 128 KB field limit
    ("0.10,1," + "x" * 200_000, "line 7, column rudder_deg is not a number: 'xxxx"),
    ('0.10,"0.05,1', "line 7 cannot be read as CSV"),  # unterminated quote
    ("0.10,1e19,1", "line 7, column heading_deg is 1e+19: beyond the physical limit of ±1e+06°"),
    ("0.10,1,90.5", "line 7, column rudder_deg is 90.5: beyond the physical limit of ±90°"),
    ("0.10,1e400,1", "line 7, column heading_deg is '1e400', not a finite number"),
    ("0.10,1,1" + ",1" * 3000, "line 7 has 3003 cells but the header has 3"),
    ("0.10,1", "line 7, column rudder_deg is missing (the line has 2 cells)"),
    ("0.10,\x1b[31mred\x1b[0m,1", r"line 7, column heading_deg is not a number: '\x1b[31mred\x1b[0m'"),
    ("0.10,1_0,1", "line 7, column heading_deg is not a number: '1_0'"),  # float() would take it
])
def test_hostile_cells_are_named_and_quoted(row, message):
    assert message in error_of(with_row(5, row))


def test_the_bad_line_is_found_wherever_it_is():
    # The fast path fails as a whole; the bisection must land on the very line
    # (the comment and blank lines in between still count, as in an editor).
    rows = GOOD[:100] + ["# a comment", ""] + GOOD[100:]
    for k in (0, 1, 99, 102, 150, len(rows) - 1):  # row k is on file line k + 2
        bad = rows[:k] + [rows[k].rsplit(",", 1)[0] + ",oops"] + rows[k + 1:]
        assert f"line {k + 2}, column rudder_deg is not a number: 'oops'" in error_of(csv_text(bad))


def test_values_are_exactly_what_python_reads():
    rng = np.random.default_rng(5)
    t = np.arange(300) * 0.02
    heading = rng.uniform(-1e6, 1e6, 300)
    rudder = rng.uniform(-90, 90, 300)
    text = csv_text([f"{float(a)!r},{float(b)!r},{float(c)!r}" for a, b, c in zip(t, heading, rudder)])
    log = read_log_csv(text)
    np.testing.assert_array_equal(log.rudder, np.array([float(repr(float(c))) for c in rudder]) * (np.pi / 180.0))


def test_trailing_empty_cells_and_ignored_long_cells_are_fine():
    rows = [r + ",," for r in GOOD]
    rows[7] = GOOD[7] + "," + "x" * 200_000
    log = read_log_csv(csv_text(rows, H + ",notes"))
    assert len(log) == len(GOOD)


def test_quoted_cells_are_read():
    quoted_rows = ['"' + r.replace(",", '","') + '"' for r in GOOD]
    plain, quoted = read_log_csv(csv_text(GOOD)), read_log_csv(csv_text(quoted_rows, '"time_s","heading_deg","rudder_deg"'))
    np.testing.assert_array_equal(plain.heading, quoted.heading)


@pytest.mark.parametrize("step, message", [
    (1e-300, "median time step 1e-300 s in column time_s is outside 0.0001–10 s"),
    (30.0, "median time step 30 s in column time_s is outside 0.0001–10 s"),
    (1e300, "column time_s is 1e+300: beyond the physical limit of ±1e+10 s"),
])
def test_absurd_time_steps_are_refused(step, message):
    text = csv_text([f"{k * step!r},{k * 0.01},1" for k in range(300)])
    assert message in error_of(text)


@pytest.mark.parametrize("column, value, message", [
    ("heading_rad", "17453.2", None),  # 1e6° = 17453.29 rad is the largest heading accepted
    ("heading_rad", "17453.4", "column heading_rad is 17453.4: beyond the physical limit of ±17453.3 rad"),
    ("rudder_rad", "1.58", "column rudder_rad is 1.58: beyond the physical limit of ±1.5708 rad"),
])
def test_radian_columns_have_the_same_limits(column, value, message):
    header = "time_s,heading_rad,rudder_rad"
    rows = [f"{0.02 * k:.2f},0.1,0.01" for k in range(300)]
    cell = 1 if column == "heading_rad" else 2
    rows[9] = ",".join(value if i == cell else c for i, c in enumerate(rows[9].split(",")))
    if message is None:  # (all rows at the value: unwrapping would fold a lone jump away)
        rows = [f"{0.02 * k:.2f},{value},0.01" for k in range(300)]
        assert read_log_csv(csv_text(rows, header)).heading.max() == 17453.2
    else:
        assert f"line 11, {message}" in error_of(csv_text(rows, header))


def test_a_single_1e19_heading_in_a_wrapped_log_is_refused(tmp_path):
    log = make_log(n=600)
    path = tmp_path / "wrapped.csv"
    write_log_csv(log, path, wrap_heading=True)
    lines = path.read_text().splitlines()
    cells = lines[300].split(",")
    cells[1] = "1e19"
    lines[300] = ",".join(cells)
    path.write_text("\n".join(lines))
    assert "line 301, column heading_deg is 1e+19" in error_of(path)


@pytest.mark.parametrize("header, message", [
    ("time_s,\x1b[2Jheading,rudder_deg", r"header is: time_s, '\x1b[2Jheading', rudder_deg"),
    ('"time_s\n",heading_deg,rudder_deg', "line 1: the header cannot be read as CSV"),
    ("a" * 300_000 + ",b", "line 1: the header cannot be read as CSV"),
    (",".join(f"c{i}" for i in range(5000)), "line 1: the header has 5000 cells; a log has at most 1000"),
    (",".join(["time_s", "heading_deg", "rudder_deg"] + [f"c{i}" for i in range(500)]) + ",heading_deg",
     "the header has heading_deg (column 2) and heading_deg (column 504); keep one"),
    ("time_s,heading_deg,rud" + "x" * 9000, "header is: time_s, heading_deg, 'rudxxxxxx"),
])
def test_hostile_headers_are_quoted_and_cut(header, message):
    assert message in error_of(csv_text(GOOD, header))


@pytest.mark.parametrize("newline", ["\n", "\r\n", "\r"])
def test_line_ends_are_accepted_alike_from_text_bytes_and_files(tmp_path, newline):
    text = csv_text(GOOD[:150] + ["# comment", ""] + GOOD[150:]).replace("\n", newline)
    path = tmp_path / "log.csv"
    path.write_bytes(text.encode())
    reference = read_log_csv(csv_text(GOOD))
    for source in (text, text.encode(), path):
        np.testing.assert_array_equal(read_log_csv(source).heading, reference.heading)
    bad = text.replace(GOOD[200], "4.00,x,1")
    assert "line 204, column heading_deg is not a number: 'x'" in error_of(bad.encode())  # 2 skipped lines


def test_utf16_with_byte_order_mark_is_read():
    text = csv_text(GOOD)
    np.testing.assert_array_equal(read_log_csv(text.encode("utf-16")).heading, read_log_csv(text).heading)


def test_size_limit_is_checked_before_parsing(tmp_path):
    from workbench.errors import LogFileError
    from workbench.data.logio import UPLOAD_LIMIT_BYTES, check_log_size

    check_log_size(UPLOAD_LIMIT_BYTES)  # exactly the limit passes
    with pytest.raises(LogFileError, match=r"^<upload> is 200 MB, over the 30 MB limit$"):
        check_log_size(200 * 2**20, name="<upload>")
    big = b"x" * (UPLOAD_LIMIT_BYTES + 1)  # not even CSV: refused on size before anything else
    assert "is 30 MB, over the 30 MB limit" in error_of(big, max_bytes=UPLOAD_LIMIT_BYTES)
    path = tmp_path / "big.csv"
    path.write_bytes(csv_text(GOOD).encode())
    assert "over the 1000 bytes limit" in error_of(path, max_bytes=1000)
    assert "/dev/zero holds more than 1000 bytes" in error_of("/dev/zero", max_bytes=1000)


def test_file_problems_have_their_own_type(tmp_path, monkeypatch):
    from workbench.errors import LogFileError

    # a relative name, so the message holds it whole however long the temporary folder's path is
    monkeypatch.chdir(tmp_path)
    with pytest.raises(LogFileError, match="is a directory, not a CSV log"):
        read_log_csv(tmp_path)
    with pytest.raises(LogFileError, match=r"bad\\nname\\x1b\[0m\.csv': cannot read it: no such file"):
        read_log_csv(Path("bad\nname\x1b[0m.csv"))
    with pytest.raises(LogFileError, match="is a directory; give a file name"):
        write_log_csv(make_log(), tmp_path)
    with pytest.raises(LogFileError, match="cannot write it: no such file"):
        write_log_csv(make_log(), tmp_path / "missing" / "log.csv")


def test_too_few_rows_names_the_lines():
    assert "50 data rows; at least 200 are needed (lines 2–51 hold data)" in error_of(csv_text(GOOD[:50]))
    assert "0 data rows; at least 200 are needed (only the header, line 1)" in error_of(H + "\n")


def test_the_writer_writes_what_savetxt_would():
    """Truth: ``np.savetxt`` with the same header and ``%.12g`` (the block formatter is only faster)."""
    log = make_log()
    columns = logio.csv_columns(log, wrap_heading=True)
    buf = io.StringIO()
    np.savetxt(buf, np.column_stack(list(columns.values())), delimiter=",", header=",".join(columns),
               comments="", fmt="%.12g")
    assert log_to_csv_bytes(log, wrap_heading=True) == buf.getvalue().encode()
