"""Streams pushed in any order across streams give the time-ordered predictions; bad times and values are refused
as batch input is, and a refused push leaves the stream as it was."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from surfclass.datasets.store import PreparedDataset
from surfclass.errors import ConfigError
from tests.inference.conftest import untrained_predictor

HOP = 3


@pytest.fixture(scope="module")
def predictor(fixture_work: Path):
    """A cnn on BorealTC set_6: IMU (the clock) and motors held, with Ke1 derived from the motors."""
    return untrained_predictor(PreparedDataset.open("borealtc", fixture_work), "set_6", "cnn", seq_len=8)


@pytest.fixture(scope="module")
def streams() -> dict[str, pd.DataFrame]:
    """6 s of IMU at 100 Hz; motors at about 6.5 Hz with jittered times, from 0.3 s to 5 s, one at an IMU time."""
    rng = np.random.default_rng(3)
    imu = pd.DataFrame(rng.normal(size=(600, 6)), columns=["wx", "wy", "wz", "ax", "ay", "az"])
    imu.insert(0, "time", np.arange(600) / 100)
    motor_time = np.cumsum(np.r_[0.3, rng.uniform(0.1, 0.2, size=40)])
    motor_time = motor_time[motor_time <= 5.0]
    motor_time[5] = round(motor_time[5] * 100) / 100  # a motor sample at the time of an IMU sample
    motors = pd.DataFrame(
        {
            "time": motor_time,
            "curL": np.abs(rng.normal(3, 1, len(motor_time))) + 0.6,
            "curR": np.abs(rng.normal(3, 1, len(motor_time))) + 0.6,
            "velL": rng.uniform(-0.5, 0.8, len(motor_time)),
            "velR": rng.uniform(-0.5, 0.8, len(motor_time)),
        }
    )
    return {"imu": imu, "motors": motors}


def samples(streams: dict[str, pd.DataFrame], name: str) -> list[tuple[float, str, np.ndarray]]:
    frame = streams[name]
    values = frame.drop(columns="time").to_numpy()
    return [(float(t), name, row) for t, row in zip(frame["time"], values, strict=True)]


def time_ordered(streams: dict[str, pd.DataFrame]) -> list[tuple[float, str, np.ndarray]]:
    """Every sample in time order; at equal times the motor sample first."""
    return sorted(samples(streams, "motors") + samples(streams, "imu"), key=lambda e: (e[0], e[1] == "imu"))


def shuffled(streams: dict[str, pd.DataFrame], seed: int) -> list[tuple[float, str, np.ndarray]]:
    """A random interleaving that keeps each stream's own order."""
    queues = {name: samples(streams, name) for name in streams}
    rng = np.random.default_rng(seed)
    order = rng.permutation(np.repeat(list(queues), [len(q) for q in queues.values()]))
    return [queues[name].pop(0) for name in order]


def replay(predictor, events, delay: float = 0.0) -> list[tuple[float, str, np.ndarray]]:
    stream = predictor.stream(hop=HOP, delay=delay)
    released = [r for t, name, row in events for r in stream.feed(t, row, stream=name)] + stream.flush()
    return [(t, p.label, p.probabilities) for t, p in released]


def test_any_interleaving_gives_the_time_ordered_predictions(predictor, streams):
    batch = predictor.predict_table(**streams, hop=HOP)
    reference = replay(predictor, time_ordered(streams))
    # the batch ends one motor period after the last motor sample; a stream keeps holding it
    assert len(reference) > len(batch) > 50
    assert [t for t, _, _ in reference[: len(batch)]] == batch["time"].tolist()
    assert [label for _, label, _ in reference[: len(batch)]] == batch["label"].tolist()
    np.testing.assert_allclose(np.stack([p for *_, p in reference[: len(batch)]]), batch.filter(like="p_"), atol=1e-6)
    orders = {
        "motors, then imu": (samples(streams, "motors") + samples(streams, "imu"), 0.0),
        "motors, then imu, waiting": (samples(streams, "motors") + samples(streams, "imu"), math.inf),
        "imu, then motors": (samples(streams, "imu") + samples(streams, "motors"), math.inf),
        "time order, waiting": (time_ordered(streams), math.inf),
        "time order, 50 ms": (time_ordered(streams), 0.05),
        "shuffled": (shuffled(streams, seed=0), math.inf),
        "shuffled again": (shuffled(streams, seed=1), math.inf),
    }
    for what, (events, delay) in orders.items():
        got = replay(predictor, events, delay)
        assert [(t, label) for t, label, _ in got] == [(t, label) for t, label, _ in reference], what
        np.testing.assert_array_equal(np.stack([p for *_, p in got]), np.stack([p for *_, p in reference]), what)


def pushed(predictor, events) -> list[tuple[float, str, np.ndarray]]:
    """What `push` returns for each sample, where it returns a prediction."""
    stream = predictor.stream(hop=HOP)
    returned = [(t, stream.push(t, row, stream=name)) for t, name, row in events]
    return [(t, p.label, p.probabilities) for t, p in returned if p is not None]


