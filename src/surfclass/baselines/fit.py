"""Train a baseline the way `surfclass.training.train` trains a deep model, and write the same run directory.

Same windows (the deep models' feature set, split, scaler and `train_stride`), same metrics.json
schema (val and test metrics, `training` figures), confusion.png and a bundle: bundle.json with the
deep bundles' fields plus the baseline's state, and the state's own files (never pickle).
"""

from __future__ import annotations

import time
from contextlib import nullcontext
from importlib.metadata import version
from pathlib import Path
from typing import Any

import numpy as np

from surfclass.baselines.base import BaselineModel
from surfclass.datasets.store import PreparedDataset
from surfclass.errors import ConfigError
from surfclass.evaluation.calibration import calibration_report, fit_temperature, probability_logits, tempered
from surfclass.evaluation.chunks import assign_chunks, chunk_report, predictions_frame, write_predictions
from surfclass.evaluation.metrics import classification_metrics
from surfclass.evaluation.open_set import FALSE_REJECTION, max_probability, rejection_report, rejection_threshold
from surfclass.evaluation.plots import plot_confusion, plot_reliability
from surfclass.inference.meta import BUNDLE_FILE, FORMAT_VERSION, bundle_meta, library_versions
from surfclass.inference.predictor import BATCH_SIZE
from surfclass.io import write_json_atomic
from surfclass.models import MAX_PROBABILITY, baseline_module
from surfclass.progress import STDERR
from surfclass.training.config import TrainConfig
from surfclass.training.data import window_data
from surfclass.windows import WindowSet

#: window length when none is given: the dataset's CNN length for the view, as the deep comparison uses
SEQ_LEN_OF = "cnn"
#: the libraries whose versions a baseline bundle records besides the package's own
LIBRARIES = {"minirocket": ("aeon", "numba"), "gbm": ("lightgbm",)}


def probabilities_of(model: BaselineModel, windows: WindowSet) -> np.ndarray:
    return np.concatenate([model.probabilities(x) for x, _ in windows.batches(BATCH_SIZE)])


def role_metrics(windows: WindowSet, probabilities: np.ndarray, classes: list[str]) -> dict[str, Any]:
    """Cross-entropy of the predicted probabilities and the classification metrics of one role's windows."""
    loss = float(-probability_logits(probabilities)[np.arange(len(windows)), windows.labels].mean())
    return {"loss": loss, **classification_metrics(windows.labels, probabilities.argmax(axis=1), classes)}


def fit_baseline(config: TrainConfig, run_dir: Path, workdir: str | Path | None, progress: bool) -> dict[str, Any]:
    """Fit baseline `config.model` on the training windows, evaluate validation and test once, fit the temperature
    and choose the rejection threshold on the validation windows (as for deep models, with the logarithms of the
    baseline's probabilities as its logits), write the bundle.

    Returns the metrics. bundle.json is written last: its presence marks a complete run.
    """
    module = baseline_module(config.model)
    params = config.resolved_params()
    prepared = PreparedDataset.open(config.dataset, workdir)
    view_name = prepared.definition.feature_set(config.features).view
    seq_len = config.seq_len or prepared.definition.default_seq_len(view_name, SEQ_LEN_OF)
    fit_role = config.split.calibration_role  # the windows that fit the temperature and threshold
    roles, strides = config.split.run_roles, config.role_strides
    data = window_data(prepared, config.features, config.split, seq_len, roles=roles, strides=strides)
    train, classes = data.windows["train"], prepared.classes
    missing = [classes[k] for k in sorted(set(range(len(classes))) - set(np.unique(train.labels).tolist()))]
    if missing:
        raise ConfigError(f"no training windows of class(es) {', '.join(missing)}: a baseline needs every class")

    started = time.perf_counter()
    status = STDERR.status(f"{config.model} {config.features}: fitting") if progress else nullcontext()
    with status:
        model = module.fit(
            train, data.windows["val"], list(data.features.columns), len(classes), params, config.seed, config.threads
        )
    seconds = time.perf_counter() - started
    raw = {role: probabilities_of(model, data.windows[role]) for role in roles[1:]}
    metrics = {role: role_metrics(data.windows[role], raw[role], classes) for role in ("val", "test")}
    labels = {role: data.windows[role].labels for role in roles[1:]}
    logits = {role: probability_logits(p) for role, p in raw.items()}
    temperature = fit_temperature(logits[fit_role], labels[fit_role])
    fitted_on = "calibration chunks (no model trained on them)" if fit_role == "calibration" else "validation windows"
    metrics["calibration"] = calibration_report(temperature, logits, labels, fitted_on)
    probabilities = {role: tempered(p, temperature) for role, p in raw.items()}  # what the bundle predicts
    scores = {role: max_probability(p) for role, p in probabilities.items()}
    threshold = rejection_threshold(scores[fit_role], FALSE_REJECTION)
    metrics["rejection"] = rejection_report(MAX_PROBABILITY, threshold, probabilities, labels, scores, FALSE_REJECTION)
    metrics["training"] = {
        **model.summary(),
        "best_val_loss": metrics["val"]["loss"],
        "extended": False,
        "seconds_this_session": seconds,
        "seconds_total": seconds,
        "train_windows": len(train),
    }
    title = f"{config.dataset} {config.features} {config.model} ({config.split.protocol} protocol)"
    predictions = predictions_frame(data.windows["test"], probabilities["test"], classes)
    write_predictions(run_dir, predictions)
    chunked = assign_chunks(predictions, data.split.chunks, seq_len)
    metrics["test"].update(chunk_report(chunked, len(classes), data.view.rate))
    plot_confusion(metrics["test"]["confusion"], classes, run_dir / "confusion.png", title)
    plot_reliability(logits["test"], labels["test"], temperature, run_dir / "reliability.png", f"{title}, test windows")
    write_json_atomic(run_dir / "metrics.json", metrics)
    meta = bundle_meta(config.to_dict(), prepared, data, params, metrics)
    meta["model"]["state"] = model.save(run_dir)
    versions = {**library_versions(), **{name: version(name) for name in LIBRARIES[config.model]}}
    write_json_atomic(run_dir / BUNDLE_FILE, {"format": FORMAT_VERSION, **meta, "versions": versions})
    return metrics
