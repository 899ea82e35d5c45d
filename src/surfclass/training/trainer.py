"""The training engine: AdamW, ReduceLROnPlateau on validation loss, early stopping, resumable epochs.

Model selection (the kept weights) uses the validation windows only; the test windows are
evaluated once, after training, with the kept weights.
"""

from __future__ import annotations

import csv
import io
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
from torch import nn

from surfclass import __version__
from surfclass.baselines import is_baseline
from surfclass.datasets.store import PreparedDataset
from surfclass.errors import ConfigError
from surfclass.evaluation.metrics import classification_metrics
from surfclass.evaluation.plots import plot_confusion, plot_curves
from surfclass.inference.bundle import BUNDLE_FILE, save_bundle
from surfclass.io import read_json, write_json_atomic, write_text_atomic
from surfclass.models import create_model
from surfclass.paths import resolve_workdir
from surfclass.progress import STDERR
from surfclass.splits.scaling import scaler_to_dict
from surfclass.training.checkpoint import (
    clear_checkpoint,
    load_checkpoint,
    save_checkpoint,
)
from surfclass.training.config import TrainConfig
from surfclass.training.data import WindowData, window_data
from surfclass.training.fit import FitState, Fitter, fit, pick_device, run_epoch

CONFIG_FILE = "config.json"


@dataclass
class RunResult:
    path: Path
    status: str  # "trained", "resumed" or "complete" (found finished)
    metrics: dict[str, Any]


def run_directory(config: TrainConfig, workdir: str | Path | None) -> Path:
    return resolve_workdir(workdir) / "runs" / config.dataset / config.run_name()


def train(
    config: TrainConfig,
    workdir: str | Path | None = None,
    resume: bool = False,
    force: bool = False,
    progress: bool = True,
    on_epoch: Callable[[dict[str, Any]], None] | None = None,
) -> RunResult:
    """Train, select on validation, evaluate on test once, and write a bundle to the run directory.

    A finished run with the same configuration is returned as is (unless `force`); an unfinished
    one continues from its last completed epoch with `resume`. A classical baseline (`surfclass.baselines`)
    is fitted in one go on the same windows and written as the same kind of run directory.
    """
    run_dir = run_directory(config, workdir)
    if (run_dir / BUNDLE_FILE).is_file() and not force:
        return RunResult(run_dir, "complete", read_json(run_dir / BUNDLE_FILE)["metrics"])
    checkpoint = load_checkpoint(run_dir) if run_dir.is_dir() and not force else None
    if checkpoint is not None and not resume:
        raise ConfigError(
            f"{run_dir} holds an unfinished run (epoch {checkpoint[1]['epoch']}); pass --resume to continue it "
            f"or --force to start again"
        )
    if force and run_dir.is_dir():
        clear_checkpoint(run_dir)
        (run_dir / BUNDLE_FILE).unlink(missing_ok=True)
    run_dir.mkdir(parents=True, exist_ok=True)
    write_json_atomic(run_dir / CONFIG_FILE, config.to_dict())
    if is_baseline(config.model):
        from surfclass.baselines.fit import fit_baseline

        return RunResult(run_dir, "trained", fit_baseline(config, run_dir, workdir, progress))

    if config.threads:
        torch.set_num_threads(config.threads)
    device = pick_device(config.device)
    prepared = PreparedDataset.open(config.dataset, workdir)
    view_name = prepared.definition.feature_set(config.features).view
    seq_len = config.seq_len or prepared.definition.default_seq_len(view_name, config.model)
    data = window_data(
        prepared,
        config.features,
        config.split,
        seq_len,
        strides={"train": config.train_stride, "val": config.train_stride},
        resampled=("train",) if config.resample_train else (),
    )
    params = config.resolved_params()

    torch.manual_seed(config.seed)
    model = create_model(config.model, len(data.features.columns), len(prepared.classes), seq_len, **params)
    fitter = Fitter(model, config, device)
    state = FitState(max_epochs=config.epochs)
    status = "trained"
    if checkpoint is not None:
        state = fitter.restore(*checkpoint)
        status = "resumed"

    started = time.perf_counter()
    with Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} {task.fields[stats]}"),
        TimeRemainingColumn(),
        console=STDERR,
        disable=not progress,
        transient=True,
    ) as bar:
        task = bar.add_task(
            f"{config.model} {config.features}", total=state.max_epochs, completed=state.epoch, stats=""
        )

        def after_epoch(record: dict[str, Any]) -> None:
            tensors, extra = fitter.snapshot(state)
            save_checkpoint(run_dir, state.epoch, tensors, extra)
            write_history(run_dir, state.history)
            stats = (
                f"loss {record['train_loss']:.4f} val {record['val_loss']:.4f} "
                f"acc {record['val_accuracy']:.3f} lr {record['lr']:.1e}"
            )
            bar.update(task, completed=state.epoch, total=state.max_epochs, stats=stats)
            if on_epoch is not None:
                on_epoch(record)

        fit(fitter, data.windows["train"], data.windows["val"], state, after_epoch)

    model.load_state_dict(state.best_state)
    metrics = evaluate_windows(model, data, prepared.classes, config.batch_size, device)
    metrics["training"] = {
        "epochs": state.epoch,
        "best_epoch": state.best_epoch,
        "monitor": config.monitor,
        "best_val_loss": state.best_loss,
        "best_val_accuracy": state.history[state.best_epoch - 1]["val_accuracy"],
        "extended": state.max_epochs > config.epochs,
        "stopped_early": state.epoch < state.max_epochs,
        "seconds_this_session": time.perf_counter() - started,
        "seconds_total": sum(h["seconds"] for h in state.history),
        "train_windows": len(data.windows["train"]),
        "parameters": sum(p.numel() for p in model.parameters()),
    }
    title = f"{config.dataset} {config.features} {config.model} ({config.split.protocol} protocol)"
    plot_confusion(metrics["test"]["confusion"], prepared.classes, run_dir / "confusion.png", title)
    plot_curves(state.history, run_dir / "curves.png", title)
    write_json_atomic(run_dir / "metrics.json", metrics)
    save_bundle(run_dir, model.cpu(), bundle_meta(config, prepared, data, params, metrics))
    clear_checkpoint(run_dir)
    return RunResult(run_dir, status, metrics)


