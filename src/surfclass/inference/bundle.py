"""A bundle is a run directory: `model.safetensors` (weights) + `bundle.json` (everything else).

`bundle.json` holds the model name and hyper-parameters, feature names, view and rate, window
length, scaler statistics, class names, split and protocol, data fingerprint, the dataset
definition (constants, derived features) and prepare options, metrics and the versions of the
package and its libraries. No pickle is written or read.

Loading trusts nothing in the directory: `surfclass.inference.meta.validate_meta` checks bundle.json
(format, keys, types, bounds, scaler, dataset name, and that every file it names is a regular file inside
the bundle directory), then the weights file's header is read and the model bundle.json describes is built on
the meta device and compared with it, so no memory is allocated for a model that the weights do not
match. Every problem is a one-line ConfigError naming the file.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors import SafetensorError, safe_open
from safetensors.torch import load_file
from torch import nn
from torch.nn.modules.module import register_module_parameter_registration_hook

from surfclass.errors import ConfigError
from surfclass.inference.meta import (
    BUNDLE_FILE,
    FORMAT_VERSION,
    WEIGHTS_FILE,
    bundle_dir,
    first_line,
    library_versions,
    read_meta,
)
from surfclass.inference.predictor import BasePredictor
from surfclass.io import save_tensors_atomic, write_json_atomic
from surfclass.models import MAHALANOBIS, baseline_function, create_model, is_baseline
from surfclass.models.ensemble import Ensemble, members_of
from surfclass.models.rejection import MahalanobisScore, ScoredModel, score_shapes, score_tensors, split_score_tensors
from surfclass.models.temperature import with_temperature


def save_bundle(
    run_dir: Path, model: torch.nn.Module, meta: dict[str, Any], scores: list[MahalanobisScore] | None = None
) -> None:
    """Write the weights (and the members' Mahalanobis statistics, if it rejects with them), then bundle.json
    (written last: its presence marks a complete bundle)."""
    save_tensors_atomic(run_dir / WEIGHTS_FILE, {**model.state_dict(), **score_tensors(scores or [])})
    write_json_atomic(run_dir / BUNDLE_FILE, {"format": FORMAT_VERSION, **meta, "versions": library_versions()})


class Predictor(BasePredictor):
    """A bundle's PyTorch model with its scaler, feature computation, window length and class names.

    See `BasePredictor` for the two ways in: feature windows (`predict_windows`) and raw channels
    (`predict(frame)`, `predict_table`, `stream`).
    """

    def __init__(
        self,
        model: torch.nn.Module,
        meta: dict[str, Any],
        path: Path | None = None,
        scores: list[MahalanobisScore] | None = None,
    ) -> None:
        super().__init__(meta, path)
        self.model = model.eval()
        #: the model with its logits divided by the temperature: what every runtime runs
        self.calibrated_model = with_temperature(self.model, self.temperature)
        #: for a bundle that rejects with the Mahalanobis score: the model returning (calibrated logits, score)
        self.scored_model = ScoredModel(self.model, scores, self.temperature).eval() if scores else None
        # the training scaler's statistics per feature column (as float32, the model's input type)
        self.mean = np.asarray(meta["scaler"]["mean"], dtype=np.float32)
        self.scale = np.asarray(meta["scaler"]["scale"], dtype=np.float32)

    def scale_windows(self, windows: np.ndarray) -> np.ndarray:
        """Unscaled feature windows (batch, seq_len, features) → the model's standardised input."""
        return (windows - self.mean) / self.scale

    @torch.inference_mode()
    def _probabilities(self, windows: np.ndarray) -> np.ndarray:
        logits = self.calibrated_model(torch.from_numpy(self.scale_windows(windows)))
        return torch.softmax(logits, dim=-1).numpy()

    @torch.inference_mode()
    def _scored(self, windows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.scored_model is None:
            return super()._scored(windows)
        logits, scores = self.scored_model(torch.from_numpy(self.scale_windows(windows)))
        return torch.softmax(logits, dim=-1).numpy(), scores.numpy()


def weights_shapes(path: Path) -> dict[str, tuple[int, ...]]:
    """The tensor names and shapes in a safetensors file's header; the tensors themselves are not read.

    safetensors checks the header against the file (its length, JSON, dtypes, and that the tensors' byte
    ranges cover the file exactly), so an empty, truncated or padded file, or a garbage header, is refused.
    """
    try:
        with safe_open(str(path), framework="pt") as handle:
            names = handle.keys()  # the handle itself is not iterable
            return {name: tuple(handle.get_slice(name).get_shape()) for name in names}
    except (OSError, SafetensorError) as exc:
        raise ConfigError(f"{path}: not a valid safetensors file ({first_line(exc)})") from None


class ParameterBudgetExceeded(Exception):
    """A model under construction registered more parameters than its budget."""


@contextmanager
def parameter_budget(tensors: int, numbers: int) -> Iterator[None]:
    """Stop building models in this thread (ParameterBudgetExceeded) once they register more than `tensors`
    parameters or more than `numbers` parameter elements in all."""
    thread, seen = threading.get_ident(), [0, 0]

    def count(module: nn.Module, name: str, parameter: nn.Parameter) -> None:
        if threading.get_ident() != thread:
            return
        seen[0] += 1
        seen[1] += parameter.numel()
        if seen[0] > tensors or seen[1] > numbers:
            raise ParameterBudgetExceeded

    handle = register_module_parameter_registration_hook(count)
    try:
        yield
    finally:
        handle.remove()


def build_model(meta: dict[str, Any], source: str | Path = BUNDLE_FILE) -> nn.Module:
    """The untrained model that validated bundle metadata describes (one network or an ensemble of members);
    hyper-parameters that build none give a ConfigError naming `source`."""
    model = meta["model"]

    def member() -> nn.Module:
        return create_model(
            model["name"],
            input_dim=len(meta["features"]["columns"]),
            num_classes=len(meta["classes"]),
            seq_len=meta["seq_len"],
            **model["params"],
        )

    try:
        ensemble = model.get("ensemble")
        return Ensemble([member() for _ in range(ensemble["members"])]) if ensemble else member()
    except (ConfigError, TypeError, ValueError, ArithmeticError, RuntimeError) as exc:
        raise ConfigError(
            f"{source}: cannot build the {model['name']} model it describes ({first_line(exc)})"
        ) from None


def _first_difference(expected: dict[str, tuple[int, ...]], found: dict[str, tuple[int, ...]]) -> str | None:
    """How the tensors found in a weights file first differ from those the model expects; None if they agree."""
    missing = [name for name in expected if name not in found]
    unexpected = [name for name in found if name not in expected]
    for names, what in ((missing, "no tensor"), (unexpected, "unexpected tensor")):
        if names:
            more = f" and {len(names) - 1} more" if len(names) > 1 else ""
            return f"{what} {names[0]!r}{more}"
    for name, shape in expected.items():
        if found[name] != shape:
            return f"tensor {name!r} has shape {list(found[name])}, the model needs {list(shape)}"
    return None


def check_weights(meta: dict[str, Any], weights: Path) -> None:
    """A ConfigError unless `weights` holds exactly the tensors (names and shapes) of the model that validated
    bundle metadata describes.

    Only the file's header is read, and the model is built on the meta device (no memory), giving up as soon
    as it has far more parameters than the file: no hyper-parameter can make loading allocate.
    """
    shapes = weights_shapes(weights)
    numbers = sum(math.prod(shape) for shape in shapes.values())
    mismatch = f"{weights}: does not hold the weights {BUNDLE_FILE} describes"
    try:
        with torch.device("meta"), parameter_budget(2 * len(shapes) + 16, 2 * numbers + 1_000_000):
            model = build_model(meta, weights.parent / BUNDLE_FILE)
    except ParameterBudgetExceeded:
        raise ConfigError(
            f"{mismatch} (its model has far more parameters than the file's {len(shapes)} tensors of {numbers} numbers)"
        ) from None
    expected = {n: tuple(t.shape) for n, t in model.state_dict().items()}
    if meta.get("rejection", {}).get("score") == MAHALANOBIS:
        expected.update(score_shapes(model, len(meta["classes"])))
    difference = _first_difference(expected, shapes)
    if difference is not None:
        raise ConfigError(f"{mismatch} ({difference})")


def load(path: str | Path) -> BasePredictor:
    """Rebuild the PyTorch predictor of a bundle directory (or its bundle.json); a baseline's for a baseline bundle.

    bundle.json is validated and the weights file's header checked against it before anything is built
    (see the module docstring). `surfclass.inference.onnx.load_onnx` gives the same predictor running
    onnxruntime instead.
    """
    run_dir = bundle_dir(path)
    meta = read_meta(run_dir)
    if is_baseline(meta["model"]["name"]):
        return baseline_function("load")(run_dir, meta)
    weights = run_dir / WEIGHTS_FILE
    check_weights(meta, weights)
    model = build_model(meta, run_dir / BUNDLE_FILE)
    try:
        tensors, scores = split_score_tensors(load_file(str(weights)), len(members_of(model)))
        model.load_state_dict(tensors)
    except (RuntimeError, OSError, SafetensorError, KeyError) as exc:  # the file changed since its header was checked
        raise ConfigError(f"{weights}: does not hold the weights {BUNDLE_FILE} describes ({first_line(exc)})") from None
    return Predictor(model, meta, run_dir, scores)
