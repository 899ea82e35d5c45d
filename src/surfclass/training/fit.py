"""The epoch loop shared by training and tuning: AdamW, plateau schedule, early stopping, the paper's
one-time extension, and the best-on-validation weights, all on one monitored validation metric."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from torch import nn

from surfclass.errors import ConfigError
from surfclass.training.checkpoint import optimizer_from_state, optimizer_to_state, prefixed, unprefixed
from surfclass.training.config import TrainConfig
from surfclass.windows import Windows


def pick_device(requested: str) -> torch.device:
    if requested == "cuda" and not torch.cuda.is_available():
        raise ConfigError("device cuda was requested but CUDA is not available")
    if requested == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(requested)


def autocast(device: torch.device) -> torch.autocast:
    """bf16 autocast on CUDA; plain fp32 (autocast disabled) on CPU."""
    return torch.autocast(device_type=device.type, dtype=torch.bfloat16, enabled=device.type == "cuda")


def augment(x: torch.Tensor, noise: float, scale: float, generator: torch.Generator) -> torch.Tensor:
    """Training windows (batch, seq_len, channels) with each channel of a window multiplied by a gain drawn
    from N(1, scale²), then Gaussian noise of std `noise` added to every value (drawn by `generator`, on CPU)."""
    batch, _, channels = x.shape
    if scale:
        x = x * (1.0 + scale * torch.randn(batch, 1, channels, generator=generator)).to(x.device)
    if noise:
        x = x + (noise * torch.randn(x.shape, generator=generator)).to(x.device)
    return x


def run_epoch(
    model: nn.Module,
    windows: Windows,
    batch_size: int,
    device: torch.device,
    optimizer: torch.optim.Optimizer | None = None,
    seed: int | None = None,
    grad_clip: float | None = None,
    label_smoothing: float = 0.0,
    augment_noise: float = 0.0,
    augment_scale: float = 0.0,
    after_step: Callable[[], None] | None = None,
) -> tuple[float, np.ndarray]:
    """One pass over `windows`: trains when an optimizer is given (shuffled with `seed`; each step's
    gradients rescaled to a global L2 norm of at most `grad_clip` when given; the loss smoothed by
    `label_smoothing` and the windows augmented by `augment` with `augment_noise` and `augment_scale`, drawn
    from `seed` too, in training only). `after_step` runs after every optimizer step.

    Returns the mean cross-entropy and the predicted class of every window (in window order when
    not training).
    """
    training = optimizer is not None
    model.train(training)
    loss_fn = nn.CrossEntropyLoss(reduction="sum", label_smoothing=label_smoothing if training else 0.0)
    total, seen, predictions = 0.0, 0, []
    augmenting = training and (augment_noise > 0 or augment_scale > 0)
    generator = torch.Generator().manual_seed(seed if seed is not None else 0) if augmenting else None
    with torch.set_grad_enabled(training):
        for x, y in windows.batches(batch_size, shuffle=training, seed=seed):
            inputs = torch.from_numpy(x).to(device, non_blocking=True)
            targets = torch.from_numpy(y).to(device, non_blocking=True)
            if augmenting:
                inputs = augment(inputs, augment_noise, augment_scale, generator)
            with autocast(device):
                logits = model(inputs)
                loss = loss_fn(logits.float(), targets)
            if training:
                optimizer.zero_grad(set_to_none=True)
                (loss / len(y)).backward()
                if grad_clip is not None:
                    nn.utils.clip_grad_norm_(model.parameters(), grad_clip)
                optimizer.step()
                if after_step is not None:
                    after_step()
            total += float(loss.detach())
            seen += len(y)
            predictions.append(logits.argmax(dim=1).cpu().numpy())
    return total / max(seen, 1), np.concatenate(predictions) if predictions else np.empty(0, np.int64)


def predict_logits(model: nn.Module, windows: Windows, batch_size: int, device: torch.device) -> np.ndarray:
    """Logits (windows, classes) of `windows` as float32, in window order (their softmax: class probabilities)."""
    model.eval()
    return predict_array(model, windows, batch_size, device)


@torch.no_grad()
def predict_array(
    function: Callable[[torch.Tensor], torch.Tensor], windows: Windows, batch_size: int, device: torch.device
) -> np.ndarray:
    """`function` (a model in eval mode, its `embed`, a score) of every batch of `windows`, as float32 in window
    order."""
    parts = []
    for x, _ in windows.batches(batch_size):
        with autocast(device):
            values = function(torch.from_numpy(x).to(device))
        parts.append(values.float().cpu().numpy())
    return np.concatenate(parts)


def extended_limit(config: TrainConfig, epoch: int, max_epochs: int, best_epoch: int) -> int:
    """The epoch limit after `epoch`: one extension by `extend_epochs` when the first round ends while the
    monitored metric is still improving (its best fell within the last `improving_window` epochs)."""
    first_round_ends = epoch == max_epochs == config.epochs and config.extend_epochs > 0
    if first_round_ends and epoch - best_epoch < config.improving_window:
        return max_epochs + config.extend_epochs
    return max_epochs


def stops_early(config: TrainConfig, epoch: int, best_epoch: int) -> bool:
    """Early stopping: `early_stopping` epochs without a better monitored validation metric."""
    return epoch - best_epoch >= config.early_stopping


@dataclass
class FitState:
    """Progress of a fit: per-epoch records and the best-on-validation weights so far."""

    max_epochs: int
    history: list[dict[str, Any]] = field(default_factory=list)
    best_state: dict[str, torch.Tensor] | None = None
    best_loss: float = math.inf
    best_epoch: int = 0

    @property
    def epoch(self) -> int:
        return len(self.history)


def improves(monitor: str, record: dict[str, Any], state: FitState) -> bool:
    """Whether an epoch's record beats the best so far on `monitor`: a lower validation loss, or a higher
    validation accuracy (a tie broken by the lower loss)."""
    if state.best_state is None:
        return True
    if monitor == "val_loss":
        return record["val_loss"] < state.best_loss
    best = state.history[state.best_epoch - 1]
    return (record["val_accuracy"], -record["val_loss"]) > (best["val_accuracy"], -best["val_loss"])


class Fitter:
    """A model with its AdamW optimizer and ReduceLROnPlateau schedule (on the monitored metric), and with
    `ema_decay` an exponential moving average of its weights (`AveragedModel`) that is validated and kept
    in their place."""

    def __init__(self, model: nn.Module, config: TrainConfig, device: torch.device) -> None:
        self.model = model.to(device)
        self.config = config
        self.device = device
        self.optimizer = torch.optim.AdamW(model.parameters(), lr=config.lr, weight_decay=config.resolved_weight_decay)
        self.scheduler = torch.optim.lr_scheduler.ReduceLROnPlateau(
            self.optimizer,
            mode="min" if config.monitor == "val_loss" else "max",
            factor=config.plateau_factor,
            patience=config.plateau_patience,
            min_lr=config.min_lr,
        )
        self.averaged = None
        if config.ema_decay:
            from torch.optim.swa_utils import AveragedModel, get_ema_multi_avg_fn

            multi_avg_fn = get_ema_multi_avg_fn(config.ema_decay)
            self.averaged = AveragedModel(self.model, multi_avg_fn=multi_avg_fn, use_buffers=True)

    @property
    def evaluated(self) -> nn.Module:
        """The weights that are validated and kept: the moving average when there is one."""
        return self.model if self.averaged is None else self.averaged.module

    def average(self) -> None:
        """Fold the current weights into the moving average (after every optimizer step)."""
        self.averaged.update_parameters(self.model)

    def epoch(self, train: Windows, val: Windows, state: FitState) -> dict[str, Any]:
        """Train one epoch, validate, step the schedule and update `state`; returns the epoch's record."""
        began = time.perf_counter()
        number = state.epoch + 1
        train_loss, _ = run_epoch(
            self.model,
            train,
            self.config.batch_size,
            self.device,
            self.optimizer,
            seed=self.config.seed * 100_003 + number,
            grad_clip=self.config.grad_clip,
            label_smoothing=self.config.label_smoothing,
            augment_noise=self.config.augment_noise,
            augment_scale=self.config.augment_scale,
            after_step=None if self.averaged is None else self.average,
        )
        val_loss, val_pred = run_epoch(self.evaluated, val, self.config.batch_size, self.device)
        record = {
            "epoch": number,
            "train_loss": train_loss,
            "val_loss": val_loss,
            "val_accuracy": float((val_pred == val.labels).mean()) if len(val) else math.nan,
        }
        self.scheduler.step(record[self.config.monitor])
        if improves(self.config.monitor, record, state):
            state.best_loss, state.best_epoch = val_loss, number
            state.best_state = {k: v.detach().clone() for k, v in self.evaluated.state_dict().items()}
        record.update(lr=self.optimizer.param_groups[0]["lr"], seconds=time.perf_counter() - began)
        state.history.append(record)
        state.max_epochs = extended_limit(self.config, number, state.max_epochs, state.best_epoch)
        return record

    def snapshot(self, state: FitState) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
        """Everything needed to continue later: tensors (weights, optimizer, RNG) and JSON data."""
        optim_tensors, optim_state = optimizer_to_state(self.optimizer)
        tensors = {
            **prefixed("model", self.model.state_dict()),
            **prefixed("best", state.best_state),
            **prefixed("optim", optim_tensors),
            "rng.torch": torch.get_rng_state(),
            **({} if self.averaged is None else prefixed("ema", self.averaged.state_dict())),
        }
        extra = {
            "history": state.history,
            "best_loss": state.best_loss,
            "best_epoch": state.best_epoch,
            "max_epochs": state.max_epochs,
            "optimizer": optim_state,
            "scheduler": self.scheduler.state_dict(),
        }
        return tensors, extra

    def restore(self, tensors: dict[str, torch.Tensor], extra: dict[str, Any]) -> FitState:
        """Continue from a snapshot; returns the fit state it held."""
        self.model.load_state_dict(unprefixed("model", tensors))
        optimizer_from_state(self.optimizer, unprefixed("optim", tensors), extra["optimizer"])
        self.scheduler.load_state_dict(extra["scheduler"])
        torch.set_rng_state(tensors["rng.torch"])
        if self.averaged is not None:
            self.averaged.load_state_dict(unprefixed("ema", tensors))
        return FitState(
            max_epochs=extra["max_epochs"],
            history=extra["history"],
            best_state=unprefixed("best", tensors),
            best_loss=extra["best_loss"],
            best_epoch=extra["best_epoch"],
        )


def fit(
    fitter: Fitter,
    train: Windows,
    val: Windows,
    state: FitState,
    after_epoch: Callable[[dict[str, Any]], None] | None = None,
) -> FitState:
    """Run epochs until the limit or early stopping; `after_epoch` sees each record (and may raise to stop)."""
    while state.epoch < state.max_epochs and not stops_early(fitter.config, state.epoch, state.best_epoch):
        record = fitter.epoch(train, val, state)
        if after_epoch is not None:
            after_epoch(record)
    return state
