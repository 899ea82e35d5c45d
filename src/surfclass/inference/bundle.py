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
from safetensors.torch import load_file, save_file

from surfclass.errors import ConfigError
from surfclass.io import read_json, write_json_atomic
from surfclass.models import create_model
from surfclass.splits.scaling import scaler_from_dict

BUNDLE_FILE = "bundle.json"
WEIGHTS_FILE = "model.safetensors"
FORMAT_VERSION = 1


def library_versions() -> dict[str, str]:
    names = ["surfclass", "torch", "numpy", "pandas", "scikit-learn", "safetensors"]
    return {"python": platform.python_version(), **{n: version(n) for n in names}}


def save_bundle(run_dir: Path, model: torch.nn.Module, meta: dict[str, Any]) -> None:
    """Write the weights, then bundle.json (written last: its presence marks a complete bundle)."""
    tmp = run_dir / f".{WEIGHTS_FILE}.tmp"
    save_file({k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}, str(tmp))
    tmp.replace(run_dir / WEIGHTS_FILE)
    write_json_atomic(run_dir / BUNDLE_FILE, {"format": FORMAT_VERSION, **meta, "versions": library_versions()})


class Predictor:
    """Classifies raw (unscaled) windows of the bundle's feature columns."""

    def __init__(self, model: torch.nn.Module, meta: dict[str, Any], path: Path | None = None) -> None:
        self.model = model.eval()
        self.meta = meta
        self.path = path
        self.scaler = scaler_from_dict(meta["scaler"])
        self._mean = self.scaler.mean_.astype(np.float32)
        self._scale = self.scaler.scale_.astype(np.float32)

    @property
    def classes(self) -> list[str]:
        return list(self.meta["classes"])

    @property
    def feature_names(self) -> list[str]:
        return list(self.meta["features"]["columns"])

    @property
    def seq_len(self) -> int:
        return int(self.meta["seq_len"])

    @property
    def rate(self) -> float:
        return float(self.meta["view"]["rate"])

    def _check(self, windows: np.ndarray) -> np.ndarray:
        windows = np.asarray(windows)
        if windows.ndim == 2:
            windows = windows[None]
        expected = (self.seq_len, len(self.feature_names))
        if windows.ndim != 3 or windows.shape[1:] != expected:
            raise ConfigError(
                f"windows must have shape (batch, {expected[0]}, {expected[1]}) — seq_len × the bundle's columns "
                f"{', '.join(self.feature_names)}; got {windows.shape}"
            )
        if not np.issubdtype(windows.dtype, np.floating):
            raise ConfigError(f"windows must be floating point, got dtype {windows.dtype}")
        return windows

    @torch.inference_mode()
    def predict_proba(self, windows: np.ndarray, batch_size: int = 4096) -> np.ndarray:
        """Class probabilities (batch, classes) of raw windows (batch, seq_len, channels) or one (seq_len, channels)."""
        windows = self._check(windows)
        out = []
        for begin in range(0, len(windows), batch_size):
            chunk = (windows[begin : begin + batch_size].astype(np.float32) - self._mean) / self._scale
            out.append(torch.softmax(self.model(torch.from_numpy(chunk)), dim=-1).numpy())
        return np.concatenate(out) if out else np.empty((0, len(self.classes)), dtype=np.float32)

    def predict(self, windows: np.ndarray) -> np.ndarray:
        """Class names of raw windows."""
        return np.asarray(self.classes)[self.predict_proba(windows).argmax(axis=1)]


def load(path: str | Path) -> Predictor:
    """Rebuild the predictor of a bundle directory (or its bundle.json)."""
    path = Path(path)
    run_dir = path.parent if path.name == BUNDLE_FILE else path
    if not (run_dir / BUNDLE_FILE).is_file():
        raise ConfigError(f"{run_dir} is not a bundle (no {BUNDLE_FILE}); a run that did not finish has none")
    meta = read_json(run_dir / BUNDLE_FILE)
    model = create_model(
        meta["model"]["name"],
        input_dim=len(meta["features"]["columns"]),
        num_classes=len(meta["classes"]),
        seq_len=int(meta["seq_len"]),
        **meta["model"]["params"],
    )
    model.load_state_dict(load_file(str(run_dir / WEIGHTS_FILE)))
    return Predictor(model, meta, run_dir)
