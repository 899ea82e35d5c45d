"""A baseline bundle's predictor: the bundle's scaler, then the baseline's features and classifier."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from numpy.typing import NDArray

from surfclass.baselines import baseline_module
from surfclass.baselines.base import BaselineModel
from surfclass.inference.predictor import BasePredictor
from surfclass.splits.scaling import scale, scaler_from_dict


class BaselinePredictor(BasePredictor):
    """Classifies windows like a deep bundle's `Predictor` (same inputs, streams and tables).

    Windows are scaled exactly as in training (float64, then float32), so a bundle reproduces the
    predictions of its run. MiniRocket's probabilities are the softmax of its ridge decision function.
    """

    def __init__(self, model: BaselineModel, meta: dict[str, Any], path: Path | None = None) -> None:
        super().__init__(meta, path)
        self.model = model
        self.scaler = scaler_from_dict(meta["scaler"])

    def _probabilities(self, windows: NDArray) -> NDArray:
        scaled = scale(self.scaler, windows.reshape(-1, windows.shape[2])).reshape(windows.shape)
        return self.model.probabilities(scaled)


def load_baseline(run_dir: Path, meta: dict[str, Any]) -> BaselinePredictor:
    """The predictor of a baseline bundle (its bundle.json read into `meta`)."""
    model = baseline_module(meta["model"]["name"]).load(run_dir, meta["model"])
    return BaselinePredictor(model, meta, run_dir)
