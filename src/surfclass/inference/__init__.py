"""Trained classifiers as self-contained bundles, and predictors rebuilt from them."""

from surfclass.inference.bundle import BUNDLE_FILE, WEIGHTS_FILE, Predictor, load, save_bundle

__all__ = ["BUNDLE_FILE", "WEIGHTS_FILE", "Predictor", "load", "save_bundle"]
