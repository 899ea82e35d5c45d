"""Streaming: one sample at a time equals batch prediction, on a real BorealTC run, in constant memory."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

import surfclass
from surfclass.datasets.store import PreparedDataset
from surfclass.errors import ConfigError
from tests.inference.conftest import untrained_predictor


def time_ordered(streams: dict, plan) -> list[tuple[float, str, np.ndarray]]:
    """(t, stream, raw sample) of every sample in time order; at equal times the aligned streams first."""
    events = []
    for rank, source in enumerate(reversed(plan.sources)):
        frame = streams[source.name]
        values = frame[list(source.columns)].to_numpy()
        events += [(t, rank, source.name, row) for t, row in zip(frame["time"].to_numpy(), values, strict=True)]
    events.sort(key=lambda e: (e[0], e[1]))
    return [(t, name, row) for t, _, name, row in events]


def replay(predictor, streams: dict, hop: int) -> tuple[list, list]:
    stream = predictor.stream(hop=hop)
    multi = len(predictor.inputs.sources) > 1
    outputs, windows = [], []
    for t, name, row in time_ordered(streams, predictor.inputs):
        result = stream.push(t, row, stream=name if multi else None)
        if result is not None:
            outputs.append(result)
            if len(outputs) in (1, 50):
                windows.append(stream.window)
    return outputs, windows


@pytest.mark.parametrize("hop", [1, 7])
def test_stream_equals_batch_on_a_real_borealtc_run(imu_bundle, real_run, hop):
    predictor = surfclass.load(imu_bundle)
    batch = predictor.predict_table(imu=real_run["imu"], motors=real_run["motors"], hop=hop)
    features = predictor.features(imu=real_run["imu"], motors=real_run["motors"]).values
    outputs, windows = replay(predictor, real_run, hop)
    # prepare ends the run one motor period after the last motor sample; a stream keeps holding it
    assert len(outputs) >= len(batch) > 100
    streamed = np.stack([o.probabilities for o in outputs[: len(batch)]])
    assert [o.label for o in outputs[: len(batch)]] == batch["label"].tolist()
    np.testing.assert_allclose(streamed, batch.filter(like="p_").to_numpy(), rtol=0, atol=1e-6)
    for k, window in zip((0, 49), windows, strict=True):  # the exact rows the batch path classifies
        end = predictor.seq_len + k * hop
        np.testing.assert_array_equal(window, features[end - predictor.seq_len : end])


def test_stream_of_a_single_stream_bundle_with_mapping_samples(pro_bundle, real_run):
    predictor = surfclass.load(pro_bundle)
    motors = real_run["motors"]
    batch = predictor.predict_proba(motors, hop=3)
    stream = predictor.stream(hop=3)
    outputs = [stream.push(row["time"], row) for row in motors.to_dict("records")]  # dicts, extra keys ignored
    got = np.stack([o.probabilities for o in outputs if o is not None])
    np.testing.assert_allclose(got, batch, rtol=0, atol=1e-6)
    assert sum(o is None for o in outputs[: predictor.seq_len - 1]) == predictor.seq_len - 1


@pytest.mark.parametrize("model", ["rnn", "cnn", "transformer", "mamba"])
def test_stream_equals_batch_for_every_model(borealtc: PreparedDataset, real_run, model):
    predictor = untrained_predictor(borealtc, "set_6", model, seq_len=24)
    part = {"imu": real_run["imu"].iloc[:400], "motors": real_run["motors"].iloc[:30]}
    batch = predictor.predict_proba(**part, hop=5)
    outputs, _ = replay(predictor, part, hop=5)
    np.testing.assert_allclose(np.stack([o.probabilities for o in outputs[: len(batch)]]), batch, atol=1e-6)


def test_stream_errors_and_reset(imu_bundle, real_run):
    stream = surfclass.load(imu_bundle).stream()
    with pytest.raises(ConfigError, match="pass stream="):
        stream.push(0.0, np.zeros(6))
    with pytest.raises(ConfigError, match="reads no stream 'pro'"):
        stream.push(0.0, np.zeros(4), stream="pro")
    with pytest.raises(ConfigError, match=r"expected 4 values in the order curL, curR, velL, velR; got shape \(3,\)"):
        stream.push(0.0, np.zeros(3), stream="motors")
    with pytest.raises(ConfigError, match="motors sample lacks velR"):
        stream.push(0.0, {"curL": 1.0, "curR": 1.0, "velL": 0.0}, stream="motors")
    with pytest.raises(ConfigError, match=r"curR=nan is not finite"):
        stream.push(0.0, [1.0, np.nan, 0.0, 0.0], stream="motors")
    with pytest.raises(ConfigError, match="expected numbers"):
        stream.push(0.0, ["a", "b", "c", "d"], stream="motors")
    assert stream.push(0.0, np.ones(4), stream="motors") is None
    with pytest.raises(ConfigError, match=r"motors time must increase: 0\.0 after 0\.0"):
        stream.push(0.0, np.ones(4), stream="motors")
    stream.reset()
    assert stream.push(0.0, np.ones(4), stream="motors") is None and stream.window is None
    with pytest.raises(ConfigError, match="hop must be an integer >= 1"):
        surfclass.load(imu_bundle).stream(hop=0)


def test_soak_pushes_in_constant_memory(imu_bundle):
    """300 000 IMU samples (a motor sample every 10 s, a prediction every 500 rows), the last 50 000 traced."""
    predictor = surfclass.load(imu_bundle)
    predictor.check_rates = False  # a motor sample every 10 s, where the bundle trained on 6.5 Hz
    stream = predictor.stream(hop=500)
    rng = np.random.default_rng(0)
    imu, motors = rng.normal(size=(1000, 6)), np.abs(rng.normal(size=(100, 4)))

    def push(begin: int, count: int) -> int:
        predictions = 0
        for i in range(begin, begin + count):
            if i % 1000 == 0:
                stream.push(i / 100, motors[(i // 1000) % 100], stream="motors")
            predictions += stream.push(i / 100, imu[i % 1000], stream="imu") is not None
        return predictions

    predictions = push(0, 250_000)
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        predictions += push(250_000, 50_000)
        growth = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    assert predictions == 600
    assert growth < 16 * 1024, f"traced memory grew by {growth} bytes over 50 000 pushes"
