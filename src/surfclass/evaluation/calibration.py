"""Probability calibration: temperature scaling and the figures that judge it (ECE, NLL, Brier score).

Temperature scaling divides a model's logits by one number T > 0 fitted to minimise the negative
log-likelihood of labelled windows (validation windows only, never test ones). It leaves every
window's most likely class unchanged and only makes the probabilities more (T < 1) or less (T > 1) confident.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize_scalar
from scipy.special import log_softmax, softmax

#: confidence bins of the expected calibration error and the reliability diagram
ECE_BINS = 15
#: the fitted temperature is searched in [1 / MAX_TEMPERATURE, MAX_TEMPERATURE]
MAX_TEMPERATURE = 100.0
#: the floor under a classifier's probabilities whose logarithms serve as its logits (exact zeros happen)
PROBABILITY_FLOOR = 1e-12


def probability_logits(probabilities: NDArray) -> NDArray:
    """Logits of a classifier that gives probabilities (a baseline): their floored logarithms, which softmax
    turns back into them and a temperature scales as it scales a network's logits."""
    return np.log(np.clip(probabilities, PROBABILITY_FLOOR, None))


def tempered(probabilities: NDArray, temperature: float) -> NDArray:
    """A classifier's probabilities under `temperature` (unchanged at 1)."""
    if temperature == 1.0:
        return probabilities
    return softmax(probability_logits(probabilities) / temperature, axis=1).astype(probabilities.dtype)


def negative_log_likelihood(logits: NDArray, labels: NDArray, temperature: float = 1.0) -> float:
    """Mean cross-entropy of softmax(logits / temperature) against integer labels."""
    log_p = log_softmax(np.asarray(logits, dtype=np.float64) / temperature, axis=1)
    return float(-log_p[np.arange(len(labels)), labels].mean())


def fit_temperature(logits: NDArray, labels: NDArray) -> float:
    """The temperature that minimises the negative log-likelihood of `labels` under softmax(logits / T).

    A bounded scalar search over log T (the NLL is smooth in it); 1.0 when there are no windows.
    """
    labels = np.asarray(labels, dtype=np.int64)
    if len(labels) == 0:
        return 1.0
    bound = float(np.log(MAX_TEMPERATURE))
    found = minimize_scalar(
        lambda log_t: negative_log_likelihood(logits, labels, float(np.exp(log_t))),
        bounds=(-bound, bound),
        method="bounded",
        options={"xatol": 1e-4},
    )
    return float(np.exp(found.x))


def reliability_bins(probabilities: NDArray, labels: NDArray, bins: int = ECE_BINS) -> dict[str, NDArray]:
    """Per equal-width confidence bin: windows, mean confidence and accuracy (NaN in empty bins)."""
    confidence = probabilities.max(axis=1)
    correct = probabilities.argmax(axis=1) == labels
    index = np.minimum((confidence * bins).astype(np.int64), bins - 1)
    counts = np.bincount(index, minlength=bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_confidence = np.bincount(index, weights=confidence, minlength=bins) / counts
        accuracy = np.bincount(index, weights=correct, minlength=bins) / counts
    edges = np.linspace(0.0, 1.0, bins + 1)
    return {"edges": edges, "counts": counts, "confidence": mean_confidence, "accuracy": accuracy}


def expected_calibration_error(probabilities: NDArray, labels: NDArray, bins: int = ECE_BINS) -> float:
    """Σ over confidence bins of (share of windows) × |accuracy − mean confidence|, on the top class."""
    table = reliability_bins(probabilities, labels, bins)
    filled = table["counts"] > 0
    gaps = np.abs(table["accuracy"][filled] - table["confidence"][filled])
    return float((table["counts"][filled] * gaps).sum() / max(len(labels), 1))


def calibration_figures(probabilities: NDArray, labels: NDArray) -> dict[str, float]:
    """ECE (15 bins), negative log-likelihood and multi-class Brier score of class probabilities."""
    labels = np.asarray(labels, dtype=np.int64)
    if len(labels) == 0:
        return {"ece": float("nan"), "nll": float("nan"), "brier": float("nan")}
    probabilities = np.asarray(probabilities, dtype=np.float64)
    picked = np.clip(probabilities[np.arange(len(labels)), labels], PROBABILITY_FLOOR, 1.0)
    one_hot = np.eye(probabilities.shape[1])[labels]
    return {
        "ece": expected_calibration_error(probabilities, labels),
        "nll": float(-np.log(picked).mean()),
        "brier": float(((probabilities - one_hot) ** 2).sum(axis=1).mean()),
    }


def calibration_report(
    temperature: float, logits: dict[str, NDArray], labels: dict[str, NDArray], fitted_on: str
) -> dict[str, Any]:
    """metrics.json's `calibration` block: the temperature and, per role, the figures before and after it."""
    report: dict[str, Any] = {"method": "temperature", "temperature": temperature, "fitted_on": fitted_on}
    for role, values in logits.items():
        report[role] = {
            "before": calibration_figures(softmax(values, axis=1), labels[role]),
            "after": calibration_figures(softmax(values / temperature, axis=1), labels[role]),
        }
    return report
