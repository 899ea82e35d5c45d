"""Cross-validation: one run per test fold of a `kfold` or `runs-kfold` split, pooled into one result.

Every chunk (or run) is tested exactly once across the folds. Each fold is an ordinary run (its own
bundle, scaler fitted on its training rows, validation carved from its non-test part); the pooled result
(`<workdir>/crossval/<dataset>/<name>/crossval.json`) holds the metrics of all folds' test windows
together, bootstrap intervals over test chunks, chunk and time-span votes, the calibration figures of the
folds' calibrated probabilities, and the per-fold figures with their mean ± std.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import pandas as pd

from surfclass.datasets.store import PreparedDataset
from surfclass.errors import ConfigError
from surfclass.evaluation.calibration import calibration_figures
from surfclass.evaluation.chunks import PREDICTIONS_FILE, assign_chunks, chunk_report, read_predictions
from surfclass.evaluation.metrics import classification_metrics
from surfclass.evaluation.plots import plot_confusion
from surfclass.inference.meta import BUNDLE_FILE
from surfclass.io import read_json, write_json_atomic
from surfclass.paths import resolve_workdir
from surfclass.splits import get_split
from surfclass.training.config import TrainConfig
from surfclass.training.trainer import RunResult, train

CROSSVAL_FILE = "crossval.json"


@dataclass
class CrossValResult:
    path: Path
    folds: list[Path]
    result: dict[str, Any]


def crossval_directory(config: TrainConfig, workdir: str | Path | None) -> Path:
    """Where the pooled result of `config`'s cross-validation is written (named after its first fold's run)."""
    first = replace(config, split=replace(config.split, fold=0))
    return resolve_workdir(workdir) / "crossval" / config.dataset / f"{first.run_name()}-cv{config.split.folds}"


def cross_validate(
    config: TrainConfig,
    workdir: str | Path | None = None,
    resume: bool = False,
    force: bool = False,
    progress: bool = True,
) -> CrossValResult:
    """Train one run per test fold of `config.split` (a `kfold` or `runs-kfold` split), then pool their test
    predictions; finished folds are reused, an unfinished one continues with `resume`."""
    if not config.split.cross_validated:
        raise ConfigError(f"cross-validation needs the kfold or runs-kfold protocol, not {config.split.protocol!r}")
    folds = [replace(config, split=split_config) for split_config in config.split.test_fold_configs()]
    runs = [train(fold, workdir, resume=resume, force=force, progress=progress) for fold in folds]
    result = {
        **pool_folds(folds, runs, workdir),
        "train_config": replace(config, split=replace(config.split, fold=0)).to_dict(),
    }
    out = crossval_directory(config, workdir)
    prepared = PreparedDataset.open(config.dataset, workdir)
    title = f"{config.dataset} {config.features} {config.model} ({config.split.protocol}, {config.split.folds} folds)"
    plot_confusion(result["pooled"]["confusion"], prepared.classes, out / "confusion.png", title)
    write_json_atomic(out / CROSSVAL_FILE, result)
    return CrossValResult(out, [run.path for run in runs], result)


def pool_folds(folds: list[TrainConfig], runs: list[RunResult], workdir: str | Path | None = None) -> dict[str, Any]:
    """Pool the test predictions of one finished run per test fold (`folds[i]` trained `runs[i]`; the folds
    may differ in window length and hyper-parameters, e.g. when each was tuned on its own training part)."""
    first = folds[0]
    if sorted(f.split.fold for f in folds) != list(range(first.split.folds)):
        raise ConfigError(f"pooling needs one run per test fold 0 … {first.split.folds - 1}")
    prepared = PreparedDataset.open(first.dataset, workdir)
    view = prepared.feature_view(first.features)[0]
    parts, per_fold = [], []
    for fold, run in zip(folds, runs, strict=True):
        seq_len = int(read_json(run.path / BUNDLE_FILE)["seq_len"])
        if not (run.path / PREDICTIONS_FILE).is_file():
            raise ConfigError(
                f"{run.path} has no {PREDICTIONS_FILE} (trained by an older surfclass); train the folds again"
                " with --force"
            )
        split = get_split(prepared, view.name, fold.split)
        parts.append(assign_chunks(read_predictions(run.path), split.chunks, seq_len).assign(fold=fold.split.fold))
        test = run.metrics["test"]
        per_fold.append(
            {
                "fold": fold.split.fold,
                "run": run.path.name,
                "seq_len": seq_len,
                "test_accuracy": test["accuracy"],
                "test_macro_f1": test["macro"]["f1"],
                "test_windows": test["windows"],
                "val_accuracy": run.metrics["val"]["accuracy"],
            }
        )
    pooled = pd.concat(parts, ignore_index=True)
    classes = prepared.classes
    labels = pooled["label"].to_numpy()
    metrics = classification_metrics(labels, pooled["predicted"].to_numpy(), classes)
    probabilities = pooled[[f"p_{name}" for name in classes]].to_numpy()
    keys = ("test_accuracy", "test_macro_f1", "val_accuracy")
    return {
        "dataset": first.dataset,
        "model": first.model,
        "features": first.features,
        "protocol": first.split.protocol,
        "folds": first.split.folds,
        "split": replace(first.split, fold=0).to_dict(),
        "seed": first.seed,
        "pooled": {
            **metrics,
            **chunk_report(pooled, len(classes), view.rate),
            "calibration": calibration_figures(probabilities, labels),
        },
        "per_fold": per_fold,
        "fold_mean": {key: statistics.fmean(f[key] for f in per_fold) for key in keys},
        "fold_std": {key: statistics.stdev(f[key] for f in per_fold) for key in keys},
    }
