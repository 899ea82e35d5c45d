"""Classification metrics against a loop-by-loop reference, and the plots they feed."""

import math

import numpy as np
import pytest
from PIL import Image

from surfclass.evaluation.metrics import classification_metrics, paired_accuracy_difference
from surfclass.evaluation.plots import plot_confusion, plot_curves

CLASSES = ["asphalt", "grass", "snow", "tiles"]


def reference_metrics(y_true: list[int], y_pred: list[int], n_classes: int) -> dict:
    """The confusion matrix and per-class (precision, recall, F1, support) by plain loops; 0 where undefined."""
    confusion = [[0] * n_classes for _ in range(n_classes)]
    for t, p in zip(y_true, y_pred, strict=True):
        confusion[t][p] += 1
    per_class = []
    for k in range(n_classes):
        tp = confusion[k][k]
        predicted = sum(confusion[i][k] for i in range(n_classes))
        actual = sum(confusion[k])
        precision = tp / predicted if predicted else 0.0
        recall = tp / actual if actual else 0.0
        f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
        per_class.append((precision, recall, f1, actual))
    return {"confusion": confusion, "per_class": per_class}


def test_metrics_match_a_loop_reference():
    rng = np.random.default_rng(3)
    y_true = rng.integers(0, 3, size=200)  # class 3 ("tiles") has no support
    y_pred = np.where(rng.random(200) < 0.7, y_true, rng.integers(0, 4, size=200))
    metrics = classification_metrics(y_true, y_pred, CLASSES)
    reference = reference_metrics(y_true.tolist(), y_pred.tolist(), len(CLASSES))

    assert metrics["windows"] == 200
    assert metrics["accuracy"] == pytest.approx(float(np.mean(y_true == y_pred)))
    assert metrics["confusion"] == reference["confusion"]
    for name, (precision, recall, f1, support) in zip(CLASSES, reference["per_class"], strict=True):
        scores = metrics["per_class"][name]
        assert scores["precision"] == pytest.approx(precision)
        assert scores["recall"] == pytest.approx(recall)
        assert scores["f1"] == pytest.approx(f1)
        assert scores["support"] == support
    assert metrics["per_class"]["tiles"]["support"] == 0
    macro_f1 = np.mean([f1 for _, _, f1, _ in reference["per_class"]])
    assert metrics["macro"]["f1"] == pytest.approx(macro_f1)
    supports = np.array([s for *_, s in reference["per_class"]])
    weighted_recall = np.dot([r for _, r, _, _ in reference["per_class"]], supports) / supports.sum()
    assert metrics["weighted"]["recall"] == pytest.approx(weighted_recall)


def test_metrics_of_no_windows_have_nan_accuracy_and_an_empty_confusion():
    metrics = classification_metrics(np.array([], dtype=int), np.array([], dtype=int), CLASSES[:2])
    assert metrics["windows"] == 0
    assert math.isnan(metrics["accuracy"])
    assert metrics["confusion"] == [[0, 0], [0, 0]]
    assert metrics["per_class"]["grass"] == {"precision": 0.0, "recall": 0.0, "f1": 0.0, "support": 0}
    assert all(math.isnan(metrics[average][score]) for average in ("macro", "weighted") for score in ("f1", "recall"))


def test_plots_write_png_files_and_leave_no_temporary_file(tmp_path):
    confusion_path = tmp_path / "confusion.png"
    plot_confusion([[5, 1, 0, 0], [0, 4, 2, 0], [1, 0, 7, 0], [0, 0, 0, 0]], CLASSES, confusion_path, "test")
    curves_path = tmp_path / "curves.png"
    history = [
        {"epoch": e, "train_loss": 1.0 / e, "val_loss": 1.2 / e, "val_accuracy": 0.5 + e / 20, "lr": 1e-3 / e}
        for e in range(1, 6)
    ]
    plot_curves(history, curves_path, "curves")

    assert sorted(p.name for p in tmp_path.iterdir()) == ["confusion.png", "curves.png"]
    for path in (confusion_path, curves_path):
        with Image.open(path) as image:
            assert image.format == "PNG"
            assert min(image.size) > 100


def test_paired_difference_standard_error_against_its_two_closed_forms():
    rng = np.random.default_rng(3)
    correct, baseline = rng.random(600) < 0.9, rng.random(600) < 0.85
    # one window per group: the standard error of a mean of independent differences
    difference, error = paired_accuracy_difference(correct, baseline, np.arange(600))
    d = correct.astype(float) - baseline
    assert difference == pytest.approx(d.mean())
    assert error == pytest.approx(d.std(ddof=1) / math.sqrt(600))
    # 40 groups of 15 windows (labelled in any order): the standard error of the 40 group means
    groups = rng.permutation(np.repeat(np.arange(100, 140), 15))
    difference, error = paired_accuracy_difference(correct, baseline, groups)
    means = np.array([d[groups == g].mean() for g in range(100, 140)])
    assert difference == pytest.approx(means.mean())
    assert error == pytest.approx(means.std(ddof=1) / math.sqrt(40))
    # correlated windows widen it: the same differences grouped by their sign
    assert paired_accuracy_difference(correct, baseline, np.sign(d).astype(int))[1] > error
    assert paired_accuracy_difference(correct, baseline, np.zeros(600, int))[1] == math.inf
    with pytest.raises(ValueError, match="600 windows but 3 group labels"):
        paired_accuracy_difference(correct, baseline, np.arange(3))
