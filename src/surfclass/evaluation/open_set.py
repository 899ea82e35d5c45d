"""Knowing what the model does not know: out-of-distribution scores, the rejection threshold and its figures.

A score is high for windows like the training classes and low for others. Bundles reject with the maximum
(calibrated) class probability by default, which every runtime has, or (`train --rejection mahalanobis`) with
minus the Mahalanobis distance of the penultimate layer to the class means (`surfclass.models.rejection`),
which their runtimes compute beside the logits; the energy score (log-sum-exp of the calibrated logits) is
compared with both in the open-set evaluation (`benchmarks/open_set.py`). The threshold is the
`false_rejection` quantile of the held-out windows' scores, so that share of known-class windows is rejected;
no unknown-class data is needed to choose it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.special import logsumexp
from sklearn.metrics import roc_auc_score, roc_curve

#: the share of known-class validation windows a bundle's threshold rejects by default
FALSE_REJECTION = 0.05


def max_probability(probabilities: NDArray) -> NDArray:
    """The maximum class probability of each window (the score bundles reject with)."""
    return np.asarray(probabilities).max(axis=1)


def energy_score(logits: NDArray) -> NDArray:
    """log Σ exp(logits) per window (the negative free energy): high for in-distribution windows."""
    return logsumexp(np.asarray(logits, dtype=np.float64), axis=1)


def rejection_threshold(scores: NDArray, false_rejection: float = FALSE_REJECTION) -> float:
    """The score below which the share `false_rejection` of the (known-class) `scores` lies."""
    if not 0.0 <= false_rejection < 1.0:
        raise ValueError(f"the false-rejection rate must be in [0, 1), got {false_rejection!r}")
    return float(np.quantile(np.asarray(scores, dtype=np.float64), false_rejection)) if len(scores) else 0.0


def rejection_report(
    score: str,
    threshold: float,
    probabilities: dict[str, NDArray],
    labels: dict[str, NDArray],
    scores: dict[str, NDArray],
    false_rejection: float,
) -> dict[str, Any]:
    """metrics.json's `rejection` block: the score's name, the threshold and, per role, the share of its
    (known-class) windows rejected and the accuracy of the accepted ones."""
    report: dict[str, Any] = {"score": score, "threshold": threshold, "target_false_rejection": false_rejection}
    for role, values in probabilities.items():
        figures = rejection_figures(values, labels[role], threshold, scores[role])
        report[role] = {k: v for k, v in figures.items() if k != "threshold"}
    return report


def rejection_figures(
    probabilities: NDArray, labels: NDArray, threshold: float, scores: NDArray | None = None
) -> dict[str, float]:
    """At `threshold`: the share of windows rejected (`unknown`: their score, by default the top probability,
    below it) and the accuracy of the accepted ones."""
    accepted = (max_probability(probabilities) if scores is None else np.asarray(scores)) >= threshold
    correct = probabilities.argmax(axis=1) == labels
    return {
        "threshold": threshold,
        "rejected": float(1.0 - accepted.mean()) if len(probabilities) else float("nan"),
        "accepted_accuracy": float(correct[accepted].mean()) if accepted.any() else float("nan"),
    }


def detection_figures(known_scores: NDArray, unknown_scores: NDArray) -> dict[str, float]:
    """How well a score separates known (positive) from unknown windows: AUROC and the share of unknown windows
    accepted when 95 % of the known ones are (FPR at 95 % TPR)."""
    scores = np.concatenate([known_scores, unknown_scores])
    truth = np.concatenate([np.ones(len(known_scores)), np.zeros(len(unknown_scores))])
    false_positive, true_positive, _ = roc_curve(truth, scores)
    return {
        "auroc": float(roc_auc_score(truth, scores)),
        "fpr_at_95_tpr": float(false_positive[np.searchsorted(true_positive, 0.95, side="left")]),
    }
