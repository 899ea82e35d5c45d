"""The training engine: AdamW, ReduceLROnPlateau on validation loss, early stopping, resumable epochs.

Model selection (the kept weights) uses the validation windows only; the test windows are
evaluated once, after training, with the kept weights.
"""

from __future__ import annotations

import csv
import io
import shutil
import time
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
from scipy.special import softmax
from torch import nn

from surfclass.datasets.store import PreparedDataset
from surfclass.errors import ConfigError
from surfclass.evaluation.calibration import calibration_report, fit_temperature, negative_log_likelihood
from surfclass.evaluation.chunks import assign_chunks, chunk_report, predictions_frame, write_predictions
from surfclass.evaluation.metrics import classification_metrics
from surfclass.evaluation.open_set import FALSE_REJECTION, max_probability, rejection_report, rejection_threshold
from surfclass.evaluation.plots import plot_confusion, plot_curves, plot_reliability
from surfclass.inference.bundle import load, save_bundle
from surfclass.inference.meta import BUNDLE_FILE, bundle_meta
from surfclass.inference.onnx import require
from surfclass.io import read_json, write_json_atomic, write_text_atomic
from surfclass.locks import LOCK_FILE, exclusive
from surfclass.models import MAHALANOBIS, baseline_function, create_model, is_baseline
from surfclass.models.ensemble import Ensemble, members_of
from surfclass.models.rejection import MahalanobisScore, ScoredModel
from surfclass.paths import resolve_workdir
from surfclass.progress import STDERR
from surfclass.training.checkpoint import (
    clear_checkpoint,
    load_checkpoint,
    save_checkpoint,
)
from surfclass.training.config import TrainConfig
from surfclass.training.data import ScaledData, WindowData, scaled_data, window_data
from surfclass.training.fit import FitState, Fitter, fit, pick_device, predict_array, predict_logits

if TYPE_CHECKING:
    from torch.utils.tensorboard import SummaryWriter

CONFIG_FILE = "config.json"
#: the folder beside history.csv where `--log tensorboard` writes its event files
TENSORBOARD_DIR = "tensorboard"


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
    is fitted in one go on the same windows and written as the same kind of run directory. With
    `config.ensemble` K > 1, K members are trained one after the other (`train_ensemble`).

    One process at a time trains a run: it holds the run directory's lock (`surfclass.locks`), and another
    process asking for the same run is refused at once.
    """
    run_dir = run_directory(config, workdir)
    if not force and (done := finished_run(run_dir)):
        return done
    if config.log == "tensorboard":  # before any work
        require("tensorboard", "--log tensorboard")
    with run_lock(run_dir):
        return train_locked(config, run_dir, workdir, resume, force, progress, on_epoch)


def run_lock(run_dir: Path) -> AbstractContextManager[None]:
    """The lock of one run directory: another process asking to train it is refused at once."""
    busy = f"run {run_dir} is being trained"
    return exclusive(run_dir / LOCK_FILE, busy, "wait for it or use another work directory")


def finished_run(run_dir: Path) -> RunResult | None:
    """The run in `run_dir` when it is complete (its bundle is written last), else None."""
    if not (run_dir / BUNDLE_FILE).is_file():
        return None
    return RunResult(run_dir, "complete", read_json(run_dir / BUNDLE_FILE)["metrics"])


def train_locked(
    config: TrainConfig,
    run_dir: Path,
    workdir: str | Path | None,
    resume: bool,
    force: bool,
    progress: bool,
    on_epoch: Callable[[dict[str, Any]], None] | None,
) -> RunResult:
    """`train` once this process holds the run's lock (another process may have finished the run just before)."""
    if not force and (done := finished_run(run_dir)):
        return done
    fit_dirs = [run_dir] if config.ensemble == 1 else [member_dir(run_dir, k) for k in range(config.ensemble)]
    checkpoints = [load_checkpoint(d) if d.is_dir() and not force else None for d in fit_dirs]
    if any(checkpoints) and not resume:
        epoch = max(c[1]["epoch"] for c in checkpoints if c)
        raise ConfigError(
            f"{run_dir} holds an unfinished run (epoch {epoch}); pass --resume to continue it or --force to start again"
        )
    if force and run_dir.is_dir():
        for fit_dir in (d for d in fit_dirs if d.is_dir()):
            clear_checkpoint(fit_dir)
        (run_dir / BUNDLE_FILE).unlink(missing_ok=True)
    run_dir.mkdir(parents=True, exist_ok=True)
    write_json_atomic(run_dir / CONFIG_FILE, config.to_dict())
    if is_baseline(config.model):
        return RunResult(run_dir, "trained", baseline_function("fit")(config, run_dir, workdir, progress))

    if config.threads:
        torch.set_num_threads(config.threads)
    device = pick_device(config.device)
    prepared = PreparedDataset.open(config.dataset, workdir)
    if config.ensemble > 1:
        return train_ensemble(config, prepared, run_dir, checkpoints, device, progress, on_epoch)
    data = config_window_data(config, prepared)
    model = new_model(config, prepared, data)
    started = time.perf_counter()
    state = fit_model(config, model, data, run_dir, checkpoints[0], device, progress, on_epoch)
    val_logits = predict_logits(model, data.windows["val"], config.batch_size, device)
    test_logits = predict_logits(model, data.windows["test"], config.batch_size, device)
    val_labels = data.windows["val"].labels
    metrics = {
        "val": logit_metrics(val_logits, val_labels, prepared.classes),
        "test": logit_metrics(test_logits, data.windows["test"].labels, prepared.classes),
    }
    metrics["training"] = {
        **training_summary(config, state, data, model),
        "seconds_this_session": time.perf_counter() - started,
    }
    title = f"{config.dataset} {config.features} {config.model} ({config.split.protocol} protocol)"
    plot_curves(state.history, run_dir / "curves.png", title)
    status = "resumed" if checkpoints[0] else "trained"
    val = (val_logits, val_labels)
    rejection = fit_rejection(config, [model], [data], len(prepared.classes), device)
    return finish_run(config, prepared, data, model, val, test_logits, metrics, run_dir, title, status, rejection)


