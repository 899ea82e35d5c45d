"""From raw input channels to a bundle's feature columns, through the loaders' own derivation functions.

A bundle records the dataset definition it was trained on (loader, constants, views, feature sets)
and the prepare options. `input_plan` turns that record into an `InputPlan` (`surfclass.features.plan`):
the raw input streams (`Source`) the bundle reads, the raw channels each must provide, and the derived
channels (`Derivation`) computed from them, as the dataset's loader declares them
(`surfclass.datasets.base.Loader.input_plan`). `compute_features` reads the streams, aligns them onto
the clock stream and derives the features as prepare does.

Every derivation is row-wise, so a stream computes it one sample at a time and gets the same
numbers. Input times are seconds on one clock shared by a bundle's streams, in a column `time`.
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from surfclass import datasets
from surfclass.datasets.definition import parse_definition
from surfclass.errors import ConfigError
from surfclass.features.align import align
from surfclass.features.plan import TIME, Columns, Derivation, InputPlan, Source
from surfclass.features.rates import RATE_FACTOR, median_step, rate_matches, rate_text

__all__ = [
    "TIME",
    "Columns",
    "Derivation",
    "FeatureFrame",
    "InputPlan",
    "Source",
    "SourceData",
    "check_numeric",
    "check_source_rate",
    "compute_features",
    "in_canonical_names",
    "input_plan",
    "is_numeric",
    "read_source",
]


def input_plan(meta: dict[str, Any]) -> InputPlan:
    """The input plan of a bundle's metadata (bundle.json): streams, raw channels and derivations."""
    if "definition" not in meta:
        raise ConfigError(
            "this bundle records no dataset definition (trained by an older surfclass): it classifies feature "
            "windows only (predict_windows); train it again to predict from raw channels"
        )
    definition = parse_definition(meta["definition"], "bundle.json definition")
    features = tuple(meta["features"]["columns"])
    return datasets.input_plan(definition, meta["view"]["name"], features, meta.get("prepare_options") or {})


# --- reading input frames -------------------------------------------------------------------------------------


@lru_cache(maxsize=256)  # a stream asks for every sample, about the same few dtypes
def is_numeric(dtype: Any) -> bool:
    """Integer or float (NumPy or pandas extension dtype); not bool, complex, text or time."""
    types = pd.api.types
    return types.is_numeric_dtype(dtype) and not types.is_bool_dtype(dtype) and not types.is_complex_dtype(dtype)


def check_numeric(source: Source, dtypes: Mapping[str, Any], what: str = "input") -> None:
    """Refuse channels whose dtype is not integer or float (text, booleans, objects): the one type rule of
    batch input (a frame's columns) and streamed samples (a sample's values), as `<source> <what>: ...`."""
    numeric = {dtype: is_numeric(dtype) for dtype in set(dtypes.values())}
    wrong = [f"{c} ({dtype})" for c, dtype in dtypes.items() if not numeric[dtype]]
    if wrong:
        raise ConfigError(
            f"{source.name} {what}: column(s) {', '.join(wrong)} are not numeric; expected integer or float values "
            f"(parse text and booleans to numbers first)"
        )


def _as_frame(data: Any, columns: Sequence[str] | None, source: Source) -> pd.DataFrame:
    """A DataFrame view of a frame, a structured array or a 2-D array with `columns`."""
    if isinstance(data, pd.DataFrame):
        if columns is not None:
            raise ConfigError(f"{source.name}: columns= is for arrays; a DataFrame has its own column names")
        return data
    array = np.asarray(data)
    if array.dtype.names is not None:
        if columns is not None:
            raise ConfigError(f"{source.name}: columns= is for plain arrays; a structured array names its fields")
        return pd.DataFrame({name: array[name] for name in array.dtype.names})
    if columns is None:
        raise ConfigError(
            f"{source.name}: a plain array needs columns= naming its {array.shape[-1] if array.ndim else 0} columns "
            f"(e.g. {', '.join([TIME, *source.columns])})"
        )
    columns = list(columns)
    if array.ndim != 2 or array.shape[1] != len(columns):
        raise ConfigError(
            f"{source.name}: expected a 2-D array with {len(columns)} columns (one per name in columns=), "
            f"got shape {array.shape}"
        )
    return pd.DataFrame(array, columns=columns)


