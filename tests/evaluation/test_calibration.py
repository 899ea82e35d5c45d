"""Calibration: the fitted temperature, ECE / NLL / Brier against slow references, the reliability plot."""

import numpy as np
import pytest
import torch
from scipy.special import softmax
from sklearn.metrics import log_loss

from surfclass.evaluation.calibration import (
    calibration_figures,
    calibration_report,
    expected_calibration_error,
    fit_temperature,
)
from surfclass.evaluation.plots import plot_reliability
from surfclass.models.temperature import TemperatureScaled, with_temperature


def sampled(temperature: float, windows: int = 20_000, classes: int = 5, seed: int = 0):
    """Logits and labels drawn from softmax(logits / temperature): calibrated exactly at that temperature."""
    rng = np.random.default_rng(seed)
    logits = rng.normal(0.0, 3.0, (windows, classes))
    probabilities = softmax(logits / temperature, axis=1)
    labels = np.array([rng.choice(classes, p=p) for p in probabilities])
    return logits, labels


@pytest.mark.parametrize("true_temperature", [0.5, 1.0, 2.5])
def test_fit_temperature_recovers_the_generating_temperature(true_temperature):
    logits, labels = sampled(true_temperature)
    assert fit_temperature(logits, labels) == pytest.approx(true_temperature, rel=0.05)


def test_fit_temperature_of_no_windows_is_one():
    assert fit_temperature(np.empty((0, 3)), np.empty(0, dtype=np.int64)) == 1.0


def slow_ece(probabilities, labels, bins=15):
    total = 0.0
    for k in range(bins):
        low, high = k / bins, (k + 1) / bins
        inside = [
            i for i, p in enumerate(probabilities) if (low <= p.max() < high) or (k == bins - 1 and p.max() == 1.0)
        ]
        if inside:
            accuracy = np.mean([probabilities[i].argmax() == labels[i] for i in inside])
            confidence = np.mean([probabilities[i].max() for i in inside])
            total += len(inside) / len(labels) * abs(accuracy - confidence)
    return total


def test_figures_match_slow_references():
    logits, labels = sampled(1.0, windows=600, classes=4, seed=3)
    probabilities = softmax(logits * 1.7, axis=1)  # overconfident
    figures = calibration_figures(probabilities, labels)
    assert figures["ece"] == pytest.approx(slow_ece(probabilities, labels), abs=1e-12)
    assert figures["nll"] == pytest.approx(log_loss(labels, probabilities, labels=range(4)), rel=1e-9)
    brier = np.mean([sum((p[c] - (c == y)) ** 2 for c in range(4)) for p, y in zip(probabilities, labels, strict=True)])
    assert figures["brier"] == pytest.approx(brier, rel=1e-12)


def test_temperature_scaling_calibrates_an_overconfident_model_and_keeps_argmax():
    logits, labels = sampled(1.0, seed=1)
    overconfident = logits * 3.0  # its calibrating temperature is 3
    temperature = fit_temperature(overconfident[:10_000], labels[:10_000])
    report = calibration_report(
        temperature, {"test": overconfident[10_000:]}, {"test": labels[10_000:]}, "validation windows"
    )
    assert temperature == pytest.approx(3.0, rel=0.05)
    before, after = report["test"]["before"], report["test"]["after"]
    assert before["ece"] > 0.1 and after["ece"] < 0.02
    assert after["nll"] < before["nll"] and after["brier"] < before["brier"]
    scaled = softmax(overconfident / temperature, axis=1)
    assert np.array_equal(scaled.argmax(axis=1), overconfident.argmax(axis=1))


def test_temperature_scaled_module_divides_logits_and_keeps_argmax():
    torch.manual_seed(0)
    model = torch.nn.Linear(6, 4)
    x = torch.randn(50, 6)
    scaled = TemperatureScaled(model, 2.0)
    assert torch.allclose(scaled(x), model(x) / 2.0)
    assert torch.equal(scaled(x).argmax(1), model(x).argmax(1))
    assert with_temperature(model, 1.0) is model
    assert set(scaled.state_dict()) == {f"model.{k}" for k in model.state_dict()}
    with pytest.raises(ValueError, match="positive"):
        TemperatureScaled(model, 0.0)


def test_expected_calibration_error_is_zero_for_exact_confidence():
    probabilities = np.array([[1.0, 0.0]] * 10)
    assert expected_calibration_error(probabilities, np.zeros(10, dtype=np.int64)) == 0.0
    assert expected_calibration_error(probabilities, np.ones(10, dtype=np.int64)) == 1.0


def test_reliability_plot_is_written(tmp_path):
    logits, labels = sampled(1.0, windows=500, seed=2)
    path = tmp_path / "reliability.png"
    plot_reliability(logits * 2, labels, 2.0, path, "test")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