def member_dir(run_dir: Path, fold: int) -> Path:
    """Where member `fold` of an ensemble run keeps its checkpoints and history."""
    return run_dir / f"member-{fold}"


def config_window_data(config: TrainConfig, prepared: PreparedDataset, scaled: ScaledData | None = None) -> WindowData:
    """The windows a run trains, validates and tests on, and calibrates on when its split sets calibration
    chunks aside (scaled by `scaled` when given)."""
    view_name = prepared.definition.feature_set(config.features).view
    return window_data(
        prepared,
        config.features,
        config.split,
        config.seq_len or prepared.definition.default_seq_len(view_name, config.model),
        roles=config.split.run_roles,
        strides=config.role_strides,
        resampled=("train",) if config.resample_train else (),
        scaled=scaled,
    )


def new_model(config: TrainConfig, prepared: PreparedDataset, data: WindowData) -> nn.Module:
    """The run's model, initialised from `config.seed`."""
    torch.manual_seed(config.seed)
    params = config.resolved_params()
    return create_model(config.model, len(data.features.columns), len(prepared.classes), data.seq_len, **params)


def fit_model(
    config: TrainConfig,
    model: nn.Module,
    data: WindowData,
    fit_dir: Path,
    checkpoint: tuple[dict[str, torch.Tensor], dict[str, Any]] | None,
    device: torch.device,
    progress: bool,
    on_epoch: Callable[[dict[str, Any]], None] | None,
    label: str = "",
) -> FitState:
    """Fit `model` on the training windows (from `checkpoint` when given), checkpointing every epoch in
    `fit_dir`; leaves the model with its best validation weights. A finished checkpoint fits no epoch."""
    fit_dir.mkdir(parents=True, exist_ok=True)
    fitter = Fitter(model, config, device)
    state = fitter.restore(*checkpoint) if checkpoint is not None else FitState(max_epochs=config.epochs)
    log = epoch_log(config, fit_dir, fresh=checkpoint is None)
    with (
        log if log is not None else nullcontext(),
        Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            TextColumn("{task.completed}/{task.total} {task.fields[stats]}"),
            TimeRemainingColumn(),
            console=STDERR,
            disable=not progress,
            transient=True,
        ) as bar,
    ):
        task = bar.add_task(
            f"{config.model} {config.features}{label}", total=state.max_epochs, completed=state.epoch, stats=""
        )

        def after_epoch(record: dict[str, Any]) -> None:
            tensors, extra = fitter.snapshot(state)
            save_checkpoint(fit_dir, state.epoch, tensors, extra)
            write_history(fit_dir, state.history)
            if log is not None:
                log_epoch(log, record)
            stats = (
                f"loss {record['train_loss']:.4f} val {record['val_loss']:.4f} "
                f"acc {record['val_accuracy']:.3f} lr {record['lr']:.1e}"
            )
            bar.update(task, completed=state.epoch, total=state.max_epochs, stats=stats)
            if on_epoch is not None:
                on_epoch(record)

        fit(fitter, data.windows["train"], data.windows["val"], state, after_epoch)
    model.load_state_dict(state.best_state)
    return state


