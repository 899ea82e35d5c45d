"""A bundle's metadata (bundle.json): what it holds, how it is checked, and the files it may read.

`validate_meta` checks bundle.json (format, keys, types, bounds, scaler, dataset name, and that every file
it names is a regular file inside the bundle directory) without PyTorch, so the ONNX runtime path
(`surfclass.inference.onnx`) checks an exported model's metadata the same way `surfclass.load` does.
"""

from __future__ import annotations

import math
import platform
from importlib.metadata import version
from numbers import Real
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn, Protocol

import numpy as np

from surfclass import __version__
from surfclass.datasets.definition import FeatureSet
from surfclass.datasets.store import PreparedDataset, View
from surfclass.errors import ConfigError
from surfclass.io import read_json
from surfclass.models import BASELINES, MAX_PROBABILITY, REJECTION_SCORES, is_baseline, is_deep_model
from surfclass.models import BUILTIN_MODULES as BUILTIN_MODELS
from surfclass.models.space import check_int
from surfclass.names import check_name
from surfclass.splits import Split

if TYPE_CHECKING:  # scikit-learn is not needed to load and run a bundle
    from sklearn.preprocessing import StandardScaler

BUNDLE_FILE = "bundle.json"
WEIGHTS_FILE = "model.safetensors"
FORMAT_VERSION = 1
#: the keys every bundle.json holds that loading and prediction read
REQUIRED_KEYS = ("format", "model", "dataset", "classes", "features", "view", "seq_len", "scaler", "definition")
#: the longest window (rows) a bundle may describe, and the largest hyper-parameter value of a deep model
MAX_SEQ_LEN = 1_000_000
MAX_HYPERPARAMETER = 1_000_000
#: bundle.json's `rejection` entry: the score, the threshold below which a window is unknown, its target rate
REJECTION_KEYS = ("score", "threshold", "target_false_rejection")
#: a scaler statistic must lie within float32's range, a scale be at least its smallest normal number
_FLOAT32 = np.finfo(np.float32)


def library_versions() -> dict[str, str]:
    names = ["surfclass", "torch", "numpy", "pandas", "scikit-learn", "safetensors"]
    return {"python": platform.python_version(), **{n: version(n) for n in names}}


class WindowedFeatures(Protocol):
    """What a bundle records of the data its model was fitted on (`surfclass.training.data.WindowData`)."""

    view: View
    features: FeatureSet
    split: Split
    scaler: StandardScaler
    seq_len: int


def bundle_meta(
    train_config: dict[str, Any],
    prepared: PreparedDataset,
    data: WindowedFeatures,
    params: dict[str, Any],
    metrics: dict[str, Any],
) -> dict[str, Any]:
    """bundle.json's content (without `format` and `versions`, added on writing) for a model trained with
    `train_config` (`TrainConfig.to_dict()`) and hyper-parameters `params` on `data`; `metrics` as written to
    metrics.json (an ensemble's `training.members` give each member's validation record)."""
    from surfclass.splits.scaling import scaler_to_dict  # scikit-learn: training only

    model: dict[str, Any] = {"name": train_config["model"], "params": params}
    if "calibration" in metrics:
        model["temperature"] = metrics["calibration"]["temperature"]
    members = train_config.get("ensemble", 1)
    if members > 1:
        keys = ("fold", "seed", "best_epoch", "best_val_loss", "best_val_accuracy")
        model["ensemble"] = {
            "members": members,
            "member_val": [{k: m[k] for k in keys} for m in metrics["training"]["members"]],
        }
    rejection = metrics.get("rejection")
    return {
        "model": model,
        **({"rejection": {k: rejection[k] for k in REJECTION_KEYS}} if rejection else {}),
        "dataset": train_config["dataset"],
        "classes": prepared.classes,
        "features": {"name": train_config["features"], "columns": list(data.features.columns)},
        "view": {"name": data.view.name, "rate": data.view.rate},
        "seq_len": data.seq_len,
        "scaler": scaler_to_dict(data.scaler, data.features.columns),
        "split": {
            "protocol": train_config["split"]["protocol"],
            "key": data.split.key,
            "config": data.split.to_dict()["config"],
        },
        "data_fingerprint": prepared.fingerprint,
        "definition": prepared.manifest["definition"],
        "prepare_options": prepared.manifest["options"],
        "train_config": train_config,
        "metrics": metrics,
        "surfclass_version": __version__,
    }


