"""What every baseline module provides, and batch-wise feature extraction over a window set.

A baseline module has `DEFAULT_PARAMS`, `fit(train, val, columns, num_classes, params, seed, threads)`
returning a `BaselineModel`, and `load(run_dir, model)` rebuilding it from bundle.json's `model` entry
(name, params and the state its `save` returned).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from surfclass.inference.predictor import BATCH_SIZE
from surfclass.windows import WindowSet


class BaselineModel(Protocol):
    def probabilities(self, windows: NDArray) -> NDArray:
        """Class probabilities (batch, classes) of scaled float32 windows (batch, seq_len, channels)."""

    def save(self, run_dir: Path) -> dict[str, Any]:
        """Write the fitted state into the run directory (never pickle); returns what bundle.json records of it."""

    def summary(self) -> dict[str, Any]:
        """Training figures for metrics.json: epochs, best_epoch, stopped_early, features and parameters."""


def window_features(windows: WindowSet, transform: Callable[[NDArray], NDArray]) -> NDArray:
    """`transform` of every window (at least one), computed BATCH_SIZE windows at a time into one array."""
    out = None
    for begin, (x, _) in zip(range(0, len(windows), BATCH_SIZE), windows.batches(BATCH_SIZE), strict=True):
        features = transform(x)
        if out is None:
            out = np.empty((len(windows), features.shape[1]), dtype=features.dtype)
        out[begin : begin + len(x)] = features
    return out
