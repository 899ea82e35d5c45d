"""Training configuration: everything that determines a run, hashed into its directory name."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from typing import Any

from surfclass.errors import ConfigError
from surfclass.io import sha256_json
from surfclass.models import (
    MAX_PROBABILITY,
    REJECTION_SCORES,
    baseline_params,
    canonical_name,
    default_params,
    is_baseline,
    model_kind,
)
from surfclass.names import check_name
from surfclass.splits import SplitConfig

#: validation metrics a run may select its weights on
MONITORS = ("val_loss", "val_accuracy")
#: the monitor of runs, budgets and studies unless told otherwise
DEFAULT_MONITOR = MONITORS[0]
#: where a run may log its epochs besides history.csv (`TrainConfig.log`; None: nowhere else)
LOGS = ("tensorboard",)


def check_grad_clip(grad_clip: float | None) -> None:
    """A ConfigError unless `grad_clip` is None (no clipping) or a positive gradient norm."""
    if grad_clip is not None and not grad_clip > 0:
        raise ConfigError(f"grad_clip must be > 0, or unset for no clipping; got {grad_clip}")


def check_ema_decay(ema_decay: float) -> None:
    """A ConfigError unless `ema_decay` is 0 (no weight averaging) or a decay in (0, 1)."""
    if not 0 <= ema_decay < 1:
        raise ConfigError(f"ema_decay must be in [0, 1) (0: off), got {ema_decay}")


def check_monitor(monitor: str) -> None:
    """A ConfigError unless `monitor` is one of `MONITORS`."""
    if monitor not in MONITORS:
        raise ConfigError(f"monitor must be one of {', '.join(MONITORS)}, not {monitor!r}")


#: AdamW weight decay by model when not given (the paper's code defaults)
DEFAULT_WEIGHT_DECAY = {"rnn": 1e-4, "cnn": 1e-4, "transformer": 1e-2, "mamba": 1e-2}


#: the keys of tuned parameters that are training settings, not model parameters
TUNED_TRAINING_KEYS = ("lr", "weight_decay", "batch_size", "seq_len")


@dataclass(frozen=True)
class TrainConfig:
    """One training run. `seq_len` None takes the dataset's default for the model and view."""

    dataset: str
    model: str
    features: str
    split: SplitConfig = field(default_factory=SplitConfig)
    seq_len: int | None = None
    params: dict[str, Any] = field(default_factory=dict)
    lr: float = 2e-3
    weight_decay: float | None = None
    batch_size: int = 256
    #: use every n-th training and validation window (a cheaper epoch; test always uses every window)
    train_stride: int = 1
    #: deep models: draw the strided training windows from a fresh random phase per segment at each epoch
    resample_train: bool = False
    #: first round of epochs; when validation still improves at its end, `extend_epochs` more follow once
    epochs: int = 150
    extend_epochs: int = 150
    #: "still improving" = the best monitored metric fell within the last this many epochs
    improving_window: int = 10
    #: stop after this many epochs without a better monitored metric
    early_stopping: int = 20
    #: the validation metric that keeps the weights and drives early stopping, extension and the plateau schedule
    monitor: str = DEFAULT_MONITOR
    #: deep models: rescale each step's gradients to at most this global L2 norm (None: no clipping)
    grad_clip: float | None = None
    #: deep models: the training loss's label smoothing (validation and test losses are never smoothed)
    label_smoothing: float = 0.0
    #: deep models, training windows only: the std of Gaussian noise added to every (standardised) value, and
    #: of a gain around 1 that multiplies each channel of a window (validation and test are never augmented)
    augment_noise: float = 0.0
    augment_scale: float = 0.0
    #: deep models: > 0 validates, keeps and bundles an exponential moving average of the weights, updated
    #: after every step with this decay (0: the weights themselves)
    ema_decay: float = 0.0
    plateau_factor: float = 0.5
    plateau_patience: int = 5
    min_lr: float = 1e-5
    seed: int = 0
    #: deep models: K > 1 trains a cross-fitted ensemble of K members (see `surfclass.training.trainer`)
    ensemble: int = 1
    #: the score the bundle rejects unknown surfaces with: the top calibrated probability, or (deep models)
    #: the penultimate layer's Mahalanobis score (`surfclass.models.rejection`)
    rejection: str = MAX_PROBABILITY
    threads: int | None = None
    device: str = "auto"
    #: deep models: "tensorboard" also writes each epoch's history.csv row as TensorBoard scalars to the
    #: `tensorboard/` folder beside it; like threads and device, not part of the run's identity
    log: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "model", canonical_name(self.model))  # `gru` trains (and names) the `rnn` run
        model_kind(self.model)  # an unknown model is named with the valid ones
        for kind, value in (("dataset", self.dataset), ("feature set", self.features), ("model", self.model)):
            check_name(kind, value)  # each becomes part of the run directory's path
        for name in ("batch_size", "train_stride", "epochs", "early_stopping", "plateau_patience", "improving_window"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.extend_epochs < 0:
            raise ConfigError(f"extend_epochs must be >= 0, got {self.extend_epochs}")
        if not self.lr > 0:
            raise ConfigError(f"lr must be > 0, got {self.lr}")
        check_monitor(self.monitor)
        check_grad_clip(self.grad_clip)
        if not 0 <= self.label_smoothing < 1:
            raise ConfigError(f"label_smoothing must be in [0, 1), got {self.label_smoothing}")
        for name in ("augment_noise", "augment_scale"):
            if not getattr(self, name) >= 0:
                raise ConfigError(f"{name} must be >= 0 (0: off), got {getattr(self, name)}")
            if getattr(self, name) and is_baseline(self.model):
                raise ConfigError(f"augmentation applies to deep models only; {self.model} is a classical baseline")
        check_ema_decay(self.ema_decay)
        if self.ema_decay and is_baseline(self.model):
            raise ConfigError(f"weight averaging applies to deep models only; {self.model} is a classical baseline")
        if self.ensemble < 1:
            raise ConfigError(f"ensemble must be >= 1 (1: a single model), got {self.ensemble}")
        if self.rejection not in REJECTION_SCORES:
            raise ConfigError(f"rejection must be one of {', '.join(REJECTION_SCORES)}, not {self.rejection!r}")
        if self.rejection != MAX_PROBABILITY and is_baseline(self.model):
            raise ConfigError(
                f"--rejection {self.rejection} needs a deep model's penultimate layer; {self.model} is a classical "
                "baseline (it rejects with its top probability)"
            )
        if self.label_smoothing and is_baseline(self.model):
            raise ConfigError(f"label smoothing applies to deep models only; {self.model} is a classical baseline")
        if self.ensemble > 1 and is_baseline(self.model):
            raise ConfigError(f"--ensemble trains deep models only; {self.model} is a classical baseline")
        if self.ensemble > 1 and self.split.val_folds:
            raise ConfigError("an ensemble makes its own validation folds: give it a split without val_folds")
        if self.device not in ("auto", "cpu", "cuda"):
            raise ConfigError(f"device must be auto, cpu or cuda, got {self.device!r}")
        if self.log is not None and self.log not in LOGS:
            raise ConfigError(f"log must be {' or '.join(LOGS)} (or unset for none), got {self.log!r}")
        if self.log is not None and is_baseline(self.model):
            raise ConfigError(f"--log logs the epochs of deep models only; {self.model} is a classical baseline")

    @property
    def role_strides(self) -> dict[str, int]:
        """The window stride of each role the run has windows of: `train_stride` for all but test (every window)."""
        return {role: self.train_stride for role in self.split.run_roles if role != "test"}

    @property
    def resolved_weight_decay(self) -> float:
        if self.weight_decay is not None:
            return self.weight_decay
        return DEFAULT_WEIGHT_DECAY.get(self.model, 1e-4)

    def resolved_params(self) -> dict[str, Any]:
        """The model's (or baseline's) default parameters overridden by `params`: what the run uses."""
        if is_baseline(self.model):
            return baseline_params(self.model, self.params)
        return {**default_params(self.model), **self.params}

    def member(self, fold: int) -> TrainConfig:
        """The run of an ensemble's member `fold`: validated on that fold of the non-test data, trained on the
        others, with its own seed (`seed` × K + fold)."""
        (split,) = self.split.cross_fit_configs(self.ensemble)[fold : fold + 1]
        return replace(self, split=split, ensemble=1, seed=self.seed * self.ensemble + fold)

    def to_dict(self) -> dict[str, Any]:
        raw = {**asdict(self), "split": self.split.to_dict()}
        if self.ensemble == 1:
            del raw["ensemble"]
        if self.rejection == MAX_PROBABILITY:
            del raw["rejection"]
        if self.log is None:
            del raw["log"]
        return raw

    @classmethod
    def from_dict(cls, raw: dict[str, Any]) -> TrainConfig:
        return cls(**{**raw, "split": SplitConfig(**raw["split"])})

    @classmethod
    def from_options(cls, tuned: Mapping[str, Any] | None = None, **options: Any) -> TrainConfig:
        """A config from a user's options, where None means "not given", and optionally tuned parameters (a
        `<study>.best.json` or a plain mapping: model parameters plus lr, weight_decay, batch_size, seq_len).

        Given options win over tuned values, and those over the defaults. `epochs` given alone trains at most
        that many epochs (no extension); without it, the paper's 150 (+150).
        """
        given = {key: value for key, value in options.items() if value is not None}
        params = dict(tuned or {})
        for key in TUNED_TRAINING_KEYS:
            value = params.pop(key, None)
            if value is not None and key not in given:
                given[key] = value
        if "epochs" in given and "extend_epochs" not in given:
            given["extend_epochs"] = 0
        return cls(**given, params={**params, **given.pop("params", {})})

    def run_name(self) -> str:
        """Directory name: readable fields plus a hash of everything that changes the result.

        The hash covers the resolved parameters and weight decay, so a changed default makes a new run;
        `resample_train`, `monitor`, `grad_clip`, `label_smoothing`, augmentation, `ema_decay`, `ensemble` and
        `rejection` enter it only when not at their defaults, so runs from before those options keep their names.
        `threads`, `device` and `log` never enter it: a run trained on more threads, another device or with
        TensorBoard logs is the same run."""
        identity = {k: v for k, v in self.to_dict().items() if k not in ("threads", "device", "log")}
        if not self.resample_train:
            del identity["resample_train"]
        if self.monitor == DEFAULT_MONITOR:
            del identity["monitor"]
        if self.grad_clip is None:
            del identity["grad_clip"]
        for name in ("label_smoothing", "augment_noise", "augment_scale", "ema_decay"):
            if not getattr(self, name):
                del identity[name]
        identity.update(params=self.resolved_params(), weight_decay=self.resolved_weight_decay)
        protocol = self.split.protocol
        kind = f"{self.model}x{self.ensemble}" if self.ensemble > 1 else self.model
        return f"{kind}-{self.features}-{protocol}-s{self.seed}-{sha256_json(identity)[:8]}"
