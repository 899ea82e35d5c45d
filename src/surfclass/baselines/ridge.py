"""A ridge classifier over many correlated features, its penalty chosen on the validation windows.

The model is scikit-learn's `RidgeClassifier`: one-vs-all targets ±1, squared loss, an unpenalised
intercept. `RidgeClassifierCV` chooses the penalty by leave-one-out through an SVD of the n × p
feature matrix, which takes hours for n ≈ 50,000 windows and p ≈ 10,000 MiniRocket features on a small
CPU. Here one eigendecomposition of the smaller Gram matrix (p × p, or n × n when there are fewer
windows than features) gives the solution for every penalty at once, and each penalty is scored by the
squared error of its scores on the validation windows: the held-out data the deep models' early
stopping uses, never the test windows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import blas, eigh

#: rows converted to float64 at a time while the Gram matrix accumulates
CHUNK = 4096


@dataclass(frozen=True)
class RidgeFit:
    """Coefficients (classes, features), intercept (classes,), the chosen penalty and every penalty's error."""

    coef: NDArray
    intercept: NDArray
    alpha: float
    val_errors: dict[float, float]


def ridge_targets(labels: NDArray, num_classes: int) -> NDArray:
    """One-vs-all targets: +1 for the window's class, -1 for the others, (windows, classes) float64."""
    return np.where(np.asarray(labels)[:, None] == np.arange(num_classes), 1.0, -1.0)


def fit_ridge(
    features: NDArray,
    labels: NDArray,
    val_features: NDArray,
    val_labels: NDArray,
    num_classes: int,
    alphas: list[float],
) -> RidgeFit:
    """Ridge classifiers for every penalty in `alphas` on (features, labels); the one of least validation error."""
    n, p = features.shape
    if n == 0 or len(val_features) == 0:
        raise ValueError(f"the ridge needs training and validation windows, got {n} and {len(val_features)}")
    mean = features.mean(axis=0, dtype=np.float64)
    targets = ridge_targets(labels, num_classes)
    target_mean = targets.mean(axis=0)
    centred_targets = targets - target_mean
    if n >= p:
        gram = np.zeros((p, p), order="F")
        rhs = np.zeros((p, num_classes))
        for begin in range(0, n, CHUNK):
            rows = features[begin : begin + CHUNK].astype(np.float64) - mean
            gram = blas.dsyrk(1.0, rows.T, beta=1.0, c=gram, overwrite_c=1)  # upper triangle of rowsᵀ rows
            rhs += rows.T @ centred_targets[begin : begin + CHUNK]
        eigenvalues, vectors = eigh(gram, lower=False, driver="evd", overwrite_a=True, check_finite=False)
        eigenvalues = np.clip(eigenvalues, 0.0, None)  # round-off can make a zero eigenvalue slightly negative
        projected = vectors.T @ rhs

        def coefficients(alpha: float) -> NDArray:
            return vectors @ (projected / (eigenvalues + alpha)[:, None])

    else:
        centred = features.astype(np.float64) - mean
        kernel = blas.dsyrk(1.0, centred.T, trans=1)  # upper triangle of centred centredᵀ
        eigenvalues, vectors = eigh(kernel, lower=False, driver="evd", overwrite_a=True, check_finite=False)
        eigenvalues = np.clip(eigenvalues, 0.0, None)
        projected = vectors.T @ centred_targets

        def coefficients(alpha: float) -> NDArray:
            return centred.T @ (vectors @ (projected / (eigenvalues + alpha)[:, None]))

    val_centred = val_features.astype(np.float64) - mean
    val_targets = ridge_targets(val_labels, num_classes)
    errors = {
        float(alpha): float(np.mean((val_centred @ coefficients(float(alpha)) + target_mean - val_targets) ** 2))
        for alpha in alphas
    }
    alpha = min(errors, key=errors.get)
    weights = coefficients(alpha)
    intercept = target_mean - mean @ weights
    return RidgeFit(weights.T.astype(np.float32), intercept.astype(np.float32), alpha, errors)
