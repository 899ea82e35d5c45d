"""Chunk-level evaluation: votes and time spans against loop references, bootstrap intervals over chunks."""

import numpy as np
import pandas as pd
import pytest

from surfclass.evaluation.chunks import (
    accuracy_and_macro_f1,
    assign_chunks,
    bootstrap_intervals,
    chunk_votes,
    span_accuracy,
    voting,
)
from surfclass.evaluation.metrics import classification_metrics

CLASSES = ["a", "b", "c"]


def random_predictions(chunks: int, seed: int, accuracy: float = 0.7) -> pd.DataFrame:
    """Windows of `chunks` chunks (5–40 windows each) with noisy probabilities, right about `accuracy` of the time."""
    rng = np.random.default_rng(seed)
    rows = []
    for chunk in range(chunks):
        label = int(rng.integers(0, 3))
        for position in range(int(rng.integers(5, 40))):
            p = rng.dirichlet(np.ones(3))
            if rng.random() < accuracy:
                p = np.sort(p)[[1, 0, 2]] if label == 2 else np.roll(np.sort(p)[::-1], label)
            rows.append(
                {
                    "chunk": chunk,
                    "start": chunk * 1000 + position,
                    "label": label,
                    **dict(zip(["p_a", "p_b", "p_c"], p, strict=True)),
                }
            )
    frame = pd.DataFrame(rows)
    frame["predicted"] = frame[["p_a", "p_b", "p_c"]].to_numpy().argmax(axis=1)
    return frame


def test_chunk_votes_equal_a_loop_reference():
    predictions = random_predictions(60, seed=0)
    majority = mean_probability = 0
    for _, group in predictions.groupby("chunk"):
        counts = np.bincount(group["predicted"], minlength=3)
        means = group[["p_a", "p_b", "p_c"]].mean().to_numpy()
        tied = [k for k in range(3) if counts[k] == counts.max()]
        majority += max(tied, key=lambda k: means[k]) == group["label"].iloc[0]
        mean_probability += means.argmax() == group["label"].iloc[0]
    votes = chunk_votes(predictions)
    assert votes["chunks"] == 60
    assert votes["majority"] == pytest.approx(majority / 60) and votes["mean_probability"] == pytest.approx(
        mean_probability / 60
    )


@pytest.mark.parametrize("span", [1, 4, 12])
def test_span_accuracy_equals_a_loop_reference(span):
    predictions = random_predictions(30, seed=1)
    correct = scored = 0
    for _, group in predictions.groupby("chunk"):
        p = group[["p_a", "p_b", "p_c"]].to_numpy()
        for end in range(span - 1, len(group)):
            scored += 1
            correct += p[end - span + 1 : end + 1].mean(axis=0).argmax() == group["label"].iloc[end]
    accuracy, windows = span_accuracy(predictions, span)
    assert windows == scored and accuracy == pytest.approx(correct / scored)
    if span == 1:  # one window: the window accuracy itself
        assert accuracy == pytest.approx((predictions["predicted"] == predictions["label"]).mean())
    assert voting(predictions, rate=4.0)["span"]["1s"]["accuracy"] == span_accuracy(predictions, 4)[0]


def test_windows_are_assigned_to_the_chunk_of_their_last_row():
    chunks = pd.DataFrame({"start": [0, 10, 25], "stop": [10, 25, 40]})
    predictions = pd.DataFrame({"start": [20, 0, 7, 31], "label": 0})
    assigned = assign_chunks(predictions, chunks, seq_len=4)  # last rows 23, 3, 10, 34
    assert assigned["chunk"].tolist() == [0, 1, 1, 2] and assigned["start"].tolist() == [0, 7, 20, 31]


def test_macro_f1_of_a_confusion_equals_scikit_learns():
    predictions = random_predictions(40, seed=2)
    labels, predicted = predictions["label"].to_numpy(), predictions["predicted"].to_numpy()
    reference = classification_metrics(labels, predicted, CLASSES)
    accuracy, macro_f1 = accuracy_and_macro_f1(np.array(reference["confusion"]))
    assert accuracy == pytest.approx(reference["accuracy"]) and macro_f1 == pytest.approx(reference["macro"]["f1"])


def test_intervals_cover_the_estimate_and_shrink_with_more_chunks():
    widths = []
    for chunks in (20, 320):
        predictions = random_predictions(chunks, seed=3)
        intervals = bootstrap_intervals(predictions, 3, samples=500)
        accuracy, macro_f1 = accuracy_and_macro_f1(
            np.array(classification_metrics(predictions["label"], predictions["predicted"], CLASSES)["confusion"])
        )
        low, high = intervals["accuracy"]
        assert low <= accuracy <= high and intervals["macro_f1"][0] <= macro_f1 <= intervals["macro_f1"][1]
        assert intervals["chunks"] == chunks and intervals["unit"] == "chunk"
        widths.append(high - low)
    assert widths[1] < widths[0] / 2  # 16× the chunks: about a quarter of the width
    again = bootstrap_intervals(random_predictions(20, seed=3), 3, samples=500)
    assert again == bootstrap_intervals(random_predictions(20, seed=3), 3, samples=500)  # seeded
