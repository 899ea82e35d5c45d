"""ONNX export of a bundle (`pip install 'surfclass[train,onnx]'`) and a predictor that runs it with onnxruntime
(`pip install 'surfclass[runtime]'`, no PyTorch).

The exported graph maps unscaled feature windows `windows` (batch, seq_len, features), float32,
with a dynamic batch axis, to `logits` and `probabilities` (batch, classes): the bundle's scaler,
model, calibration temperature and softmax in one graph. It is exported from the model in eval mode with the TorchScript
exporter (`dynamo=False`), opset 17 by default, which handles all four models (GRU, Conv1d,
TransformerEncoder, the pure-PyTorch Mamba2 path) without workarounds; `check_export` compares
onnxruntime with PyTorch. The model file carries the bundle's metadata (bundle.json) and the sha256
of its weights, so an `OnnxPredictor` needs the .onnx file only.

Running an exported model (`load_onnx`, `OnnxPredictor`) needs numpy, pandas and onnxruntime, not PyTorch:
the export functions import it when they run.
"""

from __future__ import annotations

import importlib
import io
import json
import warnings
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from surfclass.errors import ConfigError
from surfclass.inference.meta import WEIGHTS_FILE, bundle_dir, bundle_file, first_line, validate_meta
from surfclass.inference.predictor import BasePredictor
from surfclass.io import replacing, sha256_file
from surfclass.models import MAX_PROBABILITY

if TYPE_CHECKING:
    from torch import nn

    from surfclass.inference.bundle import Predictor

ONNX_FILE = "model.onnx"
DEFAULT_OPSET = 17
INPUT = "windows"
OUTPUTS = ("logits", "probabilities")
#: the third output of a bundle that rejects with the Mahalanobis score: that score per window
SCORE = "score"
META_KEY = "surfclass.bundle"
WEIGHTS_KEY = "surfclass.weights_sha256"
#: the extra that installs each optional module `require` imports (this file's, and training's tensorboard)
EXTRAS = {"onnx": "onnx", "onnxruntime": "runtime", "tensorboard": "tensorboard"}


def require(module: str, purpose: str) -> ModuleType:
    """Import an optional module, or raise a ConfigError naming the extra that installs it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise ConfigError(f"{purpose} needs the {module} package: pip install 'surfclass[{EXTRAS[module]}]'") from None


def exported_model(predictor: Predictor) -> nn.Module:
    """Unscaled feature windows → (logits, probabilities[, score]): the bundle's scaler, model, temperature and
    softmax as one module (the logits are the calibrated ones, divided by the temperature), with the Mahalanobis
    score for a bundle that rejects with it."""
    import torch

    class ExportedModel(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.model = (predictor.scored_model or predictor.calibrated_model).eval()
            self.scored = predictor.scored_model is not None
            self.register_buffer("mean", torch.from_numpy(predictor.mean))
            self.register_buffer("scale", torch.from_numpy(predictor.scale))

        def forward(self, windows: torch.Tensor) -> tuple[torch.Tensor, ...]:
            outputs = self.model((windows - self.mean) / self.scale)
            logits, extra = (outputs[0], outputs[1:]) if self.scored else (outputs, ())
            return logits, torch.softmax(logits, dim=-1), *extra

    return ExportedModel().eval()


def output_names(predictor: Predictor) -> list[str]:
    """The exported model's outputs: logits and probabilities, and the score of a Mahalanobis bundle."""
    return [*OUTPUTS, SCORE] if predictor.scored_model is not None else list(OUTPUTS)


def synthetic_windows(predictor: BasePredictor, count: int, seed: int = 0) -> NDArray:
    """Random float32 windows with the bundle's feature means and spreads (scaler statistics)."""
    scaler = predictor.meta["scaler"]
    mean, scale = np.asarray(scaler["mean"]), np.asarray(scaler["scale"])
    noise = np.random.default_rng(seed).standard_normal((count, predictor.seq_len, len(mean)))
    return (mean + scale * noise).astype(np.float32)


def require_deep(predictor: BasePredictor) -> Predictor:
    """The predictor itself if it runs a PyTorch model; a ConfigError for a classical baseline's bundle."""
    from surfclass.inference.bundle import Predictor

    if not isinstance(predictor, Predictor):
        raise ConfigError(
            f"{predictor.meta['model']['name']} is a classical baseline: ONNX export and the latency benchmark "
            "are for the PyTorch models (rnn, cnn, transformer, mamba)"
        )
    return predictor


def onnx_bytes(predictor: Predictor, opset: int = DEFAULT_OPSET) -> bytes:
    """The serialised ONNX model of a PyTorch predictor, with the bundle metadata attached."""
    import torch

    onnx = require("onnx", "ONNX export")
    if opset < DEFAULT_OPSET:
        raise ConfigError(f"opset must be >= {DEFAULT_OPSET} (LayerNormalization, used by the models), got {opset}")
    module = exported_model(predictor)
    example = torch.from_numpy(synthetic_windows(predictor, 2))
    buffer = io.BytesIO()
    with warnings.catch_warnings(), torch.no_grad():
        warnings.simplefilter("ignore")  # the TorchScript exporter's deprecation notice and tracer shape notes
        torch.onnx.export(
            module,
            (example,),
            buffer,
            dynamo=False,
            opset_version=opset,
            input_names=[INPUT],
            output_names=output_names(predictor),
            dynamic_axes={name: {0: "batch"} for name in (INPUT, *output_names(predictor))},
        )
    model = onnx.load_from_string(buffer.getvalue())
    weights = predictor.path / WEIGHTS_FILE if predictor.path is not None else None
    properties = {META_KEY: json.dumps(predictor.meta)}
    if weights is not None and weights.is_file():
        properties[WEIGHTS_KEY] = sha256_file(weights)
    for key, value in properties.items():
        model.metadata_props.add(key=key, value=value)
    model.doc_string = f"surfclass {predictor.meta['model']['name']} on {predictor.meta['features']['name']}"
    return model.SerializeToString()