def test_in_time_order_each_push_returns_the_prediction_of_its_own_sample(predictor, streams):
    got, fed = pushed(predictor, time_ordered(streams)), replay(predictor, time_ordered(streams))
    assert [(t, label) for t, label, _ in got] == [(t, label) for t, label, _ in fed]


def test_all_motor_samples_then_all_imu_samples_give_the_time_ordered_predictions(predictor, streams):
    reference = pushed(predictor, time_ordered(streams))
    got = pushed(predictor, samples(streams, "motors") + samples(streams, "imu"))
    assert [(t, label) for t, label, _ in got] == [(t, label) for t, label, _ in reference]
    np.testing.assert_array_equal(np.stack([p for *_, p in got]), np.stack([p for *_, p in reference]))


def test_a_late_aligned_sample_is_refused_and_the_stream_goes_on(predictor, streams):
    stream = predictor.stream(hop=HOP)
    imu, motors = samples(streams, "imu"), samples(streams, "motors")
    first_motor = motors[0][0]
    for t, name, row in imu[:40]:  # 0 … 0.39 s: classified at once, before any motor sample (no row)
        stream.push(t, row, stream=name)
    with pytest.raises(
        ConfigError, match=r"motors sample at t=0\.3 is late: the imu sample at t=0\.39 was classified before it"
    ):
        stream.push(first_motor, motors[0][2], stream="motors")
    # refused, not held: the next motor sample is the stream's first
    tail = [e for e in time_ordered(streams) if e[0] > 0.39]
    got = [r for t, name, row in tail for r in stream.feed(t, row, stream=name)]
    fresh = predictor.stream(hop=HOP)
    expected = [r for t, name, row in tail for r in fresh.feed(t, row, stream=name)]
    assert [(t, p.label) for t, p in got] == [(t, p.label) for t, p in expected] and got


@pytest.mark.parametrize("bad", [math.inf, -math.inf, math.nan])
def test_non_finite_times_are_refused_and_leave_the_stream_as_it_was(predictor, streams, bad):
    events = time_ordered(streams)
    stream = predictor.stream(hop=HOP)
    half = len(events) // 2
    got = [(t, stream.push(t, row, stream=name)) for t, name, row in events[:half]]
    for name, sample in (("imu", np.ones(6)), ("motors", np.ones(4))):
        with pytest.raises(ConfigError, match=rf"{name} time {bad!r} is not finite"):
            stream.push(bad, sample, stream=name)
    got += [(t, stream.push(t, row, stream=name)) for t, name, row in events[half:]]
    expected = pushed(predictor, events)
    assert [(t, p.label) for t, p in got if p is not None] == [(t, label) for t, label, _ in expected]


def test_a_time_that_goes_back_within_a_stream_is_refused(predictor, streams):
    stream = predictor.stream(hop=HOP, delay=math.inf)
    stream.push(1.0, np.ones(6), stream="imu")
    with pytest.raises(ConfigError, match=r"imu time must increase: 0\.5 after 1\.0"):
        stream.push(0.5, np.ones(6), stream="imu")
    stream.push(0.5, np.ones(4), stream="motors")  # another stream may be behind: it is queued
    with pytest.raises(ConfigError, match=r"motors time must increase: 0\.25 after 0\.5"):
        stream.push(0.25, np.ones(4), stream="motors")


def test_stream_and_batch_refuse_the_same_values(predictor, streams):
    motors = streams["motors"].iloc[:12]
    stream = predictor.stream()
    values = [3.1, 2.9, 0.4, 0.4]
    with pytest.raises(ConfigError, match=r"motors input: column\(s\) curL \(\w+\) are not numeric"):
        predictor.features(imu=streams["imu"], motors=motors.assign(curL=motors["curL"].astype(str)))
    with pytest.raises(ConfigError, match=r"motors sample: column\(s\) curL \(<U3\) are not numeric"):
        stream.push(0.0, ["3.1", *values[1:]], stream="motors")
    with pytest.raises(ConfigError, match=r"motors input: column\(s\) velR \(bool\) are not numeric"):
        predictor.features(imu=streams["imu"], motors=motors.assign(velR=motors["velR"] > 0))
    with pytest.raises(ConfigError, match=r"motors sample: column\(s\) velR \(bool\) are not numeric"):
        stream.push(0.0, {"curL": 3.1, "curR": 2.9, "velL": 0.4, "velR": True}, stream="motors")
    with pytest.raises(ConfigError, match=r"motors sample: column\(s\) curL \(bool\), curR \(bool\)"):
        stream.push(0.0, np.array([True, False, True, True]), stream="motors")
    with pytest.raises(ConfigError, match=r"motors sample: column\(s\) time \(<U3\) are not numeric"):
        stream.push("0.5", values, stream="motors")
    with pytest.raises(ConfigError, match=r"motors sample: column\(s\) time \(bool\) are not numeric"):
        stream.push(True, values, stream="motors")
    assert stream.push(0.0, values, stream="motors") is None  # nothing refused was kept
    assert stream.push(np.float32(0.5), np.array(values, dtype=np.float32), stream="motors") is None