def training_summary(config: TrainConfig, state: FitState, data: WindowData, model: nn.Module) -> dict[str, Any]:
    """The training figures of one fitted model (the `training` block of metrics.json)."""
    return {
        "epochs": state.epoch,
        "best_epoch": state.best_epoch,
        "monitor": config.monitor,
        "best_val_loss": state.best_loss,
        "best_val_accuracy": state.history[state.best_epoch - 1]["val_accuracy"],
        "extended": state.max_epochs > config.epochs,
        "stopped_early": state.epoch < state.max_epochs,
        "seconds_total": sum(h["seconds"] for h in state.history),
        "train_windows": len(data.windows["train"]),
        "parameters": sum(p.numel() for p in model.parameters()),
    }


def train_ensemble(
    config: TrainConfig,
    prepared: PreparedDataset,
    run_dir: Path,
    checkpoints: list[tuple[dict[str, torch.Tensor], dict[str, Any]] | None],
    device: torch.device,
    progress: bool,
    on_epoch: Callable[[dict[str, Any]], None] | None,
) -> RunResult:
    """A cross-fitted ensemble: the non-test chunks (or runs) are cut into K stratified folds; member k is
    validated (early stopping, kept weights, plateau schedule) on fold k and trained on the others, so every
    non-test window trains K − 1 members and no member sees a test window. The members share one scaler,
    fitted on all non-test rows. Validation metrics are out of fold (each window predicted by the member
    that did not train on it); the test windows are evaluated once, with the members' averaged probabilities.
    """
    started = time.perf_counter()
    scaled = ensemble_scaled_data(config, prepared)
    members, member_data, summaries = [], [], []
    for fold in range(config.ensemble):
        label = f" member {fold + 1}/{config.ensemble}"
        model, data, summary = fit_member(
            config, prepared, scaled, run_dir, fold, checkpoints[fold], device, progress, on_epoch, label
        )
        members.append(model)
        member_data.append(data)
        summaries.append(summary)
    ensemble = Ensemble(members)
    data = config_window_data(config, prepared, scaled)  # the test windows, the same for every member
    out_of_fold = [
        predict_logits(m, d.windows["val"], config.batch_size, device)
        for m, d in zip(members, member_data, strict=True)
    ]
    val_logits, val_labels = np.concatenate(out_of_fold), np.concatenate([d.windows["val"].labels for d in member_data])
    test_logits = predict_logits(ensemble, data.windows["test"], config.batch_size, device)
    metrics = {
        "val": logit_metrics(val_logits, val_labels, prepared.classes),
        "test": logit_metrics(test_logits, data.windows["test"].labels, prepared.classes),
        "training": {
            "ensemble": config.ensemble,
            "epochs": sum(m["epochs"] for m in summaries),
            "monitor": config.monitor,
            "seconds_this_session": time.perf_counter() - started,
            "seconds_total": sum(m["seconds_total"] for m in summaries),
            "train_windows": sum(m["train_windows"] for m in summaries),
            "parameters": sum(p.numel() for p in ensemble.parameters()),
            "members": summaries,
        },
    }
    title = f"{config.dataset} {config.features} {config.model} ×{config.ensemble} ({config.split.protocol} protocol)"
    status = "resumed" if any(checkpoints) else "trained"
    val = (val_logits, val_labels)
    rejection = fit_rejection(config, members, member_data, len(prepared.classes), device)
    result = finish_run(config, prepared, data, ensemble, val, test_logits, metrics, run_dir, title, status, rejection)
    for fold in range(config.ensemble):
        clear_checkpoint(member_dir(run_dir, fold))
    return result


def ensemble_scaled_data(config: TrainConfig, prepared: PreparedDataset) -> ScaledData:
    """The scaler every member of an ensemble shares: fitted on all non-test rows."""
    return scaled_data(prepared, config.features, config.split, fit_role=("train", "val"))


def fit_member(
    config: TrainConfig,
    prepared: PreparedDataset,
    scaled: ScaledData,
    run_dir: Path,
    fold: int,
    checkpoint: tuple[dict[str, torch.Tensor], dict[str, Any]] | None,
    device: torch.device,
    progress: bool,
    on_epoch: Callable[[dict[str, Any]], None] | None,
    label: str,
) -> tuple[nn.Module, WindowData, dict[str, Any]]:
    """Fit member `fold` of an ensemble run in its own folder: its model, windows and training summary."""
    member = config.member(fold)
    data = config_window_data(member, prepared, scaled)
    model = new_model(member, prepared, data)
    state = fit_model(member, model, data, member_dir(run_dir, fold), checkpoint, device, progress, on_epoch, label)
    return model, data, {"fold": fold, "seed": member.seed, **training_summary(member, state, data, model)}


