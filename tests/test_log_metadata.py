"""A log file carries what its recording ran, so a file is identified as the recording itself.

Truths: the in-memory log the file was written from (its metadata and its
identification: the file differs only by the CSV's 12 significant digits),
numpy's own CSV readers for the columns, and the page's Identify request for
the same samples. Each check also shows the metadata mattered: the same file
without its line is identified with a fitted gear and gives other numbers.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from workbench.app.server import save_recording
from workbench.app.state import jobs
from workbench.app.state.recording_meta import recording_meta
from workbench.app.transfer import send_log
from workbench.data.logio import log_to_csv_bytes, read_log_csv
from workbench.data.logmeta import PREFIX
from workbench.errors import LogFormatError
from workbench.experiments import excitation
from workbench.identification import identify
from workbench.ship.fleet import vessel_named
from workbench.ship.vessels import PATROL
from workbench.simulation import run as simulation

from support import run_ticks

FIELDS = ("K", "T1", "T2", "T3")


def stripped(content: bytes) -> bytes:
    return b"".join(line for line in content.splitlines(keepends=True) if not line.startswith(PREFIX.encode()))


def relative_change(a: dict, b: dict) -> float:
    """Largest change of K, T1, T2, T3 relative to ``b`` (a first-order fit's T2 = T3 = 0 compare as 0)."""
    return max(abs(a[k] - b[k]) / abs(b[k]) if b[k] else abs(a[k]) for k in FIELDS)


@pytest.fixture(scope="module")
def limited_zigzag():
    """The patrol boat's 10/10 zigzag through its SOLAS gear (σψ = σδ = 0.1°)."""
    sensor = simulation.SensorModel(heading_sigma_deg=0.1, rudder_sigma_deg=0.1, seed=3)
    exc = excitation.from_name("zigzag", PATROL, amplitude_deg=10.0, seed=3)
    return simulation.run(PATROL, exc, 900.0, dt=0.1, sensor=sensor, limits=vessel_named("patrol").gear)[1]


def test_the_gear_travels_with_the_file_and_the_file_is_identified_as_the_log(limited_zigzag):
    content = log_to_csv_bytes(limited_zigzag)
    read = read_log_csv(content)
    assert read.meta["gear_limits"] == pytest.approx(limited_zigzag.meta["gear_limits"])
    assert read.meta["log_source"] == "simulation" and read.meta["source"] == "<upload>"
    in_memory, from_file = identify(limited_zigzag).params(), identify(read).params()
    # 12 significant digits of degrees move the estimates by ~1e-8 relative; the line's absence by far more
    assert relative_change(from_file, in_memory) < 1e-5
    without = identify(read_log_csv(stripped(content))).params()
    assert relative_change(without, in_memory) > 1e-4


def test_the_line_comes_last_so_readers_that_take_the_first_line_for_names_still_can(limited_zigzag, tmp_path):
    path = tmp_path / "log.csv"
    path.write_bytes(log_to_csv_bytes(limited_zigzag))
    last = path.read_text().splitlines()[-1]
    assert last.startswith(PREFIX) and json.loads(last[len(PREFIX):])["vessel"] == "patrol"
    table = np.genfromtxt(path, delimiter=",", names=True)
    assert table.dtype.names[:3] == ("time_s", "heading_deg", "rudder_deg")
    np.testing.assert_allclose(np.deg2rad(table["heading_deg"]), limited_zigzag.heading, rtol=1e-11, atol=1e-12)
    assert np.loadtxt(path, delimiter=",", skiprows=1).shape == (len(limited_zigzag), len(table.dtype.names))


def test_what_an_identifier_adds_to_its_copies_never_comes_back_from_a_file(limited_zigzag):
    log = limited_zigzag
    marked = type(log)(t=log.t, heading=log.heading, rudder=log.rudder, rudder_cmd=log.rudder_cmd,
                       meta={**log.meta, "model_input": "rudder_cmd", "decimated_by": 5})
    read = read_log_csv(log_to_csv_bytes(marked))
    assert "model_input" not in read.meta and "decimated_by" not in read.meta
    assert read.meta["vessel"] == "patrol"


def test_no_angle_limit_is_written_null_and_read_back_as_none():
    log = read_log_csv("time_s,heading_deg,rudder_deg\n" + "".join(f"{k},{k % 7},0\n" for k in range(300))
                       + PREFIX + '{"gear_limits": {"max_angle_deg": null, "max_rate_deg_s": 2.5}}\n')
    assert log.meta["gear_limits"] == {"max_angle_deg": math.inf, "max_rate_deg_s": 2.5}


@pytest.mark.parametrize("line, said", [
    ('{"gear_limits": {"max_angle_deg": 35', "line 303: the workbench metadata is not valid JSON"),
    ('[1, 2]', "is not a JSON object"),
    ('{"gear_limits": {"max_angle_deg": 35}}', "gear_limits without a positive max_rate_deg_s"),
    ('{"gear_limits": {"max_angle_deg": -5, "max_rate_deg_s": 2.3}}', "max_angle_deg -5"),
    ('{"heading_sigma_deg": "0.1"}', "heading_sigma_deg '0.1'"),
    ('{"T_m_s": 0}', "T_m_s 0"),
    ('{"vessel": 7}', "vessel as int"),
])
def test_a_bad_metadata_line_is_refused_with_its_line_number(line, said):
    text = "time_s,heading_deg,rudder_deg\n" + "".join(f"{k},{k % 7},0\n" for k in range(300))
    with pytest.raises(LogFormatError, match=said.replace("(", r"\(")):
        read_log_csv(text + "\n" + PREFIX + line + "\n", name="hand.csv")


def test_the_pages_download_and_saved_csv_identify_as_the_pages_own_request(session, tmp_path):
    """The patrol tab with its own gear's limits: the request Identify makes, the downloaded CSV and the
    CSV a closing tab saves state the same gear, and the files identify as the request does."""
    session.configure(heading_noise_deg=0.1, rudder_noise_deg=0.5, method="output-error")
    run_ticks(session, 300)
    with session.lock:
        request = jobs.request_for(session.live, session.settings, None)
    limits = session.settings.limits()
    assert request.log.meta["gear_limits"] == {"max_angle_deg": limits.max_angle_deg,
                                               "max_rate_deg_s": limits.max_rate_deg_s}
    assert request.log.meta["T_m_s"] > 0
    send_log(session, session.client)
    (_, content), = session.client.downloads
    downloaded = read_log_csv(content)
    saved = read_log_csv(save_recording(session, tmp_path))
    for log in (downloaded, saved):
        for key in ("vessel", "gear_limits", "T_m_s", "heading_sigma_deg", "params"):
            assert log.meta[key] == pytest.approx(request.log.meta[key]), key
    page = identify(request.log, request.method, request.options).params()
    # σδ = 0.5° makes the gear's command the model input: T_m and the limits decide the fit. The
    # file's 12 digits end the output-error search within its tolerance (1e-5 relative seen); the
    # same file without its line fits another gear, and T2 and T3 move by tens of percent
    assert relative_change(identify(downloaded, request.method).params(), page) < 1e-4
    assert relative_change(identify(read_log_csv(stripped(content)), request.method).params(), page) > 1e-2


def test_a_gear_change_starts_a_new_part_so_the_data_since_it_fit_one_gear(session):
    run_ticks(session, 20)
    before = len(session.live.record)
    session.configure(gear_limits=False)
    run_ticks(session, 20)
    record = session.live.record
    assert record.segment_start() == before and record.segments[-1].label.startswith("gear:")
    with session.lock:
        since, whole = (recording_meta(session.live, session.settings, start)
                        for start in (record.segment_start(), 0))
    assert since["gear_limits"] is None and since["limits"] == "none"
    assert [s["label"].split(":")[0] for s in since["segments"]] == ["gear"]
    assert [s["label"].split(":")[0] for s in whole["segments"]] == ["parameters", "gear"]
    assert whole["segments"][1]["t_s"] == pytest.approx(record.column("t")[before])
    assert "rudder limits" in whole["segments"][0]["label"] and "no rudder limits" in whole["segments"][1]["label"]


def test_the_command_lines_simulated_log_states_its_gear_as_a_recording_does(tmp_path, capsys):
    """``simulate --out`` writes the gear the run used (limits and the lag the rudder followed), so
    ``identify`` on the file models that gear, as the page's Identify does on a recording; the same
    file without its gear lag fits one. σδ = 0.5° makes the gear's command the model input."""
    from workbench.cli.commands import main
    from workbench.ship.gear import RudderLimits, gear_params

    cargo = vessel_named("cargo")
    csv = tmp_path / "cargo.csv"
    assert main(["simulate", "--out", str(csv), "--vessel", "cargo", "--duration", "600", "--dt", "0.1",
                 "--noise", "0.1", "--rudder-noise", "0.5", "--seed", "2"]) == 0
    log = read_log_csv(csv)
    gear = cargo.gear
    limits = RudderLimits(gear.max_angle_deg, gear.max_rate_deg_s, gear.servo_lag_s)
    assert log.meta["T_m_s"] == gear_params(cargo.params, limits).T_m
    assert log.meta["gear_limits"] == {"max_angle_deg": gear.max_angle_deg, "max_rate_deg_s": gear.max_rate_deg_s}
    stated = identify(log, "output-error").settings
    assert stated["gear"]["T_m_source"] == "options" and stated["gear"]["T_m"] == log.meta["T_m_s"]
    assert "T_m=0.5 s, as the log states" in stated["input"]
    unstated = identify(read_log_csv(stripped(csv.read_bytes())), "output-error").settings
    assert unstated["gear"]["T_m_source"] == "fitted" and ", fitted," in unstated["input"]

    three = tmp_path / "mariner.csv"
    assert main(["simulate", "--out", str(three), "--vessel", "mariner", "--manoeuvre", "zigzag10",
                 "--duration", "200"]) == 0
    capsys.readouterr()
    mariner = vessel_named("mariner").gear
    assert "3-DOF" in read_log_csv(three).meta["hull"]
    assert read_log_csv(three).meta["T_m_s"] == mariner.servo_lag_s  # the 3-DOF hull's servo
