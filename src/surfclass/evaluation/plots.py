"""PNG plots: confusion matrix, learning curves and reliability diagram (matplotlib, headless)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy.special import softmax

from surfclass.evaluation.calibration import ECE_BINS, calibration_figures, reliability_bins
from surfclass.io import replacing


def save_figure(figure: plt.Figure, path: Path) -> None:
    """Save atomically (temporary file, then rename) and close the figure."""
    with replacing(path, suffix=".png") as tmp:
        figure.savefig(tmp, dpi=120, bbox_inches="tight")
    plt.close(figure)


def plot_confusion(confusion: list[list[int]], classes: list[str], path: Path, title: str) -> None:
    """Row-normalised confusion matrix with counts."""
    counts = np.asarray(confusion)
    share = counts / np.maximum(counts.sum(axis=1, keepdims=True), 1)
    size = 1.0 + 0.7 * len(classes)
    figure, axes = plt.subplots(figsize=(size + 1.5, size))
    image = axes.imshow(share, cmap="Blues", vmin=0, vmax=1)
    axes.set_xticks(range(len(classes)), classes, rotation=45, ha="right")
    axes.set_yticks(range(len(classes)), classes)
    axes.set_xlabel("predicted")
    axes.set_ylabel("true")
    axes.set_title(title)
    for i in range(len(classes)):
        for j in range(len(classes)):
            colour = "white" if share[i, j] > 0.5 else "black"
            axes.text(j, i, f"{share[i, j]:.2f}\n{counts[i, j]}", ha="center", va="center", fontsize=7, color=colour)
    figure.colorbar(image, ax=axes, fraction=0.046)
    save_figure(figure, path)


def plot_curves(history: list[dict[str, Any]], path: Path, title: str) -> None:
    """Training and validation loss, validation accuracy and learning rate per epoch."""
    epochs = [h["epoch"] for h in history]
    figure, (loss_axes, acc_axes) = plt.subplots(1, 2, figsize=(10, 3.6))
    loss_axes.plot(epochs, [h["train_loss"] for h in history], label="train")
    loss_axes.plot(epochs, [h["val_loss"] for h in history], label="validation")
    loss_axes.set_xlabel("epoch")
    loss_axes.set_ylabel("cross-entropy")
    loss_axes.legend()
    acc_axes.plot(epochs, [h["val_accuracy"] for h in history], color="tab:green", label="validation accuracy")
    acc_axes.set_xlabel("epoch")
    acc_axes.set_ylabel("accuracy")
    lr_axes = acc_axes.twinx()
    lr_axes.plot(epochs, [h["lr"] for h in history], color="tab:gray", linestyle="--", label="learning rate")
    lr_axes.set_yscale("log")
    lr_axes.set_ylabel("learning rate")
    figure.suptitle(title)
    save_figure(figure, path)


def plot_reliability(logits: np.ndarray, labels: np.ndarray, temperature: float, path: Path, title: str) -> None:
    """Reliability diagram: accuracy against confidence per bin, before and after the temperature."""
    figure, axes = plt.subplots(figsize=(4.6, 4.2))
    axes.plot([0, 1], [0, 1], color="tab:gray", linestyle=":", label="perfect")
    width = 1.0 / ECE_BINS
    for scale, name, colour, shift in ((1.0, "raw", "tab:red", -0.25), (temperature, "calibrated", "tab:blue", 0.25)):
        probabilities = softmax(logits / scale, axis=1)
        table = reliability_bins(probabilities, labels)
        centres = (table["edges"][:-1] + table["edges"][1:]) / 2 + shift * width
        filled = table["counts"] > 0
        ece = calibration_figures(probabilities, labels)["ece"]
        label = f"{name} (T = {scale:.2f}), ECE {ece:.3f}"
        axes.bar(centres[filled], table["accuracy"][filled], width=width / 2, color=colour, alpha=0.7, label=label)
    axes.set_xlim(0, 1)
    axes.set_ylim(0, 1)
    axes.set_xlabel("confidence (top-class probability)")
    axes.set_ylabel("accuracy")
    axes.set_title(title, fontsize=9)
    axes.legend(fontsize=7, loc="upper left")
    save_figure(figure, path)
