"""Shared fixtures for the model tests: a fake Optuna trial."""

from __future__ import annotations

import math
import random
from typing import Any

import pytest


class FakeTrial:
    """Duck-typed stand-in for optuna.trial.Trial: draws at random, or always the low/high end."""

    def __init__(self, mode: str = "random", seed: int = 0) -> None:
        self.mode = mode
        self.rng = random.Random(seed)
        self.calls: list[tuple] = []

    def suggest_int(self, name: str, low: int, high: int, *, step: int = 1, log: bool = False) -> int:
        self.calls.append(("int", name, low, high, step, log))
        if self.mode != "random":
            return low if self.mode == "low" else high - (high - low) % step
        if log:
            return min(high, max(low, round(math.exp(self.rng.uniform(math.log(low), math.log(high))))))
        return low + step * self.rng.randint(0, (high - low) // step)

    def suggest_float(self, name: str, low: float, high: float, *, log: bool = False) -> float:
        self.calls.append(("float", name, low, high, log))
        if self.mode != "random":
            return low if self.mode == "low" else high
        if log:
            return math.exp(self.rng.uniform(math.log(low), math.log(high)))
        return self.rng.uniform(low, high)

    def suggest_categorical(self, name: str, choices: list) -> Any:
        self.calls.append(("categorical", name, tuple(choices)))
        if self.mode != "random":
            return choices[0] if self.mode == "low" else choices[-1]
        return self.rng.choice(choices)


@pytest.fixture
def fake_trial() -> type[FakeTrial]:
    """The FakeTrial class."""
    return FakeTrial