def export_onnx(bundle: str | Path, out: str | Path | None = None, opset: int = DEFAULT_OPSET) -> Path:
    """Export a bundle's model to ONNX (default `<bundle>/model.onnx`), written atomically; returns the path."""
    from surfclass.inference.bundle import load

    predictor = require_deep(load(bundle))
    target = Path(out) if out is not None else bundle_dir(bundle) / ONNX_FILE
    data = onnx_bytes(predictor, opset)
    with replacing(target) as tmp:
        tmp.write_bytes(data)
    return target


class OnnxPredictor(BasePredictor):
    """A bundle's exported model run by onnxruntime, with the same window, frame and stream API as `Predictor`."""

    def __init__(self, model: bytes | str | Path, threads: int | None = None, path: Path | None = None) -> None:
        ort = require("onnxruntime", "the ONNX runtime path")
        options = ort.SessionOptions()
        if threads is not None:
            options.intra_op_num_threads = threads
            options.inter_op_num_threads = 1
        source = model if isinstance(model, bytes) else str(model)
        label = "the model" if isinstance(model, bytes) else str(model)
        try:
            self.session = ort.InferenceSession(source, sess_options=options, providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime raises its own types: unreadable, not ONNX, unsupported
            raise ConfigError(f"{label}: onnxruntime cannot load it ({first_line(exc)})") from None
        properties = self.session.get_modelmeta().custom_metadata_map
        if META_KEY not in properties:
            raise ConfigError(f"{label} was not exported by surfclass")
        try:
            meta = json.loads(properties[META_KEY])
        except ValueError as exc:
            raise ConfigError(f"{label}: its {META_KEY} metadata is not JSON ({first_line(exc)})") from None
        super().__init__(validate_meta(meta, source=f"{label} ({META_KEY} metadata)"), path)
        self.weights_sha256 = properties.get(WEIGHTS_KEY)
        self.scored = SCORE in {output.name for output in self.session.get_outputs()}
        if self.scored != (self.rejection_score != MAX_PROBABILITY):
            raise ConfigError(
                f"{label}: its outputs do not match the {self.rejection_score} rejection its metadata names; "
                "export again"
            )

    def _probabilities(self, windows: NDArray) -> NDArray:
        return self.session.run([OUTPUTS[1]], {INPUT: windows})[0]

    def _scored(self, windows: NDArray) -> tuple[NDArray, NDArray]:
        if not self.scored:
            return super()._scored(windows)
        probabilities, scores = self.session.run([OUTPUTS[1], SCORE], {INPUT: windows})
        return probabilities, scores

    def logits(self, windows: NDArray) -> NDArray:
        """Raw model outputs (batch, classes) of unscaled float32 feature windows (batch, seq_len, features)."""
        return self.session.run([OUTPUTS[0]], {INPUT: self._check(windows).astype(np.float32)})[0]


def load_onnx(path: str | Path, threads: int | None = None) -> OnnxPredictor:
    """An onnxruntime predictor of a .onnx file, or of a bundle directory (or its bundle.json).

    A bundle uses its `model.onnx` (see `surfclass export`) when present and made from its current
    weights, else exports the model in memory. `threads`: onnxruntime intra-op threads (its default if None).
    """
    path = Path(path)
    if path.suffix == ".onnx":
        return OnnxPredictor(path, threads)
    run_dir = bundle_dir(path)
    exported = run_dir / ONNX_FILE
    if exported.is_file() or exported.is_symlink():
        predictor = OnnxPredictor(bundle_file(run_dir, ONNX_FILE), threads, run_dir)
        if predictor.weights_sha256 != sha256_file(bundle_file(run_dir, WEIGHTS_FILE)):
            raise ConfigError(f"{exported} was exported from other weights than {run_dir / WEIGHTS_FILE}; export again")
        return predictor
    from surfclass.inference.bundle import load  # no model.onnx: export it in memory (needs PyTorch)

    return OnnxPredictor(onnx_bytes(require_deep(load(run_dir))), threads, run_dir)


def check_export(predictor: Predictor, exported: OnnxPredictor, windows: NDArray | None = None) -> dict[str, Any]:
    """Largest absolute differences of onnxruntime's logits and probabilities from PyTorch's on `windows` (and
    the largest relative one of the Mahalanobis scores, for a bundle that rejects with them).

    Without `windows`, 256 synthetic ones drawn from the bundle's scaler statistics.
    """
    import torch

    windows = synthetic_windows(predictor, 256) if windows is None else np.asarray(windows, dtype=np.float32)
    with torch.inference_mode():
        logits = predictor.calibrated_model(torch.from_numpy(predictor.scale_windows(windows))).numpy()
    probabilities, scores = predictor.predict_windows_scored(windows)
    exported_probabilities, exported_scores = exported.predict_windows_scored(windows)
    report = {
        "windows": len(windows),
        "max_abs_logits": float(np.abs(exported.logits(windows) - logits).max()),
        "max_abs_probabilities": float(np.abs(exported_probabilities - probabilities).max()),
    }
    if predictor.scored_model is not None:
        report["max_rel_scores"] = float((np.abs(exported_scores - scores) / np.maximum(np.abs(scores), 1.0)).max())
    return report
