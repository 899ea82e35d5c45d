"""A baseline bundle's predictor: the bundle's scaler, then the baseline's features and classifier."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from numpy.typing import NDArray

from surfclass.baselines.base import BaselineModel
from surfclass.errors import ConfigError, SurfclassError
from surfclass.evaluation.calibration import tempered
from surfclass.inference.meta import first_line
from surfclass.inference.predictor import BasePredictor
from surfclass.models import baseline_module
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
        return tempered(self.model.probabilities(scaled), self.temperature)


def load_baseline(run_dir: Path, meta: dict[str, Any]) -> BaselinePredictor:
    """The predictor of a baseline bundle; `meta` is its bundle.json, validated (`surfclass.inference.bundle.read_meta`:
    the state file is a regular file inside `run_dir`). A state its library cannot rebuild is a ConfigError."""
    name, state = meta["model"]["name"], meta["model"]["state"]
    module = baseline_module(name)
    try:
        model = module.load(run_dir, meta["model"])
    except SurfclassError:
        raise
    except Exception as exc:  # LightGBM, safetensors, aeon and malformed state entries each raise their own errors
        raise ConfigError(f"{run_dir / state['file']}: cannot rebuild the {name} model ({first_line(exc)})") from None
    return BaselinePredictor(model, meta, run_dir)
