"""Cross-validation: one run per test fold of a `kfold` or `runs-kfold` split, pooled into one result.

Every chunk (or run) is tested exactly once across the folds. Each fold is an ordinary run (its own
bundle, scaler fitted on its training rows, validation carved from its non-test part); the pooled result
(`<workdir>/crossval/<dataset>/<name>/crossval.json`) holds the metrics of all folds' test windows
together, bootstrap intervals over test chunks, chunk and time-span votes, and the per-fold figures
with their mean ± std.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import pandas as pd

from surfclass.datasets.store import PreparedDataset
from surfclass.errors import ConfigError
from surfclass.evaluation.chunks import PREDICTIONS_FILE, assign_chunks, chunk_report, read_predictions
from surfclass.evaluation.metrics import classification_metrics
from surfclass.evaluation.plots import plot_confusion
from surfclass.inference.bundle import BUNDLE_FILE
from surfclass.io import read_json, write_json_atomic
from surfclass.paths import resolve_workdir
from surfclass.splits import get_split
from surfclass.training.config import TrainConfig
from surfclass.training.trainer import train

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
    prepared = PreparedDataset.open(config.dataset, workdir)
    view = prepared.feature_view(config.features)[0]
    runs, parts, per_fold = [], [], []
    for split_config in config.split.test_fold_configs():
        run = train(replace(config, split=split_config), workdir, resume=resume, force=force, progress=progress)
        seq_len = int(read_json(run.path / BUNDLE_FILE)["seq_len"])
        if not (run.path / PREDICTIONS_FILE).is_file():
            raise ConfigError(
                f"{run.path} has no {PREDICTIONS_FILE} (trained by an older surfclass); train the folds again"
                " with --force"
            )
        split = get_split(prepared, view.name, split_config)
        parts.append(assign_chunks(read_predictions(run.path), split.chunks, seq_len).assign(fold=split_config.fold))
        test = run.metrics["test"]
        per_fold.append(
            {
                "fold": split_config.fold,
                "run": run.path.name,
                "test_accuracy": test["accuracy"],
                "test_macro_f1": test["macro"]["f1"],
                "test_windows": test["windows"],
                "val_accuracy": run.metrics["val"]["accuracy"],
            }
        )
        runs.append(run.path)
    pooled = pd.concat(parts, ignore_index=True)
    classes = prepared.classes
    metrics = classification_metrics(pooled["label"].to_numpy(), pooled["predicted"].to_numpy(), classes)
    result = {
        "dataset": config.dataset,
        "model": config.model,
        "features": config.features,
        "protocol": config.split.protocol,
        "folds": config.split.folds,
        "split": replace(config.split, fold=0).to_dict(),
        "seed": config.seed,
        "pooled": {**metrics, **chunk_report(pooled, len(classes), view.rate)},
        "per_fold": per_fold,
        "fold_mean": {key: statistics.fmean(f[key] for f in per_fold) for key in ("test_accuracy", "test_macro_f1")},
        "fold_std": {key: statistics.stdev(f[key] for f in per_fold) for key in ("test_accuracy", "test_macro_f1")},
        "train_config": replace(config, split=replace(config.split, fold=0)).to_dict(),
    }
    out = crossval_directory(config, workdir)
    title = f"{config.dataset} {config.features} {config.model} ({config.split.protocol}, {config.split.folds} folds)"
    plot_confusion(metrics["confusion"], classes, out / "confusion.png", title)
    write_json_atomic(out / CROSSVAL_FILE, result)
    return CrossValResult(out, runs, result)