def screen(config: TrainConfig, workdir: str | Path | None = None) -> dict[str, Any]:
    """What chooses between candidate points of one cell, on the final schedule: the validation predictions of
    member 0 alone for an ensemble (its validation fold is the same for every candidate), of the whole run for
    one model. Member 0 is trained in the run directory, so the ensemble of the chosen point continues from it
    (`train` with `resume`). Returns `val_accuracy` (at the kept epoch), `epochs` and `seconds` (its epochs),
    and per validation window `val_correct` (predicted right) and `val_chunk` (its chunk of the split)."""
    run_dir = run_directory(config, workdir)
    if config.ensemble == 1:
        train(config, workdir, resume=True, progress=False)
    prepared = PreparedDataset.open(config.dataset, workdir)
    scaled = None if config.ensemble == 1 else ensemble_scaled_data(config, prepared)
    device = pick_device(config.device)
    if done := finished_run(run_dir):
        training = done.metrics["training"]
        summary = training if config.ensemble == 1 else training["members"][0]
        model = members_of(load(run_dir).model)[0].to(device)
        member = config if config.ensemble == 1 else config.member(0)
        val = config_window_data(member, prepared, scaled).windows["val"]
    else:
        with run_lock(run_dir):
            fit_dir = member_dir(run_dir, 0)
            checkpoint = load_checkpoint(fit_dir) if fit_dir.is_dir() else None
            write_json_atomic(run_dir / CONFIG_FILE, config.to_dict())
            if config.threads:
                torch.set_num_threads(config.threads)
            model, data, summary = fit_member(
                config, prepared, scaled, run_dir, 0, checkpoint, device, False, None, " screening"
            )
            val = data.windows["val"]
    correct = predict_logits(model, val, config.batch_size, device).argmax(axis=1) == val.labels
    return {
        "val_accuracy": float(correct.mean()),
        "epochs": summary["epochs"],
        "seconds": summary["seconds_total"],
        "val_correct": correct,
        "val_chunk": val.segment,
    }


def finish_run(
    config: TrainConfig,
    prepared: PreparedDataset,
    data: WindowData,
    model: nn.Module,
    val: tuple[np.ndarray, np.ndarray],
    test_logits: np.ndarray,
    metrics: dict[str, Any],
    run_dir: Path,
    title: str,
    status: str,
    rejection: tuple[list[MahalanobisScore], np.ndarray] | None = None,
) -> RunResult:
    """Calibrate, choose the rejection threshold, then write the test predictions, the confusion and reliability
    plots, metrics.json and the bundle (last: it marks the run complete).

    `rejection`, for `config.rejection` = mahalanobis: the Mahalanobis statistics of each member (`fit_rejection`)
    and their scores of the `val` windows; otherwise windows are scored by their top calibrated probability.

    The temperature and the threshold (which rejects `FALSE_REJECTION` of the calibrated windows) are fitted on
    windows predicted by a model that did not train on them: the split's calibration chunks when it sets them
    aside (no member trained or early-stopped on them, so an ensemble gets a temperature of its own), else
    the `val` logits and labels (the validation windows; an ensemble's out-of-fold ones, for its threshold
    only: it keeps temperature 1). The test logits only report their effect.
    """
    test = data.windows["test"]
    val_logits, val_labels = val
    logits, labels = {"val": val_logits, "test": test_logits}, {"val": val_labels, "test": test.labels}
    role = config.split.calibration_role
    device = next(model.parameters()).device
    if role == "calibration":
        logits["calibration"] = predict_logits(model, data.windows["calibration"], config.batch_size, device)
        labels["calibration"] = data.windows["calibration"].labels
        temperature = fit_temperature(logits["calibration"], labels["calibration"])
        fitted_on = "calibration chunks (no model trained or early-stopped on them)"
    elif config.ensemble > 1:
        # an ensemble has no held-out predictions of its own: a temperature fitted on its members' out-of-fold
        # logits over-softens their average (measured: test ECE .02-.08 -> .08-.16), so it keeps temperature 1
        temperature, fitted_on = 1.0, "none (an ensemble: no held-out ensemble predictions)"
    else:
        temperature, fitted_on = fit_temperature(val_logits, val_labels), "validation windows"
    metrics["calibration"] = calibration_report(temperature, logits, labels, fitted_on)
    calibrated = {role: softmax(values / temperature, axis=1) for role, values in logits.items()}
    probabilities = calibrated["test"].astype(np.float32)  # what the bundle predicts
    statistics: list[MahalanobisScore] = []
    if rejection is None:
        scores = {r: max_probability(values) for r, values in calibrated.items()}
    else:
        statistics, val_scores = rejection
        scored = ScoredModel(model, statistics).to(device).eval()
        scores = {"val": val_scores}
        for r in logits.keys() - {"val"}:
            scores[r] = predict_array(lambda x: scored(x)[1], data.windows[r], config.batch_size, device)
    threshold = rejection_threshold(scores[role], FALSE_REJECTION)
    metrics["rejection"] = rejection_report(config.rejection, threshold, calibrated, labels, scores, FALSE_REJECTION)
    predictions = predictions_frame(test, probabilities, prepared.classes)
    write_predictions(run_dir, predictions)
    chunked = assign_chunks(predictions, data.split.chunks, data.seq_len)
    metrics["test"].update(chunk_report(chunked, len(prepared.classes), data.view.rate))
    plot_confusion(metrics["test"]["confusion"], prepared.classes, run_dir / "confusion.png", title)
    plot_reliability(test_logits, test.labels, temperature, run_dir / "reliability.png", f"{title}, test windows")
    write_json_atomic(run_dir / "metrics.json", metrics)
    meta = bundle_meta(config.to_dict(), prepared, data, config.resolved_params(), metrics)
    save_bundle(run_dir, model.cpu(), meta, [s.cpu() for s in statistics])
    clear_checkpoint(run_dir)
    return RunResult(run_dir, status, metrics)


