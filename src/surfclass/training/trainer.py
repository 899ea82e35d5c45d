"""The training engine: AdamW, ReduceLROnPlateau on validation loss, early stopping, resumable epochs.

Model selection (the kept weights) uses the validation windows only; the test windows are
evaluated once, after training, with the kept weights.
"""

from __future__ import annotations

import csv
import io
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
from torch import nn

from surfclass import __version__
from surfclass.datasets.store import PreparedDataset
from surfclass.errors import ConfigError
from surfclass.evaluation.metrics import classification_metrics
from surfclass.evaluation.plots import plot_confusion, plot_curves
from surfclass.inference.bundle import BUNDLE_FILE, save_bundle
from surfclass.io import read_json, write_json_atomic
from surfclass.models import create_model, default_params
from surfclass.paths import resolve_workdir
from surfclass.progress import STDERR
from surfclass.splits.scaling import scaler_to_dict
from surfclass.training.checkpoint import (
    clear_checkpoint,
    load_checkpoint,
    optimizer_from_state,
    optimizer_to_state,
    prefixed,
    save_checkpoint,
    unprefixed,
)
from surfclass.training.config import TrainConfig
from surfclass.training.data import WindowData, window_data
from surfclass.windows import WindowSet

CONFIG_FILE = "config.json"


@dataclass
class RunResult:
    path: Path
    status: str  # "trained", "resumed" or "complete" (found finished)
    metrics: dict[str, Any]


def pick_device(requested: str) -> torch.device:
    if requested == "cuda" and not torch.cuda.is_available():
        raise ConfigError("device cuda was requested but CUDA is not available")
    if requested == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(requested)


def autocast(device: torch.device) -> torch.autocast:
    """bf16 autocast on CUDA; plain fp32 (autocast disabled) on CPU."""
    return torch.autocast(device_type=device.type, dtype=torch.bfloat16, enabled=device.type == "cuda")


def run_epoch(
    model: nn.Module,
    windows: WindowSet,
    batch_size: int,
    device: torch.device,
    optimizer: torch.optim.Optimizer | None = None,
    seed: int | None = None,
) -> tuple[float, np.ndarray]:
    """One pass over `windows`: trains when an optimizer is given (shuffled with `seed`).

    Returns the mean cross-entropy and the predicted class of every window (in window order when
    not training).
    """
    training = optimizer is not None
    model.train(training)
    loss_fn = nn.CrossEntropyLoss(reduction="sum")
    total, predictions = 0.0, []
    with torch.set_grad_enabled(training):
        for x, y in windows.batches(batch_size, shuffle=training, seed=seed):
            inputs = torch.from_numpy(x).to(device, non_blocking=True)
            targets = torch.from_numpy(y).to(device, non_blocking=True)
            with autocast(device):
                logits = model(inputs)
                loss = loss_fn(logits.float(), targets)
            if training:
                optimizer.zero_grad(set_to_none=True)
                (loss / len(y)).backward()
                optimizer.step()
            total += float(loss.detach())
            predictions.append(logits.argmax(dim=1).cpu().numpy())
    return total / max(len(windows), 1), np.concatenate(predictions) if predictions else np.empty(0, np.int64)


def extended_limit(config: TrainConfig, epoch: int, max_epochs: int, best_epoch: int) -> int:
    """The epoch limit after `epoch`: one extension by `extend_epochs` when the first round ends while the
    validation loss is still improving (its best fell within the last `improving_window` epochs)."""
    first_round_ends = epoch == max_epochs == config.epochs and config.extend_epochs > 0
    if first_round_ends and epoch - best_epoch < config.improving_window:
        return max_epochs + config.extend_epochs
    return max_epochs


