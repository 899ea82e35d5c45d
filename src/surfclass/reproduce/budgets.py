"""Named compute budgets of `surfclass reproduce`: tuning trials/epochs, training schedule, window stride.

The stride is given in seconds of data so that one budget means the same on 6.5 Hz and 100 Hz
views: training and tuning use one window every `stride_seconds` (at least every row); the test
set always uses every window.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from surfclass.errors import ConfigError
from surfclass.io import sha256_json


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

    def stride(self, rate: float) -> int:
        """Rows between consecutive training windows on a view sampled at `rate` Hz."""
        return max(1, math.floor(self.stride_seconds * rate + 1e-9))

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @property
    def key(self) -> str:
        """Name plus a hash of the numbers: records of an edited budget are never mixed with the old ones.

        `resample_train` enters the hash only when set, so budgets from before that option keep their keys."""
        numbers = self.to_dict()
        if not self.resample_train:
            del numbers["resample_train"]
        return f"{self.name}-{sha256_json(numbers)[:8]}"


BUDGETS: dict[str, Budget] = {
    # the paper's budget (§III-B): 80 trials x 20 epochs per study, 150 (+150) training epochs, every window
    "paper": Budget("paper", 80, 20, 80, 20, 150, 150, 20, 10, 0.0),
    # a few short trials per study and 24 (+24) epochs on one window every 0.4 s: the BorealTC deep table
    # (paper protocol) took 71 min of wall time with --workers 2 on two CPU cores, from an empty work directory
    "fast": Budget("fast", 4, 4, 6, 4, 24, 24, 6, 4, 0.4),
    # minutes for a whole table: checks that every step runs, not what the models can do
    "smoke": Budget("smoke", 2, 3, 2, 3, 3, 0, 3, 3, 1.0),
}


def get_budget(name: str) -> Budget:
    try:
        return BUDGETS[name]
    except KeyError:
        raise ConfigError(f"unknown budget {name!r}; expected one of {', '.join(BUDGETS)}") from None
