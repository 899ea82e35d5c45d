"""Trained classifiers as self-contained bundles, and predictors rebuilt from them.

`load(path)` gives a PyTorch `Predictor`; `surfclass.inference.onnx.load_onnx(path)` the same API on
onnxruntime (without PyTorch). Both classify feature windows (`predict_windows`), raw-channel frames
(`predict`, `predict_table`) and live streams (`stream`). The names below are imported on first use, so that
the ONNX path never imports PyTorch.
"""

from __future__ import annotations

import importlib
from typing import Any

#: where each public name lives
_EXPORTS = {
    "BUNDLE_FILE": "surfclass.inference.meta",
    "WEIGHTS_FILE": "surfclass.inference.meta",
    "Predictor": "surfclass.inference.bundle",
    "load": "surfclass.inference.bundle",
    "save_bundle": "surfclass.inference.bundle",
    "FeatureFrame": "surfclass.inference.features",
    "InputPlan": "surfclass.inference.features",
    "Source": "surfclass.inference.features",
    "BasePredictor": "surfclass.inference.predictor",
    "Prediction": "surfclass.inference.stream",
    "StreamingPredictor": "surfclass.inference.stream",
}


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'surfclass.inference' has no attribute {name!r}")
    return getattr(importlib.import_module(_EXPORTS[name]), name)


__all__ = sorted(_EXPORTS)
