"""Classification metrics (scikit-learn): accuracy, per-class and averaged precision/recall/F1, confusion; the
standard error of two models' accuracy difference on the same windows."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from sklearn.metrics import accuracy_score, confusion_matrix, precision_recall_fscore_support


def classification_metrics(y_true: np.ndarray, y_pred: np.ndarray, classes: list[str]) -> dict[str, Any]:
    """Metrics of integer predictions against integer labels, classes named by code.

    With no windows the accuracy and the averaged scores are NaN, the per-class scores 0 and the confusion zeros.
    """
    labels = list(range(len(classes)))
    if len(y_true):
        accuracy = float(accuracy_score(y_true, y_pred))
        precision, recall, f1, support = precision_recall_fscore_support(y_true, y_pred, labels=labels, zero_division=0)
        averages = {}
        for average in ("macro", "weighted"):
            p, r, f, _ = precision_recall_fscore_support(
                y_true, y_pred, labels=labels, average=average, zero_division=0
            )
            averages[average] = {"precision": float(p), "recall": float(r), "f1": float(f)}
        confusion = confusion_matrix(y_true, y_pred, labels=labels)
    else:  # scikit-learn refuses empty input
        accuracy = float("nan")
        precision = recall = f1 = support = np.zeros(len(classes))
        averages = {
            average: dict.fromkeys(("precision", "recall", "f1"), float("nan")) for average in ("macro", "weighted")
        }
        confusion = np.zeros((len(classes), len(classes)), dtype=np.int64)
    return {
        "accuracy": accuracy,
        "windows": len(y_true),
        "per_class": {
            name: {
                "precision": float(precision[k]),
                "recall": float(recall[k]),
                "f1": float(f1[k]),
                "support": int(support[k]),
            }
            for k, name in enumerate(classes)
        },
        **averages,
        "confusion": confusion.tolist(),
    }


def paired_accuracy_difference(correct: np.ndarray, baseline: np.ndarray, groups: np.ndarray) -> tuple[float, float]:
    """The accuracy of one model minus another's on the same windows (`correct`, `baseline`: whether each
    predicted each window right) and the standard error of that difference when the windows of a group (a
    chunk) are correlated: the cluster-robust standard error of a mean, with the G / (G − 1) factor of G groups.
    One group or none gives an infinite standard error."""
    difference = np.asarray(correct, dtype=np.float64) - np.asarray(baseline, dtype=np.float64)
    if len(difference) != len(groups):
        raise ValueError(f"{len(difference)} windows but {len(groups)} group labels")
    mean = float(difference.mean()) if len(difference) else 0.0
    sums = np.bincount(np.unique(groups, return_inverse=True)[1], weights=difference - mean)
    if len(sums) < 2:
        return mean, math.inf
    return mean, math.sqrt(len(sums) / (len(sums) - 1) * float(np.sum(sums**2))) / len(difference)
