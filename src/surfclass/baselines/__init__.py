"""Classical baselines trained and bundled like the deep models, on the same windows, splits and scaling.

- `minirocket`: MiniRocket features (aeon) + a ridge classifier on standardised features;
- `gbm`: per-window summary statistics and band energies per channel + LightGBM.

They are not PyTorch modules and are not in the model registry: `surfclass.training.train` and
`surfclass.load` dispatch to them by name. Both need the `baselines` extra (aeon, lightgbm).
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any

from surfclass.errors import ConfigError

#: the baseline names, as given to `TrainConfig.model` / `surfclass train --model`
BASELINES = ("gbm", "minirocket")
INSTALL_HINT = 'pip install "surfclass[baselines]"'
#: the third-party package each baseline needs
_REQUIRES = {"minirocket": "aeon", "gbm": "lightgbm"}


def is_baseline(name: str) -> bool:
    """True when `name` is a classical baseline rather than a registered PyTorch model."""
    return name in BASELINES


def baseline_module(name: str) -> ModuleType:
    """The module implementing baseline `name`; a ConfigError naming the extra when its package is missing."""
    if not is_baseline(name):
        raise ConfigError(f"unknown baseline {name!r}; valid baselines: {', '.join(BASELINES)}")
    package = _REQUIRES[name]
    try:
        importlib.import_module(package)
    except ImportError:
        raise ConfigError(f"the {name} baseline needs the {package} package: {INSTALL_HINT}") from None
    return importlib.import_module(f"surfclass.baselines.{name}")


def baseline_params(name: str, given: dict[str, Any]) -> dict[str, Any]:
    """Baseline `name`'s `DEFAULT_PARAMS` overridden by `given`; a ConfigError for a name it does not have."""
    defaults = baseline_module(name).DEFAULT_PARAMS
    unknown = sorted(set(given) - set(defaults))
    if unknown:
        raise ConfigError(
            f"baseline {name!r} has no parameter(s) {', '.join(map(repr, unknown))}; valid ones: {', '.join(defaults)}"
        )
    return {**defaults, **given}


__all__ = ["BASELINES", "INSTALL_HINT", "baseline_module", "baseline_params", "is_baseline"]