def bundle_dir(path: str | Path) -> Path:
    """The bundle directory of `path` (the directory or its bundle.json); a ConfigError if it holds none."""
    path = Path(path)
    run_dir = path.parent if path.name == BUNDLE_FILE else path
    if not (run_dir / BUNDLE_FILE).is_file():
        raise ConfigError(f"{run_dir} is not a bundle (no {BUNDLE_FILE}); a run that did not finish has none")
    return run_dir


def first_line(exc: BaseException) -> str:
    """The first line of an exception's message (library messages can span several)."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def bundle_file(run_dir: Path, name: Any) -> Path:
    """`run_dir / name` once it is known to be a regular file inside `run_dir` (symlinks followed).

    A bundle reads no file outside its own directory: an absolute name, a `..` path or a symlink leading
    out is a ConfigError, as is a name that is not a string or a file that is missing.
    """
    if not isinstance(name, str) or not name:
        raise ConfigError(f"{run_dir / BUNDLE_FILE}: a file name must be a non-empty string, got {name!r}")
    path = run_dir / name
    try:
        target = path.resolve()
        inside = target.is_relative_to(run_dir.resolve())
    except (OSError, RuntimeError, ValueError) as exc:  # a symlink loop, a NUL in the name
        raise ConfigError(f"{path}: cannot resolve it ({first_line(exc)})") from None
    if not inside:
        raise ConfigError(
            f"{run_dir / BUNDLE_FILE}: file {name!r} is {target}, outside the bundle directory; "
            "a bundle reads only its own files"
        )
    if not path.is_file():
        raise ConfigError(f"{path}: missing or not a regular file")
    return path


def _json_type(value: Any) -> str:
    names = {dict: "object", list: "array", str: "string", bool: "boolean", type(None): "null"}
    return names.get(type(value), "number" if isinstance(value, Real) else type(value).__name__)


def _is_number(value: Any) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool) and math.isfinite(value)


def _is_names(value: Any, least: int) -> bool:
    """True for a list of at least `least` strings."""
    return isinstance(value, list) and len(value) >= least and all(isinstance(v, str) for v in value)


def _is_statistics(values: Any, count: int, *, positive: bool) -> bool:
    """True for `count` finite numbers within float32's range (if `positive`, each at least its smallest normal)."""
    if not (isinstance(values, list) and len(values) == count and all(_is_number(v) for v in values)):
        return False
    return all(abs(v) <= _FLOAT32.max and (v >= _FLOAT32.tiny or not positive) for v in values)


def _model_problem(model: Any) -> str | None:
    """What is wrong with bundle.json's `model` entry, or None."""
    if not (isinstance(model, dict) and isinstance(model.get("name"), str) and isinstance(model.get("params"), dict)):
        return "`model` must be an object with a `name` and `params`"
    name = model["name"]
    if is_baseline(name):
        return None if isinstance(model.get("state"), dict) else f"the {name} baseline has no `model.state` object"
    if not is_deep_model(name):
        return f"unknown model {name!r}; this surfclass has {', '.join(BUILTIN_MODELS)}, {', '.join(BASELINES)}"
    for key, value in model["params"].items():
        numeric = isinstance(value, Real) and not isinstance(value, bool)
        if numeric and not (_is_number(value) and abs(value) <= MAX_HYPERPARAMETER):
            return f"model parameter {key!r} = {value!r} is not a finite number within ±{MAX_HYPERPARAMETER:g}"
    temperature = model.get("temperature", 1.0)
    if not (_is_number(temperature) and 0 < temperature <= MAX_HYPERPARAMETER):
        return f"`model.temperature` must be a positive number up to {MAX_HYPERPARAMETER:g}, got {temperature!r}"
    ensemble = model.get("ensemble")
    if ensemble is not None:
        members = ensemble.get("members") if isinstance(ensemble, dict) else None
        if isinstance(members, bool) or not isinstance(members, int) or members < 2:
            return f"`model.ensemble` must be an object with an integer `members` >= 2, got members {members!r}"
    return None


