"""Compute budgets of `surfclass reproduce`: tuning trials/epochs, training schedule, window stride.

The stride is given in seconds of data so that one budget means the same on 6.5 Hz and 100 Hz
views: training and tuning use one window every `stride_seconds` (at least every row); the test
set always uses every window. Besides the named budgets, a YAML/JSON file defines one (`read_budget`).
"""

from __future__ import annotations

import math
import re
from dataclasses import MISSING, asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

from surfclass.errors import ConfigError
from surfclass.io import read_mapping, sha256_json
from surfclass.training.config import DEFAULT_MONITOR, check_ema_decay, check_grad_clip, check_monitor

#: what a budget's name may hold (it names the folders of its records)
BUDGET_NAME = r"[A-Za-z0-9_]+"


@dataclass(frozen=True)
class Budget:
    """How much compute a reproduction may spend per cell."""

    name: str
    seq_len_trials: int
    seq_len_epochs: int
    params_trials: int
    params_epochs: int
    epochs: int
    extend_epochs: int
    early_stopping: int
    improving_window: int
    stride_seconds: float
    batch_size: int = 256
    #: draw the strided training windows from a fresh random phase at each epoch (tuning and training)
    resample_train: bool = False
    #: the validation metric the final training selects its weights and stops on (tuning always uses the loss)
    monitor: str = DEFAULT_MONITOR
    #: deep models, tuning and training: rescale each step's gradients to at most this L2 norm (None: none)
    grad_clip: float | None = None
    #: deep models' final trainings: K > 1 trains each as a cross-fitted ensemble of K members
    ensemble: int = 1
    #: deep models' final trainings: > 0 keeps a moving average of the weights with this decay (`--ema-decay`)
    ema_decay: float = 0.0
    #: how every study draws its first trials (`surfclass.tuning.tuner.DESIGNS`): `random` or `sobol`
    tuning_design: str = "random"
    #: each set's stage-2 study starts from the best points of the sets before it on its view (same protocol,
    #: model and test fold), enqueued as its first trials
    warm_start: bool = False
    #: deep models' final trainings only: fresh strided windows at each epoch, as `resample_train` does for the
    #: trainings and the tuning trials alike (so the tuning stays that of the budget without it)
    resample_final: bool = False
    #: the name of a budget whose studies, window lengths and baseline cells this one shares, where their
    #: numbers but for the final trainings' options are equal (None: its own name)
    tuning_from: str | None = None
    #: deep cells (protocols without test folds): also screen the best stage-2 points of the view's other sets
    #: on the final schedule (one ensemble member each, or one model); the highest validation accuracy wins
    transfer: bool = False
    #: with `transfer`: another set's point replaces the cell's own only where its validation accuracy is higher
    #: by more than this many standard errors of the paired difference (windows grouped by chunk); 0: any margin
    transfer_margin: float = 0.0

    def __post_init__(self) -> None:
        check_monitor(self.monitor)
        check_grad_clip(self.grad_clip)
        check_ema_decay(self.ema_decay)
        if self.tuning_design not in ("random", "sobol"):
            raise ConfigError(f"tuning_design must be random or sobol, not {self.tuning_design!r}")
        if self.tuning_from is not None and not (
            isinstance(self.tuning_from, str) and re.fullmatch(BUDGET_NAME, self.tuning_from)
        ):
            raise ConfigError(f"tuning_from must name a budget (letters, digits or _), not {self.tuning_from!r}")
        if not (isinstance(self.transfer_margin, int | float) and 0 <= self.transfer_margin < math.inf):
            raise ConfigError(f"transfer_margin must be a number of standard errors >= 0, not {self.transfer_margin!r}")

    def stride(self, rate: float) -> int:
        """Rows between consecutive training windows on a view sampled at `rate` Hz."""
        return max(1, math.floor(self.stride_seconds * rate + 1e-9))

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @property
    def key(self) -> str:
        """Name plus a hash of the numbers: records of an edited budget are never mixed with the old ones.

        The fields after `batch_size` enter the hash only when not at their defaults, so budgets from before
        those fields keep their keys."""
        numbers = self.to_dict()
        names = [f.name for f in fields(self)]
        for later in fields(self)[names.index("batch_size") + 1 :]:
            if numbers[later.name] == later.default:
                del numbers[later.name]
        return f"{self.name}-{sha256_json(numbers)[:8]}"

    def for_tuning(self) -> Budget:
        """The budget whose studies and window lengths this one shares: the same but for `monitor`, `ensemble`,
        `ema_decay`, `resample_final` and `transfer` (with its margin), which only the final trainings use,
        `warm_start` (a warm stage-2 study has a name and identity of its own; stage 1 and the first set of each
        view are the cold ones), and named `tuning_from` where given."""
        return replace(
            self.shared(),
            monitor=DEFAULT_MONITOR,
            ensemble=1,
            ema_decay=0.0,
            warm_start=False,
            transfer=False,
            transfer_margin=0.0,
        )

    def shared(self) -> Budget:
        """This budget under the name of the budget it shares its tuning with (`tuning_from`, else its own),
        without `tuning_from` and `resample_final`; where `tuning_from` names a built-in budget, with that
        budget's final-training schedule (`FINAL_SCHEDULE`), which its studies and baselines never use."""
        built_in = BUDGETS.get(self.tuning_from or "")
        schedule = {name: getattr(built_in, name) for name in FINAL_SCHEDULE} if built_in else {}
        return replace(self, name=self.tuning_from or self.name, tuning_from=None, resample_final=False, **schedule)

    def for_baselines(self) -> Budget:
        """The budget whose baseline cells this one shares: baselines neither resample, monitor, clip, form
        ensembles nor average weights, and do not tune."""
        return replace(
            self.shared(),
            resample_train=False,
            monitor=DEFAULT_MONITOR,
            grad_clip=None,
            ensemble=1,
            ema_decay=0.0,
            tuning_design="random",
            warm_start=False,
            transfer=False,
            transfer_margin=0.0,
        )


