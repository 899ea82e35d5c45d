"""Streaming inference: raw samples in one at a time, a prediction every `hop` rows, in constant memory.

The stream keeps the last seq_len feature rows in a fixed ring buffer (each row written twice, at
i and i + seq_len, so the current window is always one contiguous slice) and re-runs the model on
that window every `hop` rows of the clock stream. This is exact for every model: a window's
prediction depends on its rows only, as in training. (Mamba2's step cache would carry state from
before the window and pad its convolution differently, so it is not used.)

Multi-rate bundles (BorealTC `imu` view): `push(t, sample, stream="motors")` keeps the latest
motor sample (and the channels derived from it); each `push(t, sample, stream="imu")` then makes a
row from the IMU sample and the motor sample held at that time: the zero-order hold of training.
Predictions equal batch prediction on the same data when samples are pushed in time order across
the streams (a motor sample at the same time as an IMU sample first); IMU samples before the first
motor sample make no row, as prepare leaves them out. Unlike prepare, which ends a run one motor
period after its last motor sample, a stream keeps holding the last motor sample.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from surfclass.errors import ConfigError
from surfclass.inference.features import Derivation, Source

#: dtype kinds of numeric sample arrays: signed and unsigned integers, floats
NUMERIC_KINDS = "iuf"

if TYPE_CHECKING:
    from surfclass.inference.predictor import BasePredictor


class Prediction(NamedTuple):
    """The class name and class probabilities of the window ending at the latest clock sample."""

    label: str
    probabilities: NDArray


def _apply(derivation: Derivation, values: dict[str, float]) -> None:
    """Add a derivation's outputs for one row to `values`."""
    outputs = derivation.compute({c: np.array([values[c]]) for c in derivation.inputs})
    values.update({c: float(v[0]) for c, v in outputs.items()})


@dataclass
class _Stage:
    """What one stream contributes to a feature row: the feature slots it fills and the derivations it runs."""

    derivations: list[Derivation]
    #: indices into the feature row, and the names of the features that go there
    slots: NDArray
    names: list[str]
    #: where each slot's value is in the raw sample, when the stage derives nothing it fills
    take: NDArray | None
    #: the latest sample's channels (raw and derived) and its slot values: aligned streams only
    held: dict[str, float] | None = None
    held_row: NDArray | None = None


