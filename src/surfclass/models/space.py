"""Declarative hyper-parameter search spaces, as plain data.

A space is a `dict[str, Param]`. `sample_params` turns it into concrete values by calling the
`suggest_*` methods of any object with Optuna's trial API (duck typed: optuna is never imported).
The checks `check_int` / `check_float` validate a model's concrete hyper-parameters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any, Protocol

from surfclass.errors import ConfigError


@dataclass(frozen=True)
class IntParam:
    """An integer in [low, high] (inclusive), optionally sampled on a log scale, on a grid of `step`."""

    low: int
    high: int
    log: bool = False
    step: int = 1

    def __post_init__(self) -> None:
        if self.low > self.high:
            raise ConfigError(f"IntParam: low must be <= high, got low={self.low}, high={self.high}")
        if self.step < 1:
            raise ConfigError(f"IntParam: step must be >= 1, got step={self.step}")
        if self.log and (self.low < 1 or self.step != 1):
            raise ConfigError(f"IntParam: log=True needs low >= 1 and step=1, got low={self.low}, step={self.step}")

    def contains(self, value: Any) -> bool:
        """Whether `value` is an integer of this range and grid."""
        return _is_int(value) and self.low <= value <= self.high and (value - self.low) % self.step == 0


@dataclass(frozen=True)
class FloatParam:
    """A float in [low, high], optionally sampled on a log scale."""

    low: float
    high: float
    log: bool = False

    def __post_init__(self) -> None:
        if not self.low <= self.high:
            raise ConfigError(f"FloatParam: low must be <= high, got low={self.low}, high={self.high}")
        if self.log and self.low <= 0:
            raise ConfigError(f"FloatParam: log=True needs low > 0, got low={self.low}")

    def contains(self, value: Any) -> bool:
        """Whether `value` is a number inside [low, high]."""
        return isinstance(value, Real) and not isinstance(value, bool) and self.low <= value <= self.high


@dataclass(frozen=True)
class CategoricalParam:
    """One of a fixed tuple of choices (None, bool, int, float or str, as Optuna allows)."""

    choices: tuple

    def __post_init__(self) -> None:
        object.__setattr__(self, "choices", tuple(self.choices))
        if not self.choices:
            raise ConfigError("CategoricalParam: choices must not be empty")

    def contains(self, value: Any) -> bool:
        """Whether `value` is one of the choices."""
        return value in self.choices


Param = IntParam | FloatParam | CategoricalParam


class Trial(Protocol):
    """The part of `optuna.trial.Trial` that `sample_params` uses."""

    def suggest_int(self, name: str, low: int, high: int, *, step: int = 1, log: bool = False) -> int: ...

    def suggest_float(self, name: str, low: float, high: float, *, log: bool = False) -> float: ...

    def suggest_categorical(self, name: str, choices: Any) -> Any: ...


def sample_params(space: dict[str, Param], trial: Trial) -> dict[str, Any]:
    """Draw one value per parameter of `space` from `trial`; returns {name: value} in the space's order."""
    params: dict[str, Any] = {}
    for name, param in space.items():
        if isinstance(param, IntParam):
            params[name] = trial.suggest_int(name, param.low, param.high, step=param.step, log=param.log)
        elif isinstance(param, FloatParam):
            params[name] = trial.suggest_float(name, param.low, param.high, log=param.log)
        elif isinstance(param, CategoricalParam):
            params[name] = trial.suggest_categorical(name, list(param.choices))
        else:
            raise ConfigError(f"search space entry {name!r} is not a Param: {param!r}")
    return params


def _is_int(value: Any) -> bool:
    return isinstance(value, Integral) and not isinstance(value, bool)


def check_int(name: str, value: Any, low: int, high: int | None = None) -> int:
    """Return `value` as an int, or raise ConfigError naming `name` if it is not an integer in [low, high]."""
    if not _is_int(value) or value < low or (high is not None and value > high):
        bound = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ConfigError(f"{name} must be an integer {bound}, got {value!r}")
    return int(value)


def check_float(name: str, value: Any, low: float, high: float, *, low_open: bool = False) -> float:
    """Return `value` as a float, or raise ConfigError naming `name` if it is not a number in the range."""
    ok = isinstance(value, Real) and not isinstance(value, bool) and math.isfinite(value)
    ok = ok and (value > low if low_open else value >= low) and value <= high
    if not ok:
        bracket = "(" if low_open else "["
        raise ConfigError(f"{name} must be a number in {bracket}{low}, {high}], got {value!r}")
    return float(value)