#: the fields only the final trainings use besides `monitor`, `ensemble`, `ema_decay`, `resample_final`,
#: `transfer` and `transfer_margin`
FINAL_SCHEDULE = ("epochs", "extend_epochs", "early_stopping", "improving_window")

BUDGETS: dict[str, Budget] = {
    # the paper's budget (§III-B): 80 trials x 20 epochs per study, 150 (+150) training epochs, every window
    "paper": Budget("paper", 80, 20, 80, 20, 150, 150, 20, 10, 0.0),
    # a few short trials per study and 24 (+24) epochs on one window every 0.4 s: the BorealTC deep table
    # (paper protocol) took 71 min of wall time with --workers 2 on two CPU cores, from an empty work directory
    "fast": Budget("fast", 4, 4, 6, 4, 24, 24, 6, 4, 0.4),
    # minutes for a whole table: checks that every step runs, not what the models can do
    "smoke": Budget("smoke", 2, 3, 2, 3, 3, 0, 3, 3, 1.0),
    # `fast` plus the three knobs measured to help (results/ablations): every deep cell a cross-fitted ensemble
    # of 4, each member keeping the weights of its best validation accuracy (BorealTC CNN, seeds 0-2: +3.3
    # points on the mean of the six sets, for 3.2x the CPU) and averaging its weights (+0.6 more, 1.16x)
    "recipe": Budget("recipe", 4, 4, 6, 4, 24, 24, 6, 4, 0.4, monitor="val_accuracy", ensemble=4, ema_decay=0.99),
}


#: the budget fields that may be 0 (no extension round, every row); the other numbers must be positive
MAY_BE_ZERO = ("extend_epochs", "stride_seconds", "ema_decay", "transfer_margin")


def get_budget(spec: str) -> Budget:
    """A named budget, or the budget a YAML/JSON file defines (see `read_budget`)."""
    if spec in BUDGETS:
        return BUDGETS[spec]
    if Path(spec).suffix.lower() in (".yaml", ".yml", ".json"):
        return read_budget(Path(spec))
    raise ConfigError(f"unknown budget {spec!r}; expected one of {', '.join(BUDGETS)} or a YAML/JSON budget file")


def read_budget(path: Path) -> Budget:
    """A budget from a file: `name` (its own, not a built-in one), optionally `base` (a named budget whose
    numbers it starts from), and any of the budget's fields; without `base` every field is required."""
    raw = read_mapping(path, "budget", "a budget file holds a mapping of budget fields to values")
    known = {f.name: f for f in fields(Budget)}
    unknown = sorted(set(raw) - set(known) - {"base"})
    if unknown:
        raise ConfigError(f"{path}: unknown budget field(s) {', '.join(unknown)}; valid: base, {', '.join(known)}")
    name = raw.get("name")
    if not isinstance(name, str) or not re.fullmatch(BUDGET_NAME, name):
        raise ConfigError(f"{path}: 'name' must be letters, digits or _ (it names the budget's records), not {name!r}")
    if name in BUDGETS:
        raise ConfigError(f"{path}: {name!r} is a built-in budget; give this budget its own name")
    base = raw.pop("base", None)
    if base is not None:
        if base not in BUDGETS:
            raise ConfigError(f"{path}: base {base!r} is not a named budget ({', '.join(BUDGETS)})")
        raw = {**BUDGETS[base].to_dict(), **raw}
    missing = [n for n, f in known.items() if n not in raw and f.default is MISSING]
    if missing:
        raise ConfigError(f"{path}: missing budget field(s) {', '.join(missing)} (or give a 'base' budget)")
    for field_name, value in raw.items():
        kind = known[field_name].type
        if kind == "int" and (isinstance(value, bool) or not isinstance(value, int)):
            raise ConfigError(f"{path}: {field_name} must be a whole number, not {value!r}")
        optional = kind == "float | None"
        is_number = isinstance(value, int | float) and not isinstance(value, bool)
        if kind in ("float", "float | None") and not is_number and not (optional and value is None):
            unit = " of seconds" if field_name.endswith("_seconds") else ""
            expected = "a number or null" if optional else f"a number{unit}"
            raise ConfigError(f"{path}: {field_name} must be {expected}, not {value!r}")
        if kind == "bool" and not isinstance(value, bool):
            raise ConfigError(f"{path}: {field_name} must be true or false, not {value!r}")
        if kind in ("int", "float") and (value < 0 or (value == 0 and field_name not in MAY_BE_ZERO)):
            raise ConfigError(f"{path}: {field_name} must be {'≥ 0' if field_name in MAY_BE_ZERO else '> 0'}")
    try:
        return Budget(**{**raw, "stride_seconds": float(raw["stride_seconds"])})
    except ConfigError as error:
        raise ConfigError(f"{path}: {error}") from None
