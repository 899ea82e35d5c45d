"""Smoothed estimates and rejection: the filters against slow references, stream = batch with smoothing,
`unknown` exactly below the threshold."""

from __future__ import annotations

import math

import numpy as np
import pytest

import surfclass
from surfclass.errors import ConfigError
from surfclass.inference.predictor import UNKNOWN
from surfclass.inference.smoothing import make_smoother, smooth_sequence
from tests.inference.test_stream import time_ordered


def slow_ema(probabilities, tau, step):
    out, state = [], None
    for p in probabilities:
        weight = 1 - math.exp(-step / tau)
        state = list(p) if state is None else [weight * a + (1 - weight) * b for a, b in zip(p, state, strict=True)]
        out.append(state)
    return np.array(out)


def slow_hmm(probabilities, rate, step):
    classes = probabilities.shape[1]
    stay = 1 / classes + (1 - 1 / classes) * math.exp(-rate * step * classes / (classes - 1))
    out, belief = [], [1 / classes] * classes
    for t, p in enumerate(probabilities):
        if t:
            belief = [
                sum(belief[i] * (stay if i == j else (1 - stay) / (classes - 1)) for i in range(classes))
                for j in range(classes)
            ]
        joint = [b * max(q, 1e-12) for b, q in zip(belief, p, strict=True)]
        belief = [v / sum(joint) for v in joint]
        out.append(belief)
    return np.array(out)


@pytest.fixture(scope="module")
def noisy():
    rng = np.random.default_rng(0)
    return rng.dirichlet(np.ones(4) * 0.7, size=300)


def test_filters_equal_slow_references(noisy):
    ema = smooth_sequence(noisy, make_smoother("ema:0.5", 0.1, 4))
    np.testing.assert_allclose(ema, slow_ema(noisy, 0.5, 0.1), atol=1e-6)
    hmm = smooth_sequence(noisy, make_smoother("hmm:0.3", 0.1, 4))
    np.testing.assert_allclose(hmm, slow_hmm(noisy, 0.3, 0.1), atol=1e-6)
    np.testing.assert_allclose(hmm.sum(axis=1), 1.0, atol=1e-6)
    # on windows of surface 2 whose own top class is right half the time, a rarely switching HMM settles on 2;
    # one that forgets at every step (uniform transitions) follows each window
    biased = np.random.default_rng(1).dirichlet([1.0, 1.0, 2.2, 1.0], size=300)
    assert 0.3 < (biased.argmax(axis=1) == 2).mean() < 0.7
    assert (smooth_sequence(biased, make_smoother("hmm:0.01", 0.1, 4)).argmax(axis=1)[30:] == 2).all()
    follows = smooth_sequence(biased, make_smoother("hmm:1e3", 0.1, 4)).argmax(axis=1)
    assert (follows == biased.argmax(axis=1)).mean() > 0.95


@pytest.mark.parametrize(
    ("spec", "message"),
    [("median", "unknown smoothing 'median'"), ("ema:-1", "positive number"), ("hmm:x", "positive number")],
)
def test_bad_smoothing_is_named(spec, message):
    with pytest.raises(ConfigError, match=message):
        make_smoother(spec, 0.1, 4)


@pytest.mark.parametrize("smoothing", ["ema:0.3", "hmm:0.5"])
def test_stream_with_smoothing_equals_batch_and_the_slow_filter(imu_bundle, real_run, smoothing):
    predictor = surfclass.load(imu_bundle)
    hop = 5
    raw = predictor.predict_table(**real_run, hop=hop).filter(like="p_").to_numpy()
    table = predictor.predict_table(**real_run, hop=hop, smoothing=smoothing)
    name, value = smoothing.split(":")
    slow = (slow_ema if name == "ema" else slow_hmm)(raw, float(value), hop / predictor.rate)
    np.testing.assert_allclose(table.filter(like="p_").to_numpy(), slow, atol=1e-5)
    stream = predictor.stream(hop=hop, smoothing=smoothing)
    outputs = [stream.push(t, row, stream=s) for t, s, row in time_ordered(real_run, predictor.inputs)]
    streamed = [o for o in outputs if o is not None][: len(table)]
    np.testing.assert_allclose(np.stack([o.probabilities for o in streamed]), slow, atol=1e-5)
    assert [o.label for o in streamed] == table["label"].tolist()
    np.testing.assert_allclose([o.score for o in streamed], table["score"], atol=1e-6)


def test_unknown_exactly_below_the_threshold(imu_bundle, real_run):
    predictor = surfclass.load(imu_bundle)
    stored = predictor.meta["rejection"]
    assert predictor.threshold == stored["threshold"] and stored["score"] == "max_probability"
    plain = predictor.predict_table(**real_run, hop=3)
    predictor.threshold = float(np.median(plain["score"]))  # so that about half the windows are rejected
    table = predictor.predict_table(**real_run, hop=3, reject=True)
    below = table["score"].to_numpy() < predictor.threshold
    assert 0 < below.sum() < len(table)
    assert (table["label"][below] == UNKNOWN).all()
    assert table["label"][~below].tolist() == plain["label"][~below].tolist()
    stream = predictor.stream(hop=3, reject=True)
    outputs = [stream.push(t, row, stream=s) for t, s, row in time_ordered(real_run, predictor.inputs)]
    streamed = [o.label for o in outputs if o is not None][: len(table)]
    assert streamed == table["label"].tolist()
    predictor.threshold = None
    with pytest.raises(ConfigError, match="has no rejection threshold"):
        predictor.stream(reject=True)


def test_the_stored_threshold_rejects_five_percent_of_validation(imu_bundle):
    metrics = surfclass.load(imu_bundle).meta["metrics"]
    rejection = metrics["rejection"]
    assert rejection["target_false_rejection"] == 0.05
    assert rejection["val"]["rejected"] == pytest.approx(0.05, abs=0.01)
    assert 0 <= rejection["test"]["rejected"] <= 1
