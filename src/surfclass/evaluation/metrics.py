"""Classification metrics (scikit-learn): accuracy, per-class and averaged precision/recall/F1, confusion."""

from __future__ import annotations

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
