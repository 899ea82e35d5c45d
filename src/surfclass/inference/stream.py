"""Streaming inference: raw samples in one at a time, a prediction every `hop` rows, in constant memory.

The stream keeps the last seq_len feature rows in a fixed ring buffer (each row written twice, at
i and i + seq_len, so the current window is always one contiguous slice) and re-runs the model on
that window every `hop` rows of the clock stream. This is exact for every model: a window's
prediction depends on its rows only, as in training. (Mamba2's step cache would carry state from
before the window and pad its convolution differently, so it is not used.)

Multi-rate bundles (BorealTC `imu` view): `push(t, sample, stream="motors")` queues a motor sample;
each IMU sample (`stream="imu"`, the clock stream) makes a row from the IMU sample and the latest
motor sample at or before its time (the channels derived from it too): the zero-order hold of
training. Each stream's times must increase; across streams, the samples are put in time order
(at equal times an aligned stream's sample comes first) as in ROS message_filters' ordered
buffering: a motor sample pushed ahead of the IMU waits in its queue until the IMU reaches it, and
with `delay` > 0 an IMU sample waits until every aligned stream has reached its time, or until
the IMU itself is `delay` seconds further. So predictions equal batch prediction on the same data:

- with `delay=0` (the default), for pushes in time order, or with the aligned streams ahead (all
  motor samples, then all IMU samples): each IMU sample is classified as it is pushed;
- with `delay=math.inf`, for any interleaving of the streams (all IMU samples first too): an IMU
  sample is classified once every aligned stream has passed it, and `flush()` classifies the ones
  still waiting at the end. `feed` returns every prediction a push released, with its time.

An aligned sample that arrives after an IMU sample of its time or later was classified would have
changed that row: it is refused (a ConfigError), so a stream never silently differs from the batch.
IMU samples before the first motor sample make no row, as prepare leaves them out. Unlike prepare,
which ends a run one motor period after its last motor sample, a stream keeps holding the last one.
Sample values and times go through the type rule of batch input (`features.check_numeric`): numbers,
not text or booleans, and finite. Once a stream has `RATE_STEPS` time steps, their median must match the
stream's trained rate within a factor 2, as in batch input (`predictor.check_rates = False` turns it off).

With `smoothing`, each prediction carries the filtered probabilities (`surfclass.inference.smoothing`), equal
to `predict_table(..., smoothing=...)` on the same samples; with `reject`, its label is `unknown` when its score
(the top probability, or the Mahalanobis score of a bundle that rejects with it) is below the predictor's
`threshold`.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from surfclass.errors import ConfigError
from surfclass.inference.features import TIME, Derivation, Source, check_numeric, check_source_rate
from surfclass.inference.smoothing import make_smoother

if TYPE_CHECKING:
    from surfclass.inference.predictor import BasePredictor


#: the number of a stream's latest time steps whose median is checked against its rate (`check_rates`)
RATE_STEPS = 16


class Prediction(NamedTuple):
    """The class name (`unknown` when rejected), class probabilities and score (the top probability, or the
    window's Mahalanobis score for a bundle that rejects with it) of the window ending at one clock sample (`feed`
    gives its time); the probabilities smoothed when the stream smooths."""

    label: str
    probabilities: NDArray
    score: float = math.nan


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
    """Push raw samples with `push` (or `feed`); see the module docstring for multi-rate bundles and `delay`."""

    def __init__(
        self,
        predictor: BasePredictor,
        hop: int = 1,
        delay: float = 0.0,
        reject: bool = False,
        smoothing: str | None = None,
    ) -> None:
        if not (isinstance(hop, int | np.integer) and hop >= 1):
            raise ConfigError(f"hop must be an integer >= 1, got {hop!r}")
        if isinstance(delay, bool) or not (isinstance(delay, int | float | np.integer | np.floating) and delay >= 0):
            raise ConfigError(f"delay must be a number of seconds >= 0 (math.inf: wait for all streams), got {delay!r}")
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
        self.delay = float(delay)
        self.reject = reject
        if reject:
            predictor.rejection_threshold()  # refused now when there is none
        self.smoother = make_smoother(smoothing, self.hop / predictor.rate, len(predictor.classes))
        self._length = predictor.seq_len
        self._ring = np.zeros((2 * self._length, len(plan.features)), dtype=np.float32)
        # a derivation reading one aligned stream only runs when that stream is held; the others at each clock sample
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
        """Forget all samples, queued ones too, and the smoothed estimate (e.g. after a gap or when the clock jumps
        back)."""
        self._count = 0
        if self.smoother is not None:
            self.smoother.reset()
        for stage in self._stages.values():
            stage.held = stage.held_row = None
        self._last_time = {s.name: -np.inf for s in self.plan.sources}
        #: per stream, the latest time steps (s), whose median must match the stream's rate (`check_rates`)
        self._steps: dict[str, deque[float]] = {s.name: deque(maxlen=RATE_STEPS) for s in self.plan.sources}
        #: per stream, the samples (time, values) not made into rows yet (clock) or not held yet (aligned)
        self._queues: dict[str, deque[tuple[float, NDArray]]] = {s.name: deque() for s in self.plan.sources}
        #: the time of the latest clock sample made into a row (or left out before the aligned streams began)
        self._classified = -np.inf

    @property
    def window(self) -> NDArray | None:
        """A copy of the current (seq_len, features) window of unscaled features; None until it is full."""
        if self._count < self._length:
            return None
        end = (self._count - 1) % self._length + 1
        return self._ring[end : end + self._length].copy()

    def _source(self, stream: str | None) -> Source:
        if stream is not None:
            return self.plan.source(stream)
        if len(self.plan.sources) > 1:
            raise ConfigError(f"this bundle reads {self.plan.describe()}: pass stream=")
        return self.plan.clock

    def _time(self, source: Source, t: Any) -> float:
        """A sample's time (s), checked: a finite number after the stream's previous one and, for an aligned
        stream, after the latest clock sample classified (which it would have changed)."""
        check_numeric(source, {TIME: np.asarray(t).dtype}, "sample")
        try:
            value = float(t)
        except (TypeError, ValueError):
            raise ConfigError(f"{source.name} sample: time must be one number of seconds, got {t!r}") from None
        if not math.isfinite(value):
            raise ConfigError(f"{source.name} time {value!r} is not finite; expected seconds on the streams' clock")
        if not value > self._last_time[source.name]:
            raise ConfigError(
                f"{source.name} time must increase: {value!r} after {self._last_time[source.name]!r} "
                f"(reset() to restart)"
            )
        if source is not self.plan.clock and value <= self._classified:
            clock = self.plan.clock.name
            raise ConfigError(
                f"{source.name} sample at t={value!r} is late: the {clock} sample at t={self._classified!r} was "
                f"classified before it arrived; push the streams in time order, or let {clock} samples wait for the "
                f"other streams with stream(delay=SECONDS) (math.inf: any order, then flush())"
            )
        steps = self._steps[source.name]
        if self.predictor.check_rates and len(steps) + 1 >= RATE_STEPS and math.isfinite(self._last_time[source.name]):
            check_source_rate(source, float(np.median([*steps, value - self._last_time[source.name]])))
        return value

    def _values(self, source: Source, sample: Any) -> NDArray:
        """The raw channels of one sample (a mapping by column name, or values in `source.columns` order)."""
        scales = None
        if isinstance(sample, Mapping | pd.Series):  # canonical names, or the robot's own (a spec's renames)
            logged = {c: (c, 1.0) if c in sample else source.logged_as(c) for c in source.columns}
            missing = [c for c, (column, _) in logged.items() if column not in sample]
            if missing:
                raise ConfigError(
                    f"{source.name} sample lacks {', '.join(missing)}; expected the raw channels "
                    f"{', '.join(source.columns)}"
                )
            if any(scale != 1.0 for _, scale in logged.values()):  # a spec's unit conversions; none for built-ins
                scales = np.array([scale for _, scale in logged.values()])
            sample = [sample[column] for column, _ in logged.values()]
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
        if isinstance(sample, np.ndarray):
            dtypes = dict.fromkeys(source.columns, sample.dtype)
        else:
            dtypes = {c: np.asarray(v).dtype for c, v in zip(source.columns, sample, strict=True)}
        check_numeric(source, dtypes, "sample")
        if not np.isfinite(values).all():
            bad = [f"{c}={v!r}" for c, v in zip(source.columns, values.tolist(), strict=True) if not math.isfinite(v)]
            raise ConfigError(f"{source.name} sample: {', '.join(bad)} is not finite")
        return values * scales if scales is not None else values

    def feed(self, t: float, sample: Any, stream: str | None = None) -> list[tuple[float, Prediction]]:
        """Add one sample of `stream` (the only stream when omitted) taken at time `t` (s).

        Returns (time, Prediction) for every clock sample this push released that completes a window on
        the hop (several when clock samples waited for another stream, see `delay`). A refused sample
        (a ConfigError) leaves the stream as it was.
        """
        source = self._source(stream)
        t = self._time(source, t)
        values = self._values(source, sample)
        if math.isfinite(self._last_time[source.name]):
            self._steps[source.name].append(t - self._last_time[source.name])
        self._last_time[source.name] = t
        self._queues[source.name].append((t, values))
        return self._release()

    def push(self, t: float, sample: Any, stream: str | None = None) -> Prediction | None:
        """`feed`, returning the latest prediction it released, or None."""
        released = self.feed(t, sample, stream)
        return released[-1][1] if released else None

    def flush(self) -> list[tuple[float, Prediction]]:
        """Classify the clock samples still waiting for another stream, holding its latest samples (at the end)."""
        return self._release(wait=False)

    def _release(self, wait: bool = True) -> list[tuple[float, Prediction]]:
        """Make rows of the queued clock samples, in order, while each may go (see the module docstring)."""
        queue = self._queues[self.plan.clock.name]
        waited = self._last_time[self.plan.clock.name] - self.delay
        released = []
        while queue:
            t = queue[0][0]
            if wait and t > waited and any(self._last_time[s.name] < t for s in self.plan.aligned):
                break
            prediction = self._row(*queue.popleft())
            if prediction is not None:
                released.append((t, prediction))
        return released

    def _hold(self, source: Source, values: NDArray) -> None:
        """Make an aligned stream's sample the one its features hold from now on."""
        stage = self._stages[source.name]
        stage.held = dict(zip(source.columns, values.tolist(), strict=True))
        for derivation in stage.derivations:
            _apply(derivation, stage.held)
        stage.held_row = np.array([stage.held[c] for c in stage.names])

    def _row(self, t: float, values: NDArray) -> Prediction | None:
        """Add the feature row of the clock sample at `t`, holding each aligned stream's latest sample at or before
        `t`; the prediction when the row completes a window on the hop."""
        self._classified = t
        for source in self.plan.aligned:
            queue, latest = self._queues[source.name], None
            while queue and queue[0][0] <= t:
                latest = queue.popleft()[1]
            if latest is not None:
                self._hold(source, latest)
        source = self.plan.clock
        stage = self._stages[source.name]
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
        probabilities, scores = self.predictor._scored(window[None])
        if self.smoother is not None:
            probabilities = self.smoother.update(probabilities[0])[None]
        probabilities, scores = self.predictor.rejected_on(probabilities, scores)
        label = self.predictor.labels(probabilities, self.reject, scores=scores)[0]
        return Prediction(str(label), probabilities[0], float(scores[0]))
