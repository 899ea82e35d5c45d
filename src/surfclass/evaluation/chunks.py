"""Test predictions per window, and what they say per chunk: votes, spans of time and bootstrap intervals.

Windows of one chunk overlap and are not independent samples, so intervals resample whole chunks. A run
directory keeps its test predictions in `test_predictions.parquet` (one row per test window: its start
row in the view, label, predicted class and class probabilities), from which cross-validation pools its folds.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from surfclass.io import replacing
from surfclass.windows import WindowSet

PREDICTIONS_FILE = "test_predictions.parquet"
#: spans of consecutive windows (seconds) whose mean probability is scored, as a robot smoothing its estimate
SPANS_SECONDS = (1.0, 2.0, 5.0)
BOOTSTRAP_SAMPLES = 1000


def predictions_frame(windows: WindowSet, probabilities: np.ndarray, classes: list[str]) -> pd.DataFrame:
    """One row per window: start row, label, predicted class and `p_<class>` probabilities."""
    return pd.DataFrame(
        {
            "start": windows.starts,
            "label": windows.labels,
            "predicted": probabilities.argmax(axis=1),
            **{f"p_{name}": probabilities[:, k].astype(np.float32) for k, name in enumerate(classes)},
        }
    )


def write_predictions(run_dir: Path, predictions: pd.DataFrame) -> Path:
    """Write test predictions (atomically) to `run_dir/test_predictions.parquet`."""
    path = run_dir / PREDICTIONS_FILE
    with replacing(path, ".parquet") as tmp:
        predictions.to_parquet(tmp, index=False)
    return path


def read_predictions(run_dir: Path) -> pd.DataFrame:
    return pd.read_parquet(run_dir / PREDICTIONS_FILE)


def assign_chunks(predictions: pd.DataFrame, chunks: pd.DataFrame, seq_len: int) -> pd.DataFrame:
    """`predictions` with the `chunk` (row of the split's chunk table) that holds each window, sorted by
    chunk and time."""
    last_row = predictions["start"].to_numpy() + seq_len - 1
    chunk = np.searchsorted(chunks["start"].to_numpy(), last_row, side="right") - 1
    return predictions.assign(chunk=chunk).sort_values(["chunk", "start"], kind="stable", ignore_index=True)


def probability_columns(predictions: pd.DataFrame) -> list[str]:
    return [c for c in predictions.columns if c.startswith("p_")]


def chunk_votes(predictions: pd.DataFrame) -> dict[str, float]:
    """Accuracy over chunks of the majority vote of their windows' classes (a tie: the class of the higher mean
    probability) and of the mean-probability vote."""
    columns = probability_columns(predictions)
    num_classes = len(columns)
    groups = predictions.groupby("chunk", sort=True)
    labels = groups["label"].first().to_numpy()
    mean_probability = groups[columns].mean().to_numpy()
    counts = np.zeros((len(labels), num_classes))
    codes = groups.ngroup().to_numpy()
    np.add.at(counts, (codes, predictions["predicted"].to_numpy()), 1)
    tied_best = counts == counts.max(axis=1, keepdims=True)
    majority = np.where(tied_best, mean_probability, -np.inf).argmax(axis=1)
    return {
        "chunks": len(labels),
        "majority": float((majority == labels).mean()),
        "mean_probability": float((mean_probability.argmax(axis=1) == labels).mean()),
    }


def span_accuracy(predictions: pd.DataFrame, windows: int) -> tuple[float | None, int]:
    """Accuracy of the mean probability over each run of `windows` consecutive windows of one chunk (scored at
    its last window, as a robot averaging its latest estimates); windows with fewer predecessors in their
    chunk are left out. Returns the accuracy (None when no chunk holds that many) and how many windows were scored."""
    probabilities = predictions[probability_columns(predictions)].to_numpy(np.float64)
    rank = predictions.groupby("chunk", sort=False).cumcount().to_numpy()
    summed = np.vstack([np.zeros(probabilities.shape[1]), np.cumsum(probabilities, axis=0)])
    scored = np.flatnonzero(rank >= windows - 1)
    if len(scored) == 0:
        return None, 0
    means = summed[scored + 1] - summed[scored + 1 - windows]  # the chunk's last `windows` rows (rank ≥ windows − 1)
    correct = means.argmax(axis=1) == predictions["label"].to_numpy()[scored]
    return float(correct.mean()), len(scored)


def voting(predictions: pd.DataFrame, rate: float) -> dict[str, Any]:
    """Chunk votes and span accuracies (1, 2, 5 s of consecutive windows at the view's `rate`) of test predictions."""
    spans = {}
    for seconds in SPANS_SECONDS:
        accuracy, scored = span_accuracy(predictions, max(1, round(seconds * rate)))
        spans[f"{seconds:g}s"] = {"accuracy": accuracy, "windows": scored}
    return {"chunk": chunk_votes(predictions), "span": spans}


def confusion_per_chunk(predictions: pd.DataFrame, num_classes: int) -> np.ndarray:
    """(chunks, classes, classes) confusion counts of each chunk's windows."""
    codes = predictions.groupby("chunk", sort=True).ngroup().to_numpy()
    out = np.zeros((codes.max() + 1 if len(codes) else 0, num_classes, num_classes), dtype=np.int64)
    np.add.at(out, (codes, predictions["label"].to_numpy(), predictions["predicted"].to_numpy()), 1)
    return out


def accuracy_and_macro_f1(confusion: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Accuracy and macro F1 (classes of no window and no prediction score 0, as scikit-learn's
    zero_division=0) of confusion matrices (..., classes, classes)."""
    true_positive = np.diagonal(confusion, axis1=-2, axis2=-1).astype(np.float64)
    total = confusion.sum(axis=(-2, -1))
    denominator = confusion.sum(axis=-1) + confusion.sum(axis=-2)
    f1 = np.divide(2 * true_positive, denominator, out=np.zeros_like(true_positive), where=denominator > 0)
    return true_positive.sum(axis=-1) / total, f1.mean(axis=-1)


def bootstrap_intervals(
    predictions: pd.DataFrame, num_classes: int, samples: int = BOOTSTRAP_SAMPLES, seed: int = 0, level: float = 0.95
) -> dict[str, Any]:
    """Percentile intervals of window accuracy and macro F1 over `samples` resamplings of whole test chunks."""
    per_chunk = confusion_per_chunk(predictions, num_classes).reshape(-1, num_classes * num_classes)
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, len(per_chunk), size=(samples, len(per_chunk)))
    weights = np.zeros((samples, len(per_chunk)))
    np.add.at(weights, (np.repeat(np.arange(samples), len(per_chunk)), picks.ravel()), 1)
    accuracy, macro_f1 = accuracy_and_macro_f1((weights @ per_chunk).reshape(samples, num_classes, num_classes))
    tails = [100 * (1 - level) / 2, 100 * (1 + level) / 2]
    return {
        "level": level,
        "unit": "chunk",
        "chunks": len(per_chunk),
        "samples": samples,
        "seed": seed,
        "accuracy": np.percentile(accuracy, tails).tolist(),
        "macro_f1": np.percentile(macro_f1, tails).tolist(),
    }


def chunk_report(predictions: pd.DataFrame, num_classes: int, rate: float) -> dict[str, Any]:
    """Bootstrap intervals over chunks and the votes of chunk-assigned test predictions."""
    return {"intervals": bootstrap_intervals(predictions, num_classes), "voting": voting(predictions, rate)}