def in_canonical_names(frame: pd.DataFrame, source: Source) -> pd.DataFrame:
    """`frame` with the channels and time a spec stream's logs name their own way (`Source.renames`,
    `time_column`) added under their canonical names, in canonical units and seconds; canonical names
    already present are kept as they are."""
    present = {str(c) for c in frame.columns}
    added = {}
    for channel, column, scale in source.renames:
        if channel not in present and column in present:
            values = frame[column]
            added[channel] = values * scale if pd.api.types.is_numeric_dtype(values) and scale != 1.0 else values
    if TIME not in present and source.time_column in present:
        values = frame[source.time_column]
        numeric = pd.api.types.is_numeric_dtype(values) and not pd.api.types.is_bool_dtype(values)
        added[TIME] = values / source.ticks_per_second if numeric else values
    return frame.assign(**added) if added else frame


def _missing_message(
    source: Source, missing: list[str], present: list[str], required: list[str], derived: Sequence[str]
) -> str:
    unused = [p for p in present if p not in required]
    hints = []
    for name in missing:
        same = [p for p in unused if p.lower() == name.lower()]
        close = difflib.get_close_matches(name, unused, n=1, cutoff=0.75)
        if same:
            hints.append(f"{name!r} (found {same[0]!r}: names are case-sensitive)")
        elif close:
            hints.append(f"{name!r} (is {close[0]!r} misnamed?)")
        else:
            hints.append(repr(name))
    logs = {c: source.logged_as(c)[0] for c in source.columns}
    logged = [c if logs[c] == c else f"{c} ({logs[c]} in the logs)" for c in source.columns]
    if TIME in missing:
        logged.insert(0, f"{TIME} ({source.time_column} in the logs)" if source.time_column != TIME else TIME)
    expected = ", ".join(logged)
    text = f"{source.name} input lacks column(s) {', '.join(hints)}; the bundle reads the raw channels {expected}"
    if derived:
        text += f" (it computes {', '.join(derived)} from them)"
    return f"{text}; found {', '.join(present) or 'no columns'}"


@dataclass
class SourceData:
    """One stream's checked input: raw channels as float64 arrays, times (s) if given, and its row count."""

    columns: Columns
    time: NDArray | None
    length: int


def read_source(
    data: Any,
    source: Source,
    *,
    columns: Sequence[str] | None = None,
    need_time: bool,
    derived: Sequence[str] = (),
    check_rate: bool = True,
) -> SourceData:
    """Check one stream's input and return its raw channels and times.

    Rejects missing (or misnamed) columns, non-numeric dtypes, NaN or infinite values, times that do
    not increase and, with `check_rate`, times whose median step is not the stream's rate within a factor
    `RATE_FACTOR`; `derived` names the channels computed from these, for the messages.
    """
    frame = in_canonical_names(_as_frame(data, columns, source), source)
    present = [str(c) for c in frame.columns]
    required = [*source.columns, TIME] if need_time else list(source.columns)
    missing = [c for c in required if c not in present]
    if missing:
        raise ConfigError(_missing_message(source, missing, present, required, derived))
    has_time = TIME in present
    read = [*source.columns, TIME] if has_time else list(source.columns)
    check_numeric(source, {c: frame[c].dtype for c in read})
    out = {c: frame[c].to_numpy(np.float64, na_value=np.nan) for c in read}
    for name, values in out.items():
        bad = np.flatnonzero(~np.isfinite(values))
        if len(bad):
            row = int(bad[0])
            raise ConfigError(f"{source.name} input: column {name!r} holds {float(values[row])} at row {row}")
    time = out.pop(TIME) if has_time else None
    if time is not None:
        backwards = np.flatnonzero(np.diff(time) <= 0)
        if len(backwards):
            row = int(backwards[0]) + 1
            raise ConfigError(
                f"{source.name} input: time must increase; row {row} has {float(time[row])!r} after "
                f"{float(time[row - 1])!r}"
            )
        if check_rate:
            check_source_rate(source, median_step(time))
    return SourceData(out, time, len(frame))


