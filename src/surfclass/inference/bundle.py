"""A bundle is a run directory: `model.safetensors` (weights) + `bundle.json` (everything else).

`bundle.json` holds the model name and hyper-parameters, feature names, view and rate, window
length, scaler statistics, class names, split and protocol, data fingerprint, the dataset
definition (constants, derived features) and prepare options, metrics and the versions of the
package and its libraries. No pickle is written or read.
"""

from __future__ import annotations

import platform
from importlib.metadata import version
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors import SafetensorError
from safetensors.torch import load_file

from surfclass.baselines import is_baseline
from surfclass.errors import ConfigError
from surfclass.inference.predictor import BasePredictor
from surfclass.io import read_json, save_tensors_atomic, write_json_atomic
from surfclass.models import create_model
from surfclass.models.ensemble import Ensemble

BUNDLE_FILE = "bundle.json"
WEIGHTS_FILE = "model.safetensors"
FORMAT_VERSION = 1


def library_versions() -> dict[str, str]:
    names = ["surfclass", "torch", "numpy", "pandas", "scikit-learn", "safetensors"]
    return {"python": platform.python_version(), **{n: version(n) for n in names}}


def save_bundle(run_dir: Path, model: torch.nn.Module, meta: dict[str, Any]) -> None:
    """Write the weights, then bundle.json (written last: its presence marks a complete bundle)."""
    save_tensors_atomic(run_dir / WEIGHTS_FILE, model.state_dict())
    write_json_atomic(run_dir / BUNDLE_FILE, {"format": FORMAT_VERSION, **meta, "versions": library_versions()})


class Predictor(BasePredictor):
    """A bundle's PyTorch model with its scaler, feature computation, window length and class names.

    See `BasePredictor` for the two ways in: feature windows (`predict_windows`) and raw channels
    (`predict(frame)`, `predict_table`, `stream`).
    """

    def __init__(self, model: torch.nn.Module, meta: dict[str, Any], path: Path | None = None) -> None:
        super().__init__(meta, path)
        self.model = model.eval()
        # the training scaler's statistics per feature column (as float32, the model's input type)
        self.mean = np.asarray(meta["scaler"]["mean"], dtype=np.float32)
        self.scale = np.asarray(meta["scaler"]["scale"], dtype=np.float32)

    def scale_windows(self, windows: np.ndarray) -> np.ndarray:
        """Unscaled feature windows (batch, seq_len, features) → the model's standardised input."""
        return (windows - self.mean) / self.scale

    @torch.inference_mode()
    def _probabilities(self, windows: np.ndarray) -> np.ndarray:
        return torch.softmax(self.model(torch.from_numpy(self.scale_windows(windows))), dim=-1).numpy()


def bundle_dir(path: str | Path) -> Path:
    """The bundle directory of `path` (the directory or its bundle.json); a ConfigError if it holds none."""
    path = Path(path)
    run_dir = path.parent if path.name == BUNDLE_FILE else path
    if not (run_dir / BUNDLE_FILE).is_file():
        raise ConfigError(f"{run_dir} is not a bundle (no {BUNDLE_FILE}); a run that did not finish has none")
    return run_dir


def load(path: str | Path) -> BasePredictor:
    """Rebuild the PyTorch predictor of a bundle directory (or its bundle.json); a baseline's for a baseline bundle.

    `surfclass.inference.onnx.load_onnx` gives the same predictor running onnxruntime instead.
    """
    run_dir = bundle_dir(path)
    meta = read_json(run_dir / BUNDLE_FILE)
    if is_baseline(meta["model"]["name"]):
        from surfclass.baselines.predictor import load_baseline

        return load_baseline(run_dir, meta)

    def member() -> torch.nn.Module:
        return create_model(
            meta["model"]["name"],
            input_dim=len(meta["features"]["columns"]),
            num_classes=len(meta["classes"]),
            seq_len=int(meta["seq_len"]),
            **meta["model"]["params"],
        )

    ensemble = meta["model"].get("ensemble")
    model = Ensemble([member() for _ in range(ensemble["members"])]) if ensemble else member()
    try:
        model.load_state_dict(load_file(str(run_dir / WEIGHTS_FILE)))
    except (RuntimeError, OSError, SafetensorError) as exc:  # missing, unreadable or mismatched weights
        first = str(exc).strip().splitlines()[0]
        raise ConfigError(
            f"{run_dir / WEIGHTS_FILE}: does not hold the weights bundle.json describes ({first})"
        ) from None
    return Predictor(model, meta, run_dir)