def fit_rejection(
    config: TrainConfig, models: list[nn.Module], member_data: list[WindowData], classes: int, device: torch.device
) -> tuple[list[MahalanobisScore], np.ndarray] | None:
    """For `config.rejection` = mahalanobis: each model's Mahalanobis statistics, from the penultimate activations
    of the windows it trained on, and its scores of its own validation windows (out of fold for an ensemble's
    members), in the order of the validation logits. None for the top-probability score."""
    if config.rejection != MAHALANOBIS:
        return None
    statistics, val_scores = [], []
    for model, data in zip(models, member_data, strict=True):
        model.eval()
        train = data.windows["train"]
        embedded = predict_array(model.embed, train, config.batch_size, device)
        try:
            score = MahalanobisScore.fit(embedded, train.labels, classes).to(device)
        except ValueError as exc:
            raise ConfigError(f"--rejection mahalanobis: {exc}") from None
        statistics.append(score)
        val = data.windows["val"]
        val_scores.append(predict_array(lambda x, m=model, s=score: s(m.embed(x)), val, config.batch_size, device))
    return statistics, np.concatenate(val_scores)


def logit_metrics(logits: np.ndarray, labels: np.ndarray, classes: list[str]) -> dict[str, Any]:
    """Mean cross-entropy and classification metrics of a model's logits on labelled windows."""
    return {
        "loss": negative_log_likelihood(logits, labels),
        **classification_metrics(labels, logits.argmax(axis=1), classes),
    }


def write_history(run_dir: Path, history: list[dict[str, Any]]) -> None:
    """The per-epoch metrics log as CSV (rewritten atomically each epoch)."""
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=list(history[0]))
    writer.writeheader()
    writer.writerows(history)
    write_text_atomic(run_dir / "history.csv", text.getvalue())


def epoch_log(config: TrainConfig, fit_dir: Path, fresh: bool) -> SummaryWriter | None:
    """The TensorBoard writer of a fit in `fit_dir` when `config.log` asks for one, else None.

    It writes to `<fit_dir>/tensorboard/`; a resumed fit appends (a new event file, its epochs continuing the
    steps), a `fresh` one (no checkpoint: a new run or --force) first removes the events of an earlier fit.
    """
    if config.log != "tensorboard":
        return None
    require("tensorboard", "--log tensorboard")
    from torch.utils.tensorboard import SummaryWriter

    log_dir = fit_dir / TENSORBOARD_DIR
    if fresh:
        shutil.rmtree(log_dir, ignore_errors=True)
    return SummaryWriter(log_dir=str(log_dir))


def log_epoch(log: SummaryWriter, record: dict[str, Any]) -> None:
    """One epoch's history.csv row as TensorBoard scalars, one per column, at step `epoch` (flushed at once,
    so an interrupted run keeps the epochs it checkpointed)."""
    step = int(record["epoch"])
    for column, value in record.items():
        if column != "epoch":
            log.add_scalar(column, float(value), global_step=step)
    log.flush()