def check_source_rate(source: Source, step: float | None) -> None:
    """A ConfigError unless a median time step (s) matches the stream's rate within a factor `RATE_FACTOR`."""
    if not rate_matches(step, source.rate):
        raise ConfigError(
            f"{source.name} input: {rate_text(step)}, but this bundle was trained on {source.rate:g} Hz "
            f"{source.name} data (more than {RATE_FACTOR:g} times off: times in another unit, or data of "
            "another rate?); pass --any-rate (check_rates=False) to predict anyway"
        )


@dataclass
class FeatureFrame:
    """A bundle's feature channels for the rows of its clock stream that have data from every stream."""

    #: (rows, features) float32, in the bundle's column order: what the model's windows are cut from
    values: NDArray
    #: index of each row in the clock stream's input
    rows: NDArray
    #: time of each row (s), or None when the single input stream had no time column
    time: NDArray | None


def _derived_outputs(plan: InputPlan, source: Source) -> list[str]:
    columns = set(source.columns)
    return [c for d in plan.derivations if set(d.inputs) & columns for c in d.outputs]


def compute_features(
    plan: InputPlan, inputs: Mapping[str, Any], columns: Mapping[str, Sequence[str]], check_rates: bool = True
) -> FeatureFrame:
    """The feature channels of raw input streams (by source name), aligned and derived as prepare does;
    `check_rates`: refuse a stream whose times do not match its rate (`read_source`).

    With several streams, the rows are those of the clock stream from the latest first sample of any
    stream to the earliest end of an aligned one (its last sample plus its `tail`).
    """
    unknown = sorted(set(inputs) - {s.name for s in plan.sources})
    absent = [s.name for s in plan.sources if s.name not in inputs]
    if unknown or absent:
        problem = f"unknown stream(s) {', '.join(unknown)}" if unknown else f"no input for {', '.join(absent)}"
        raise ConfigError(f"{problem}; this bundle reads {plan.describe()}")
    multi = len(plan.sources) > 1
    read = {
        s.name: read_source(
            inputs[s.name],
            s,
            columns=columns.get(s.name),
            need_time=multi,
            derived=_derived_outputs(plan, s),
            check_rate=check_rates,
        )
        for s in plan.sources
    }
    clock = read[plan.clock.name]
    table, time, rows = dict(clock.columns), clock.time, np.arange(clock.length)
    if multi:
        assert time is not None
        start = max(data.time[0] if data.length else np.inf for data in read.values())
        end = min(read[s.name].time[-1] + s.tail if read[s.name].length else -np.inf for s in plan.aligned)
        keep = (time >= start) & (time <= end)
        if clock.length and not keep.any():
            raise ConfigError(
                f"the input streams do not overlap in time; this bundle reads {plan.describe()}, with times in "
                f"seconds on one clock"
            )
        rows, time = rows[keep], time[keep]
        table = {c: v[keep] for c, v in table.items()}
        for source in plan.aligned:
            if source.columns:
                data = read[source.name]
                stacked = np.column_stack([data.columns[c] for c in source.columns])
                table.update(zip(source.columns, align(source.align, data.time, stacked, time).T, strict=True))
    for derivation in plan.derivations:
        if len(rows):
            table.update(derivation.compute({c: table[c] for c in derivation.inputs}))
        else:
            table.update({c: np.empty(0) for c in derivation.outputs})
    values = np.empty((len(rows), len(plan.features)), dtype=np.float32)
    for j, name in enumerate(plan.features):
        values[:, j] = table[name]
    return FeatureFrame(values=values, rows=rows, time=time)
