"""Input plans: the raw input streams (`Source`) a bundle reads and the row-wise derivations (`Derivation`)
that turn their channels into its feature columns (`InputPlan`).

Each dataset's loader declares its plan (`surfclass.datasets.base.Loader.input_plan`); inference reads the
streams and computes the features as the plan says. Input times are seconds on one clock shared by a
plan's streams, in a column `time`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from numpy.typing import NDArray

from surfclass.errors import ConfigError

TIME = "time"

Columns = dict[str, NDArray]


@dataclass(frozen=True)
class Source:
    """One raw input stream of a bundle: its name, nominal rate (Hz) and the raw channels it must give."""

    name: str
    rate: float
    columns: tuple[str, ...]
    #: how its samples are put onto the clock stream's times: None for the clock itself, else hold|linear|spline
    align: str | None = None
    #: how long after its last sample (s) it still covers clock rows, as prepare keeps them
    tail: float = 0.0
    #: the robot's own names (a spec's streams): its time column and that column's ticks per second, and per
    #: raw channel (canonical name, the column in the robot's logs, the factor to canonical units)
    time_column: str = TIME
    ticks_per_second: float = 1.0
    renames: tuple[tuple[str, str, float], ...] = ()

    def logged_as(self, channel: str) -> tuple[str, float]:
        """The column that holds raw channel `channel` in the robot's logs and its factor to canonical units."""
        return next(((column, scale) for name, column, scale in self.renames if name == channel), (channel, 1.0))


@dataclass(frozen=True)
class Derivation:
    """A row-wise computation of derived channels (`outputs`) from other channels (`inputs`)."""

    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    compute: Callable[[Columns], Columns]


@dataclass(frozen=True)
class InputPlan:
    """How a bundle's feature columns are computed from raw input streams."""

    loader: str
    #: the clock stream first (one window row per sample), then the streams aligned onto it
    sources: tuple[Source, ...]
    derivations: tuple[Derivation, ...]
    features: tuple[str, ...]

    @property
    def clock(self) -> Source:
        return self.sources[0]

    @property
    def aligned(self) -> tuple[Source, ...]:
        return self.sources[1:]

    def source(self, name: str) -> Source:
        """The source called `name`; a ConfigError lists the known ones."""
        for source in self.sources:
            if source.name == name:
                return source
        raise ConfigError(f"this bundle reads no stream {name!r}; its streams: {self.describe()}")

    def describe(self) -> str:
        """The streams as text, e.g. `imu (100 Hz: wx, wy, …) and motors (6.5 Hz: curL, …)`."""
        parts = [f"{s.name} ({s.rate:g} Hz: {', '.join(s.columns) or 'time only'})" for s in self.sources]
        return " and ".join(parts)


def needed(features: Sequence[str], derivations: Sequence[Derivation]) -> tuple[list[Derivation], set[str]]:
    """The derivations the features need (in order) and the raw channels they and the features read."""
    wanted = set(features)
    kept: list[Derivation] = []
    for derivation in reversed(derivations):
        if wanted & set(derivation.outputs):
            kept.insert(0, derivation)
            wanted |= set(derivation.inputs)
    produced = {c for d in kept for c in d.outputs}
    return kept, wanted - produced


def ordered(known: Sequence[str], wanted: set[str]) -> tuple[str, ...]:
    """The channels of `known` that are in `wanted`, in the order of `known`."""
    return tuple(c for c in known if c in wanted)


def check_known(features: Sequence[str], known: set[str], dataset: str) -> None:
    """A ConfigError naming the features that are neither a raw nor a derived channel of `dataset`."""
    unknown = [c for c in features if c not in known]
    if unknown:
        raise ConfigError(f"{dataset}: no known raw or derived channel {', '.join(unknown)}")
