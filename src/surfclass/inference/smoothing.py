"""Smoothed estimates over consecutive windows: what a robot that trusts its last second or two sees.

Two filters over the class probabilities of successive windows, `step` seconds apart:

- `ema:TAU`: an exponential moving average with time constant TAU seconds (default 1 s);
- `hmm:RATE`: the forward filter of a hidden Markov model whose surface switches at RATE per second
  (default 0.2), each window's probabilities taken as the likelihood of its surface (flat prior). It
  holds on to the current surface until the evidence for another one outweighs the switching cost.

Both use past windows only (causal), so a stream and a batch give the same smoothed estimates.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from surfclass.errors import ConfigError

DEFAULTS = {"ema": 1.0, "hmm": 0.2}


class Smoother(Protocol):
    def update(self, probabilities: NDArray) -> NDArray: ...

    def reset(self) -> None: ...


class ExponentialSmoother:
    """p̄ ← α p + (1 − α) p̄ with α = 1 − exp(−step / time_constant)."""

    def __init__(self, time_constant: float, step: float) -> None:
        self.alpha = 1.0 - math.exp(-step / time_constant)
        self.reset()

    def reset(self) -> None:
        self.state: NDArray | None = None

    def update(self, probabilities: NDArray) -> NDArray:
        p = np.asarray(probabilities, dtype=np.float64)
        self.state = p.copy() if self.state is None else self.alpha * p + (1.0 - self.alpha) * self.state
        return self.state.astype(np.float32)


class HMMFilter:
    """Posterior ∝ (previous posterior · transition) ⊙ probabilities. The surface is a continuous-time Markov
    chain that leaves for each other surface at rate / (classes − 1) per second, so over one step it stays with
    probability 1/C + (1 − 1/C)·exp(−rate·step·C/(C − 1)) (C classes; uniform over the surfaces for a long step)."""

    def __init__(self, switch_rate: float, step: float, classes: int) -> None:
        stay = 1.0 / classes + (1.0 - 1.0 / classes) * math.exp(-switch_rate * step * classes / (classes - 1))
        self.transition = np.full((classes, classes), (1.0 - stay) / (classes - 1))
        np.fill_diagonal(self.transition, stay)
        self.reset()

    def reset(self) -> None:
        self.state: NDArray | None = None

    def update(self, probabilities: NDArray) -> NDArray:
        p = np.asarray(probabilities, dtype=np.float64)
        prior = np.full(len(p), 1.0 / len(p)) if self.state is None else self.state @ self.transition
        posterior = prior * np.maximum(p, 1e-12)
        self.state = posterior / posterior.sum()
        return self.state.astype(np.float32)


def make_smoother(spec: str | None, step: float, classes: int) -> Smoother | None:
    """The filter `spec` names (`ema`, `ema:TAU`, `hmm`, `hmm:RATE`; None: no smoothing) for windows `step` s apart."""
    if spec is None:
        return None
    name, _, value = str(spec).partition(":")
    if name not in DEFAULTS:
        raise ConfigError(f"unknown smoothing {spec!r}: use ema[:SECONDS] or hmm[:SWITCHES_PER_SECOND]")
    try:
        parameter = float(value) if value else DEFAULTS[name]
    except ValueError:
        parameter = math.nan
    if not (math.isfinite(parameter) and parameter > 0):
        raise ConfigError(f"smoothing {spec!r}: the value after ':' must be a positive number")
    return ExponentialSmoother(parameter, step) if name == "ema" else HMMFilter(parameter, step, classes)


def smooth_sequence(probabilities: NDArray, smoother: Smoother) -> NDArray:
    """The smoothed probabilities of consecutive windows (rows in time order), from a fresh filter state."""
    smoother.reset()
    return np.stack([smoother.update(p) for p in probabilities]) if len(probabilities) else probabilities