class StreamingPredictor:
    """Push raw samples with `push`; see the module docstring for multi-rate bundles."""

    def __init__(self, predictor: BasePredictor, hop: int = 1) -> None:
        if not (isinstance(hop, int | np.integer) and hop >= 1):
            raise ConfigError(f"hop must be an integer >= 1, got {hop!r}")
        plan = predictor.inputs
        for source in plan.aligned:
            if source.align != "hold":
                raise ConfigError(
                    f"stream {source.name!r} is aligned by {source.align} interpolation, which reads later samples; "
                    f"streaming needs the causal zero-order hold (prepare the data with hold alignment and retrain)"
                )
        self.predictor = predictor
        self.plan = plan
        self.hop = int(hop)
        self._classes = np.asarray(predictor.classes)
        self._length = predictor.seq_len
        self._ring = np.zeros((2 * self._length, len(plan.features)), dtype=np.float32)
        # a derivation reading one aligned stream only runs when that stream is pushed; the others at each clock sample
        steps: dict[str, list[Derivation]] = {s.name: [] for s in plan.sources}
        for derivation in plan.derivations:
            owner = next((s for s in plan.aligned if set(derivation.inputs) <= set(s.columns)), plan.clock)
            steps[owner.name].append(derivation)
        self._stages: dict[str, _Stage] = {}
        claimed: set[str] = set()
        for source in reversed(plan.sources):  # the aligned streams claim their features; the clock the rest
            own = {*source.columns, *(c for d in steps[source.name] for c in d.outputs)}
            names = [c for c in plan.features if c not in claimed and (source is plan.clock or c in own)]
            claimed.update(names)
            derived = {c for d in steps[source.name] for c in d.outputs}
            take = None if derived & set(names) else np.array([source.columns.index(c) for c in names], dtype=np.intp)
            slots = np.array([plan.features.index(c) for c in names], dtype=np.intp)
            self._stages[source.name] = _Stage(steps[source.name], slots, names, take)
        self.reset()

    def reset(self) -> None:
        """Forget all samples (e.g. after a gap or when the clock jumps back)."""
        self._count = 0
        for stage in self._stages.values():
            stage.held = stage.held_row = None
        self._last_time = {s.name: -np.inf for s in self.plan.sources}

    @property
    def window(self) -> NDArray | None:
        """A copy of the current (seq_len, features) window of unscaled features; None until it is full."""
        if self._count < self._length:
            return None
        end = (self._count - 1) % self._length + 1
        return self._ring[end : end + self._length].copy()

    def _values(self, source: Source, sample: Any) -> NDArray:
        """The raw channels of one sample (a mapping by column name, or values in `source.columns` order)."""
        if isinstance(sample, np.ndarray):
            if sample.dtype.kind not in NUMERIC_KINDS:
                raise ConfigError(f"{source.name} sample: expected numbers, got dtype {sample.dtype}")
        elif isinstance(sample, Mapping | pd.Series):
            missing = [c for c in source.columns if c not in sample]
            if missing:
                raise ConfigError(
                    f"{source.name} sample lacks {', '.join(missing)}; expected the raw channels "
                    f"{', '.join(source.columns)}"
                )
            sample = [sample[c] for c in source.columns]
        try:
            values = np.asarray(sample, dtype=np.float64)
        except (TypeError, ValueError):
            raise ConfigError(
                f"{source.name} sample: expected numbers for {', '.join(source.columns)}, got {sample!r}"
            ) from None
        if values.shape != (len(source.columns),):
            raise ConfigError(
                f"{source.name} sample: expected {len(source.columns)} values in the order "
                f"{', '.join(source.columns)}; got shape {values.shape}"
            )
        if not np.isfinite(values).all():
            bad = [f"{c}={v!r}" for c, v in zip(source.columns, values.tolist(), strict=True) if not math.isfinite(v)]
            raise ConfigError(f"{source.name} sample: {', '.join(bad)} is not finite")
        return values

    def push(self, t: float, sample: Any, stream: str | None = None) -> Prediction | None:
        """Add one sample of `stream` (the only stream when omitted) taken at time `t` (s).

        Returns a Prediction when a clock sample completes a window on the hop, else None.
        """
        if stream is None:
            if len(self.plan.sources) > 1:
                raise ConfigError(f"this bundle reads {self.plan.describe()}: pass stream=")
            source = self.plan.clock
        else:
            source = self.plan.source(stream)
        t = float(t)
        if not t > self._last_time[source.name]:
            raise ConfigError(
                f"{source.name} time must increase: {t!r} after {self._last_time[source.name]!r} (reset() to restart)"
            )
        values = self._values(source, sample)
        self._last_time[source.name] = t
        stage = self._stages[source.name]
        if source is not self.plan.clock:
            stage.held = dict(zip(source.columns, values.tolist(), strict=True))
            for derivation in stage.derivations:
                _apply(derivation, stage.held)
            stage.held_row = np.array([stage.held[c] for c in stage.names])
            return None
        held = [s for s in self._stages.values() if s is not stage]
        if any(s.held is None for s in held):
            return None  # no row before every aligned stream has a sample, as in prepare
        position = self._count % self._length
        row = self._ring[position]
        if stage.take is not None:
            row[stage.slots] = values[stage.take]
        else:
            channels = dict(zip(source.columns, values.tolist(), strict=True))
            for other in held:
                channels.update(other.held)
            for derivation in stage.derivations:
                _apply(derivation, channels)
            row[stage.slots] = [channels[c] for c in stage.names]
        for other in held:
            row[other.slots] = other.held_row
        self._ring[position + self._length] = row
        self._count += 1
        if self._count < self._length or (self._count - self._length) % self.hop:
            return None
        window = self._ring[position + 1 : position + 1 + self._length]
        probabilities = self.predictor._probabilities(window[None])[0]
        return Prediction(str(self._classes[probabilities.argmax()]), probabilities)