def evaluate_windows(
    model: nn.Module, data: WindowData, classes: list[str], batch_size: int, device: torch.device
) -> dict[str, Any]:
    """Validation and (once) test metrics of the kept model."""
    out = {}
    for role in ("val", "test"):
        windows = data.windows[role]
        loss, predictions = run_epoch(model, windows, batch_size, device)
        out[role] = {"loss": loss, **classification_metrics(windows.labels, predictions, classes)}
    return out


def bundle_meta(
    config: TrainConfig, prepared: PreparedDataset, data: WindowData, params: dict[str, Any], metrics: dict[str, Any]
) -> dict[str, Any]:
    return {
        "model": {"name": config.model, "params": params},
        "dataset": config.dataset,
        "classes": prepared.classes,
        "features": {"name": config.features, "columns": list(data.features.columns)},
        "view": {"name": data.view.name, "rate": data.view.rate},
        "seq_len": data.seq_len,
        "scaler": scaler_to_dict(data.scaler, data.features.columns),
        "split": {"protocol": config.split.protocol, "key": data.split.key, "config": data.split.to_dict()["config"]},
        "data_fingerprint": prepared.fingerprint,
        "definition": prepared.manifest["definition"],
        "prepare_options": prepared.manifest["options"],
        "train_config": config.to_dict(),
        "metrics": metrics,
        "surfclass_version": __version__,
    }


def write_history(run_dir: Path, history: list[dict[str, Any]]) -> None:
    """The per-epoch metrics log as CSV (rewritten atomically each epoch)."""
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=list(history[0]))
    writer.writeheader()
    writer.writerows(history)
    write_text_atomic(run_dir / "history.csv", text.getvalue())