def stops_early(config: TrainConfig, epoch: int, best_epoch: int) -> bool:
    """Early stopping: `early_stopping` epochs without a better validation loss."""
    return epoch - best_epoch >= config.early_stopping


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
    one continues from its last completed epoch with `resume`.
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
    )
    params = {**default_params(config.model), **config.params}

    torch.manual_seed(config.seed)
    model = create_model(config.model, len(data.features.columns), len(prepared.classes), seq_len, **params)
    model.to(device)
    optimizer = torch.optim.AdamW(model.parameters(), lr=config.lr, weight_decay=config.resolved_weight_decay)
    scheduler = torch.optim.lr_scheduler.ReduceLROnPlateau(
        optimizer, factor=config.plateau_factor, patience=config.plateau_patience, min_lr=config.min_lr
    )
    history: list[dict[str, Any]] = []
    best_state = {k: v.detach().clone() for k, v in model.state_dict().items()}
    best_loss, best_epoch, max_epochs = math.inf, 0, config.epochs
    status = "trained"
    if checkpoint is not None:
        tensors, state = checkpoint
        model.load_state_dict(unprefixed("model", tensors))
        best_state = unprefixed("best", tensors)
        optimizer_from_state(optimizer, unprefixed("optim", tensors), state["optimizer"])
        scheduler.load_state_dict(state["scheduler"])
        torch.set_rng_state(tensors["rng.torch"])
        history, best_loss, best_epoch = state["history"], state["best_loss"], state["best_epoch"]
        max_epochs = state["max_epochs"]
        status = "resumed"

    epoch = len(history)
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
        task = bar.add_task(f"{config.model} {config.features}", total=max_epochs, completed=epoch, stats="")
        while epoch < max_epochs and not stops_early(config, epoch, best_epoch):
            epoch += 1
            epoch_start = time.perf_counter()
            train_loss, _ = run_epoch(
                model, data.windows["train"], config.batch_size, device, optimizer, seed=config.seed * 100_003 + epoch
            )
            val_loss, val_pred = run_epoch(model, data.windows["val"], config.batch_size, device)
            val_accuracy = float((val_pred == data.windows["val"].labels).mean())
            scheduler.step(val_loss)
            if val_loss < best_loss:
                best_loss, best_epoch = val_loss, epoch
                best_state = {k: v.detach().clone() for k, v in model.state_dict().items()}
            extended = extended_limit(config, epoch, max_epochs, best_epoch)
            if extended != max_epochs:
                max_epochs = extended
                bar.update(task, total=max_epochs)
            record = {
                "epoch": epoch,
                "train_loss": train_loss,
                "val_loss": val_loss,
                "val_accuracy": val_accuracy,
                "lr": optimizer.param_groups[0]["lr"],
                "seconds": time.perf_counter() - epoch_start,
            }
            history.append(record)
            optim_tensors, optim_state = optimizer_to_state(optimizer)
            tensors = {
                **prefixed("model", model.state_dict()),
                **prefixed("best", best_state),
                **prefixed("optim", optim_tensors),
                "rng.torch": torch.get_rng_state(),
            }
            save_checkpoint(
                run_dir,
                epoch,
                tensors,
                {
                    "history": history,
                    "best_loss": best_loss,
                    "best_epoch": best_epoch,
                    "max_epochs": max_epochs,
                    "optimizer": optim_state,
                    "scheduler": scheduler.state_dict(),
                },
            )
            write_history(run_dir, history)
            stats = f"loss {train_loss:.4f} val {val_loss:.4f} acc {val_accuracy:.3f} lr {record['lr']:.1e}"
            bar.update(task, completed=epoch, stats=stats)
            if on_epoch is not None:
                on_epoch(record)

    model.load_state_dict(best_state)
    metrics = evaluate_windows(model, data, prepared.classes, config.batch_size, device)
    metrics["training"] = {
        "epochs": epoch,
        "best_epoch": best_epoch,
        "best_val_loss": best_loss,
        "extended": max_epochs > config.epochs,
        "stopped_early": epoch < max_epochs,
        "seconds_this_session": time.perf_counter() - started,
        "seconds_total": sum(h["seconds"] for h in history),
        "train_windows": len(data.windows["train"]),
        "parameters": sum(p.numel() for p in model.parameters()),
    }
    title = f"{config.dataset} {config.features} {config.model} ({config.split.protocol} protocol)"
    plot_confusion(metrics["test"]["confusion"], prepared.classes, run_dir / "confusion.png", title)
    plot_curves(history, run_dir / "curves.png", title)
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
    tmp = run_dir / ".history.csv.tmp"
    tmp.write_text(text.getvalue())
    os.replace(tmp, run_dir / "history.csv")
