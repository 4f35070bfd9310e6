"""Recorder, noise stream, track and heading convention of the app.

Truths: hand-counted buffer contents, the core SensorModel's own draws, dead
reckoning along a constant heading (x = U·t·sin ψ, y = U·t·cos ψ), and the
compass convention (bow north at ψ = 0, east at ψ = 90°).
"""

from __future__ import annotations

import numpy as np
import viser.transforms as tf

from workbench.app.state.recording import NoiseStream, Recorder
from workbench.app.state.track import Track
from workbench.app.views.scene import heading_to_wxyz
from workbench.simulation.run import SensorModel


def chunk(start, n):
    t = np.arange(start, start + n, dtype=float)
    return {"t": t, "heading": 2 * t, "rudder": -t, "rudder_cmd": None, "heading_set": t}


def test_recorder_keeps_everything_up_to_the_cap_then_drops_the_oldest_quarter():
    rec = Recorder(("t", "heading", "rudder", "rudder_cmd", "heading_set"), capacity=100)
    rec.mark("first")
    for k in range(0, 100, 10):
        rec.append(chunk(k, 10))
    assert len(rec) == 100 and rec.dropped == 0
    np.testing.assert_array_equal(rec.column("t"), np.arange(100))
    rec.mark("second")
    rec.append(chunk(100, 10))
    assert rec.dropped == 25 and len(rec) == 85
    np.testing.assert_array_equal(rec.column("t"), np.arange(25, 110))
    assert rec.segment_start() == 75  # the 'second' segment moved with the drop
    log = rec.to_log(rec.segment_start())
    np.testing.assert_array_equal(log.t, np.arange(100, 110))
    assert log.rudder_cmd is None  # all NaN: not recorded
    np.testing.assert_array_equal(log.heading_set, np.arange(100, 110))


def test_noise_stream_is_the_sensor_model_cut_into_chunks():
    factory = lambda seed: SensorModel(heading_sigma_deg=0.5, rudder_sigma_deg=0.2, seed=seed)  # noqa: E731
    stream = NoiseStream(factory, block=1000)
    parts = [stream.take(n) for n in (2, 3, 995, 400)]
    heading = np.concatenate([p[0] for p in parts])
    first, _ = factory(0).draw(1000)
    second, _ = factory(1).draw(1000)
    np.testing.assert_array_equal(heading, np.concatenate([first, second[:400]]))


def test_track_follows_the_given_positions_with_a_decimated_trail():
    track = Track(trail_spacing_s=1.0)
    t = 0.02 * np.arange(1, 501)
    north, east = 3.0 * t, -2.0 * t
    track.follow(north[:123], east[:123], 0.02)
    first = track.revision
    track.follow(north[123:], east[123:], 0.02)
    np.testing.assert_allclose(track.position, (east[-1], north[-1]))
    trail = track.trail()
    assert len(trail) == 10 + 2  # start, one point a second, current
    np.testing.assert_allclose(trail[1], (east[49], north[49]))  # the sample at t = 1 s
    assert track.revision != first


def test_heading_to_quaternion_follows_compass_convention():
    bow = np.array([1.0, 0.0, 0.0])  # meshes are built bow along +x
    for psi_deg, east_north in ((0, (0, 1)), (90, (1, 0)), (180, (0, -1)), (270, (-1, 0))):
        rotated = tf.SO3(heading_to_wxyz(np.deg2rad(psi_deg))) @ bow
        np.testing.assert_allclose(rotated[:2], east_north, atol=1e-12)


def test_log_recorder_spills_its_oldest_samples_to_disk_and_loses_nothing():
    from workbench.app.state.recording import LOG_COLUMNS, LOG_DTYPES

    rec = Recorder(LOG_COLUMNS, capacity=100, dtypes=LOG_DTYPES, spill=True)
    rec.mark("only")
    for k in range(0, 1000, 37):  # chunks that do not divide the capacity
        rec.append(chunk(k, min(37, 1000 - k)))
    assert len(rec) <= 100 and rec.spilled == rec.dropped == 1000 - len(rec)
    assert rec.bytes_in_memory == 100 * (8 + 8 + 4 + 4 + 4)  # the budget: t, heading float64; rest float32
    whole = rec.to_log(0, include_spilled=True)
    np.testing.assert_array_equal(whole.t, np.arange(1000))
    np.testing.assert_array_equal(whole.heading, 2 * np.arange(1000))
    np.testing.assert_array_equal(whole.rudder, -np.arange(1000))
    assert whole.rudder_cmd is None
    recent = rec.to_log(0)
    np.testing.assert_array_equal(recent.t, np.arange(1000 - len(rec), 1000))
    big = {"t": np.arange(1000, 1500.0), "heading": np.zeros(500), "rudder": np.zeros(500),
           "rudder_cmd": None, "heading_set": np.zeros(500)}
    rec.append(big)  # one chunk larger than the capacity
    np.testing.assert_array_equal(rec.to_log(0, include_spilled=True).t, np.arange(1500))
    rec.close()


def test_float32_rudder_columns_keep_seven_significant_digits():
    from workbench.app.state.recording import LOG_COLUMNS, LOG_DTYPES

    rec = Recorder(LOG_COLUMNS, capacity=1000, dtypes=LOG_DTYPES)
    rudder = np.deg2rad(np.linspace(-35, 35, 1000))
    rec.append({"t": np.arange(1000) * 0.02, "heading": rudder, "rudder": rudder, "rudder_cmd": rudder,
                "heading_set": rudder})
    log = rec.to_log(0)
    assert np.max(np.abs(np.rad2deg(log.rudder - rudder))) <= 35 * 2.0**-24  # half an ulp at 35°: 2e-6°
    np.testing.assert_array_equal(log.heading, rudder)  # float64: exact
