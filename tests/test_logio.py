"""CSV logs: round trip against the written arrays, and every malformed file gives a specific message."""

import io

import numpy as np
import pytest

from workbench.errors import LogFormatError
from workbench.logio import log_to_csv_bytes, read_log_csv, write_log_csv
from workbench.records import Log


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