def _scaler_problem(scaler: Any, columns: list[str]) -> str | None:
    """What is wrong with bundle.json's `scaler` entry for these feature columns, or None."""
    if not isinstance(scaler, dict):
        return f"`scaler` must be an object, got a JSON {_json_type(scaler)}"
    if "columns" in scaler and scaler["columns"] != columns:
        return "the scaler's columns differ from the feature columns"
    if not _is_statistics(scaler.get("mean"), len(columns), positive=False):
        return f"the scaler `mean` must hold {len(columns)} finite numbers, one per feature column"
    if not _is_statistics(scaler.get("scale"), len(columns), positive=True):
        return f"the scaler `scale` must hold {len(columns)} finite numbers > 0, one per feature column"
    return None


def validate_meta(meta: Any, run_dir: Path | None = None, source: str | Path | None = None) -> dict[str, Any]:
    """`meta` if it is bundle metadata this surfclass loads; else a one-line ConfigError naming `source`
    (default `run_dir`/bundle.json) and the problem.

    Checks the format version, the keys loading and prediction read, their types and bounds, the scaler
    (one finite mean and positive scale per feature column) and that the dataset is a plain name. With
    `run_dir`, the file the model is read from (the weights, a baseline's state file) must be a regular
    file inside it (`bundle_file`). Reads no data and builds nothing.
    """
    where = source if source is not None else (run_dir / BUNDLE_FILE if run_dir is not None else BUNDLE_FILE)

    def fail(problem: str) -> NoReturn:
        raise ConfigError(f"{where}: {problem}")

    if not isinstance(meta, dict):
        fail(f"holds a JSON {_json_type(meta)}, not an object")
    missing = [key for key in REQUIRED_KEYS if key not in meta]
    if missing:
        fail(f"lacks the key(s) {', '.join(map(repr, missing))}")
    if type(meta["format"]) is not int or meta["format"] != FORMAT_VERSION:
        fail(f"bundle format {meta['format']!r}: this surfclass reads format {FORMAT_VERSION}")
    try:
        check_name("dataset", meta["dataset"])
        check_int("seq_len", meta["seq_len"], 1, MAX_SEQ_LEN)
    except ConfigError as exc:
        fail(str(exc))
    problem = _model_problem(meta["model"])
    if problem is not None:
        fail(problem)
    if not _is_names(meta["classes"], 2):
        fail("`classes` must be a list of at least two class names")
    features, view = meta["features"], meta["view"]
    if not (isinstance(features, dict) and _is_names(features.get("columns"), 1)):
        fail("`features` must be an object whose `columns` lists at least one column name")
    if not (isinstance(view, dict) and isinstance(view.get("name"), str) and _is_number(view.get("rate"))):
        fail("`view` must be an object with a `name` and a `rate`")
    if view["rate"] <= 0:
        fail(f"the view rate must be > 0, got {view['rate']!r}")
    problem = _scaler_problem(meta["scaler"], features["columns"])
    if problem is not None:
        fail(problem)
    if not isinstance(meta["definition"], dict):
        fail("`definition` must be an object (the dataset definition)")
    rejection = meta.get("rejection")
    if rejection is not None and not (
        isinstance(rejection, dict)
        and rejection.get("score") in REJECTION_SCORES
        and _is_number(rejection.get("threshold"))
        and (0 <= rejection["threshold"] <= 1 if rejection["score"] == MAX_PROBABILITY else rejection["threshold"] <= 0)
    ):
        fail(
            "`rejection` must be an object with score 'max_probability' and a `threshold` in [0, 1], or score "
            "'mahalanobis' and a `threshold` <= 0"
        )
    if rejection is not None and rejection["score"] != MAX_PROBABILITY and is_baseline(meta["model"]["name"]):
        fail(f"`rejection` score {rejection['score']!r} needs a deep model; {meta['model']['name']} is a baseline")
    if run_dir is not None:
        model = meta["model"]
        bundle_file(run_dir, model["state"].get("file") if is_baseline(model["name"]) else WEIGHTS_FILE)
    return meta


def read_meta(run_dir: Path) -> dict[str, Any]:
    """A bundle directory's bundle.json, validated (`validate_meta`)."""
    path = run_dir / BUNDLE_FILE
    try:
        meta = read_json(path)
    except (OSError, ValueError, RecursionError) as exc:  # unreadable, or not JSON (a truncated file)
        raise ConfigError(f"{path}: not a readable JSON file ({first_line(exc)})") from None
    return validate_meta(meta, run_dir)
