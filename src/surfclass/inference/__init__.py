"""Trained classifiers as self-contained bundles, and predictors rebuilt from them.

`load(path)` gives a PyTorch `Predictor`; `surfclass.inference.onnx.load_onnx(path)` the same API on
onnxruntime. Both classify feature windows (`predict_windows`), raw-channel frames (`predict`,
`predict_table`) and live streams (`stream`).
"""

from surfclass.inference.bundle import BUNDLE_FILE, WEIGHTS_FILE, Predictor, load, save_bundle
from surfclass.inference.features import FeatureFrame, InputPlan, Source
from surfclass.inference.predictor import BasePredictor
from surfclass.inference.stream import Prediction, StreamingPredictor

__all__ = [
    "BUNDLE_FILE",
    "WEIGHTS_FILE",
    "BasePredictor",
    "FeatureFrame",
    "InputPlan",
    "Prediction",
    "Predictor",
    "Source",
    "StreamingPredictor",
    "load",
    "save_bundle",
]
