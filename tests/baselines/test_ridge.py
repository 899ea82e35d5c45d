"""The validation-chosen ridge against scikit-learn's RidgeClassifier, primal (n ≥ p) and dual (n < p)."""

import numpy as np
import pytest
from sklearn.linear_model import RidgeClassifier

from surfclass.baselines.ridge import CHUNK, fit_ridge, ridge_targets

ALPHAS = [0.01, 1.0, 100.0]


def problem(n: int, p: int, seed: int):
    rng = np.random.default_rng(seed)
    labels = rng.integers(0, 3, n + 60)
    features = (rng.normal(size=(n + 60, p)) + 2.0).astype(np.float32)  # not centred: the intercept matters
    features[:, 0] += 0.8 * labels
    features[:, 1] -= 0.5 * (labels == 2)
    return features[:n], labels[:n], features[n:], labels[n:]


@pytest.mark.parametrize(("n", "p"), [(CHUNK + 500, 40), (90, 300)])
def test_every_penalty_matches_scikit_learn_and_the_least_validation_error_wins(n, p):
    features, labels, val_features, val_labels = problem(n, p, seed=n)
    fit = fit_ridge(features, labels, val_features, val_labels, 3, ALPHAS)
    errors = {}
    for alpha in ALPHAS:
        reference = RidgeClassifier(alpha=alpha, solver="svd").fit(features.astype(np.float64), labels)
        scores = reference.decision_function(val_features.astype(np.float64))
        errors[alpha] = float(np.mean((scores - ridge_targets(val_labels, 3)) ** 2))
        assert fit.val_errors[alpha] == pytest.approx(errors[alpha], rel=1e-6)
        if alpha == fit.alpha:
            np.testing.assert_allclose(fit.coef, reference.coef_, rtol=1e-4, atol=1e-6)
            np.testing.assert_allclose(fit.intercept, reference.intercept_, rtol=1e-4, atol=1e-6)
    assert fit.alpha == min(errors, key=errors.get)
    assert fit.coef.shape == (3, p) and fit.coef.dtype == np.float32 and fit.intercept.shape == (3,)


def test_penalties_differ_and_a_strong_one_shrinks_the_weights():
    features, labels, val_features, val_labels = problem(300, 250, seed=3)
    fit = fit_ridge(features, labels, val_features, val_labels, 3, ALPHAS)
    assert len(set(fit.val_errors.values())) == 3
    strong = fit_ridge(features, labels, val_features, val_labels, 3, [1e6])
    assert np.abs(strong.coef).max() < 1e-3 < np.abs(fit.coef).max()


def test_validation_windows_are_required():
    features, labels, val_features, _ = problem(50, 10, seed=0)
    with pytest.raises(ValueError, match="needs training and validation windows, got 50 and 0"):
        fit_ridge(features, labels, val_features[:0], labels[:0], 3, ALPHAS)
