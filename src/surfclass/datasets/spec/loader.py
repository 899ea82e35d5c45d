"""The loader of robot specs (`surfclass.datasets.spec.schema`): runs, labels, rates, views and derived features.

A run is one match of the first stream's file pattern; its name is the pattern's `*` values joined by
`/` (e.g. `carpet/2024-05-01_1` for `*/*/motors.csv`). Times are converted to seconds and shifted so
that each run starts at 0 at the earliest first sample of its streams; the streams of a run must
therefore share one clock.

A view keeps the times covered by all its streams: from the latest first sample to the earliest last
sample (for `hold`, up to one sampling period after it, as every row there still has a sample at or
before it). `hold` takes the last sample at or before each row (causal); `linear` and `spline`
interpolate (not causal). Derived features are computed per row on the view's aligned columns.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from surfclass.datasets.base import RunSource, check_rate, check_table, read_csv, require_regular_file
from surfclass.datasets.definition import DEFAULT_WINDOW_SECONDS, DatasetDefinition, ViewSpec
from surfclass.datasets.spec.schema import (
    MAX_UNIFORM_ROWS,
    TICKS_PER_SECOND,
    UNIFORM,
    Derived,
    RobotSpec,
    Stream,
    ViewPlan,
    load_spec,
)
from surfclass.errors import ConfigError, DataError, shown
from surfclass.features.align import align, uniform_grid
from surfclass.features.energy import electrical_power, ke1, mechanical_power, motor_voltage, side_mean, yaw_rate
from surfclass.features.plan import Derivation, InputPlan, Source, check_known, needed, ordered
from surfclass.paths import resolve_source

LOADER = "spec"


@dataclass
class StreamData:
    """One stream of one run: timestamps, canonical columns and its rate."""

    file: Path
    #: timestamps: int64 nanoseconds for integer stamps (exact, so ties between streams stay ties),
    #: else float seconds as read
    stamps: NDArray
    values: dict[str, NDArray]
    rate: float
    #: seconds from the run's earliest sample over all streams (set by `load_run`)
    time: NDArray | None = None

    @property
    def first_ns(self) -> int:
        first = self.stamps[0]
        return int(first) if self.stamps.dtype == np.int64 else round(float(first) * 1e9)

    def seconds_from(self, origin_ns: int) -> NDArray:
        if self.stamps.dtype == np.int64:
            return (self.stamps - origin_ns) / 1e9
        return self.stamps - origin_ns / 1e9


def open_spec(path: str | Path, source: str | Path | None = None) -> tuple[DatasetDefinition, SpecLoader, Path]:
    """Check a spec, find its runs and return its definition, loader and source folder, ready for `prepare`.

    The source folder is `source`, else the spec's `source:` (relative to the spec file), else
    `$SURFCLASS_DATA/<name>`. Classes default to the labels found (sorted); an undeclared stream rate is
    inferred from the median time step of the first run that has the stream.
    """
    spec = load_spec(path)
    default = spec.path.parent / spec.source if spec.source is not None else None
    source_dir = resolve_source(spec.name, source if source is not None else default)
    loader = SpecLoader(spec)
    runs = loader.scan(source_dir)
    view_streams = dict.fromkeys(s for v in spec.views.values() for s in v.streams)
    rates = {name: stream_rate(spec.streams[name], runs, source_dir) for name in spec.streams if name in view_streams}
    definition = DatasetDefinition(
        name=spec.name,
        title=spec.title,
        folder=spec.name,
        loader=LOADER,
        licence=spec.licence,
        home=spec.home,
        classes=spec.classes if spec.classes is not None else tuple(sorted({r.label for r in runs})),
        excluded_classes=spec.exclude,
        views={
            v.name: ViewSpec(v.name, v.rate if v.clock == UNIFORM else rates[v.clock]["rate"], v.description)
            for v in spec.views.values()
        },
        feature_sets=spec.feature_sets,
        constants=spec.constants,
        window_seconds={
            v.name: v.window_seconds for v in spec.views.values() if v.window_seconds != DEFAULT_WINDOW_SECONDS
        },
        loader_options={**spec.record(), "rates": rates},
    )
    return definition, loader, source_dir


def stamps(raw_time: NDArray, per_second: int) -> NDArray:
    """Integer stamps (ms, us or ns counts, Unix time included) as exact int64 nanoseconds; fractional
    ones as float seconds."""
    if np.all(raw_time == np.round(raw_time)):
        return np.round(raw_time).astype(np.int64) * (1_000_000_000 // per_second)
    return raw_time / per_second


def stream_rate(stream: Stream, runs: list[RunSource], source: Path) -> dict[str, Any]:
    """The stream's rate (Hz) and where it comes from: declared, or inferred from its first file's median step."""
    if stream.rate is not None:
        return {"rate": stream.rate, "from": f"declared at streams.{stream.name}.rate"}
    run = next((r for r in runs if stream.name in r.files), None)
    if run is None:
        raise DataError(f"no run has a {stream.name} file to infer its rate from", file=source)
    path = run.files[stream.name]
    table = check_table(
        read_csv(path, run.name, sep=stream.sep), file=path, run=run.name, columns=[], time_column=stream.time
    )
    step = median_step(table[stream.time].to_numpy() / TICKS_PER_SECOND[stream.time_unit], stream, path, run.name)
    rate = float(f"{1.0 / step:.4g}")  # 4 significant digits: a nominal rate, not the jitter of one file
    return {"rate": rate, "from": f"inferred from {path.relative_to(source).as_posix()}"}


def median_step(time: NDArray, stream: Stream, path: Path, run: str) -> float:
    """Median time step (s) of a stream in one run."""
    if len(time) < 2:
        raise DataError("has a single row; a sampling rate needs at least 2", file=path, run=run, column=stream.time)
    return float(np.median(np.diff(time)))


def match_files(source: Path, stream: Stream) -> dict[tuple[str, ...], Path]:
    """Files matching a stream's pattern by their `*` values, sorted; hidden files and folders are skipped,
    anything else that is not a regular file is a DataError."""
    regex = stream.regex
    found = {}
    for path in sorted(source.glob(stream.file)):
        relative = path.relative_to(source)
        if any(part.startswith(".") for part in relative.parts):
            continue
        match = regex.fullmatch(relative.as_posix())
        if match:
            require_regular_file(path)
            found[match.groups()] = path
    return found


class SpecLoader:
    """Loader (see `surfclass.datasets.base.Loader`) for the runs described by one robot spec."""

    def __init__(self, spec: RobotSpec) -> None:
        self.spec = spec
        self._runs: dict[Path, list[RunSource]] = {}

    def index_files(self, definition: DatasetDefinition, source: Path) -> list[Path]:
        """The labels file of a mapping label."""
        return [source / self.spec.label.file] if self.spec.label.kind == "mapping" else []

    def discover(self, definition: DatasetDefinition, source: Path) -> list[RunSource]:
        """The runs (see `scan`), checked against the definition's classes."""
        runs = self.scan(source)
        primary = self.spec.primary.name
        for run in runs:
            if run.label not in definition.classes:
                raise DataError(
                    f"label {run.label!r} is not one of the classes {', '.join(definition.classes)} "
                    "(add it to classes or exclude)",
                    file=run.files[primary],
                    run=run.name,
                )
        found = {r.label for r in runs}
        for label in definition.classes:
            if label not in found:
                raise DataError(f"no runs for class {label!r}", file=source)
        return runs

    def scan(self, source: Path) -> list[RunSource]:
        """Every run not excluded, with its label and files; read once per source folder."""
        if source not in self._runs:
            self._runs[source] = self._scan(source)
        return self._runs[source]

    def _scan(self, source: Path) -> list[RunSource]:
        spec = self.spec
        primary = spec.primary
        matches = match_files(source, primary)
        if not matches:
            raise DataError(f"no file matches streams.{primary.name}.file {primary.file!r}", file=source)
        for stream in list(spec.streams.values())[1:]:
            for key, path in match_files(source, stream).items():
                if key not in matches:
                    raise DataError(f"has no matching {primary.name} file {primary.path_for(key)}", file=path)
        mapping = self._mapping(source) if spec.label.kind == "mapping" else None
        runs = []
        labels = set()
        for key in matches:
            name = "/".join(key)
            paths = {stream.name: source / stream.path_for(key) for stream in spec.streams.values()}
            label = self._label(source, key, paths, mapping)
            labels.add(label)
            if label in spec.exclude:
                continue
            run = RunSource(name=name, label=label, files={})
            for stream in spec.streams.values():
                path = paths[stream.name]
                if path.exists() or path.is_symlink():
                    require_regular_file(path, name)
                    run.files[stream.name] = path
                elif stream.optional:
                    run.missing[stream.name] = path
                else:
                    raise DataError(
                        f"file is missing (streams.{stream.name}.file {stream.file!r})", file=path, run=name
                    )
            runs.append(run)
        if mapping is not None:
            unknown = sorted(mapping.keys() - {"/".join(key) for key in matches})
            if unknown:
                raise DataError(
                    f"lists run(s) that do not exist: {', '.join(unknown)}; runs are named by the * values "
                    f"of streams.{primary.name}.file, e.g. {'/'.join(next(iter(matches)))!r}",
                    file=source / spec.label.file,
                    column=spec.label.run_column,
                )
        unmatched = [label for label in spec.exclude if label not in labels]
        if unmatched:  # a misspelt or wrongly cased label would otherwise leave its runs in, silently
            raise DataError(
                f"exclude lists {', '.join(map(repr, unmatched))}, which no run has; the labels found are"
                f" {', '.join(sorted(labels))} (labels are case-sensitive)",
                file=spec.path,
            )
        if not runs:
            raise DataError("every run is excluded", file=source)
        return runs

    def _label(self, source: Path, key: tuple[str, ...], paths: dict[str, Path], mapping: dict[str, str] | None) -> str:
        label, primary, run = self.spec.label, self.spec.primary, "/".join(key)
        if mapping is not None:
            if run not in mapping:
                raise DataError(f"run {run!r} is not listed", file=source / label.file, column=label.run_column)
            return mapping[run]
        if label.kind == "column":
            return self._column_label(run, paths[label.stream])
        return Path(primary.path_for(key)).parts[label.level]  # a folder of the pattern (checked by load_spec)

    def _column_label(self, run: str, path: Path) -> str:
        """The one value of the label column in a run's file."""
        label = self.spec.label
        sep = self.spec.streams[label.stream].sep
        require_regular_file(path, run, missing="file is missing (it holds the label column)")
        header = read_csv(path, run, sep=sep, nrows=0).columns
        if label.column not in header:
            raise DataError(
                f"missing label column; found {', '.join(map(str, header))}", file=path, run=run, column=label.column
            )
        values = read_csv(path, run, sep=sep, usecols=[label.column], dtype=str, keep_default_na=False)[label.column]
        values = values.str.strip().to_numpy()
        if len(values) == 0:
            raise DataError("run has no rows", file=path, run=run)
        empty = np.flatnonzero(values == "")
        if len(empty):
            raise DataError("empty label cell", file=path, run=run, column=label.column, row=int(empty[0]))
        other = np.flatnonzero(values != values[0])
        if len(other):
            row = int(other[0])
            raise DataError(
                f"label column must hold one value per run; row 0 has {shown(values[0])}, "
                f"row {row} has {shown(values[row])}",
                file=path,
                run=run,
                column=label.column,
                row=row,
            )
        return str(values[0])

    def _mapping(self, source: Path) -> dict[str, str]:
        """Run name → label from the labels file."""
        label = self.spec.label
        path = source / label.file
        require_regular_file(path, missing="labels file is missing (label.file)")
        frame = read_csv(path, None, dtype=str, keep_default_na=False)
        for column in (label.run_column, label.label_column):
            if column not in frame.columns:
                raise DataError(f"missing column; found {', '.join(map(str, frame.columns))}", file=path, column=column)
        mapping: dict[str, str] = {}
        for row, (run, value) in enumerate(zip(frame[label.run_column], frame[label.label_column], strict=True)):
            run, value = run.strip(), value.strip()
            if not run or not value:
                column = label.run_column if not run else label.label_column
                raise DataError("empty cell", file=path, column=column, row=row)
            if run in mapping:
                raise DataError(f"run {run!r} is listed twice", file=path, column=label.run_column, row=row)
            mapping[run] = value
        return mapping

    def load_run(
        self, definition: DatasetDefinition, run: RunSource, options: dict[str, Any]
    ) -> dict[str, pd.DataFrame]:
        """Tables of the views whose streams this run has; streams are read once and shared by the views."""
        rates = definition.loader_options["rates"]
        data = {name: self._read(self.spec.streams[name], run, rates[name]) for name in rates if name in run.files}
        origin = min((stream.first_ns for stream in data.values()), default=0)
        for stream in data.values():
            stream.time = stream.seconds_from(origin)
        return {
            view.name: self._view(view, data, run, definition)
            for view in self.spec.views.values()
            if all(name in data for name in view.streams)
        }

    def _read(self, stream: Stream, run: RunSource, rate: dict[str, Any]) -> StreamData:
        """A stream's file, checked, in seconds and canonical units; its median step must match its rate.

        Integer timestamps are kept as int64 nanoseconds, so that large absolute ones (e.g. Unix time in
        ms) keep their steps and samples of two streams at the same instant stay at exactly the same time
        (hold takes a sample at its own time).
        """
        path = run.files[stream.name]
        sources = list(dict.fromkeys(c.source for c in stream.columns.values()))
        table = check_table(
            read_csv(path, run.name, sep=stream.sep), file=path, run=run.name, columns=sources, time_column=stream.time
        )
        raw_time = table[stream.time].to_numpy()
        per_second = TICKS_PER_SECOND[stream.time_unit]
        time = (raw_time - raw_time[0]) / per_second
        median_step(time, stream, path, run.name)  # a single row has no rate
        tolerance = stream.rate_tolerance
        check_rate(
            time,
            rate["rate"],
            rate["from"],
            file=path,
            run=run.name,
            column=stream.time,
            low=1.0 - tolerance,
            high=1.0 + tolerance,
            tolerance=f"{tolerance:.0%}",
        )
        values = {name: table[c.source].to_numpy() * c.scale for name, c in stream.columns.items()}
        return StreamData(file=path, stamps=stamps(raw_time, per_second), values=values, rate=rate["rate"])

    def _view(
        self, view: ViewPlan, data: dict[str, StreamData], run: RunSource, definition: DatasetDefinition
    ) -> pd.DataFrame:
        """One view of a run from its streams' data (times in s from the run's earliest sample)."""
        start = max(data[name].time[0] for name in view.streams)
        end = min(
            (data[s].time[-1] + (1.0 / data[s].rate if method == "hold" else 0.0) for s, method in view.align.items()),
            default=np.inf,
        )
        columns: dict[str, NDArray] = {}
        if view.clock == UNIFORM:
            assert view.rate is not None
            rows = (end - start) * view.rate
            if rows > MAX_UNIFORM_ROWS:
                raise ConfigError(
                    f"{self.spec.path}: views.{view.name}.rate: {view.rate:g} Hz would give {rows:.3g} rows to run "
                    f"{run.name!r} ({end - start:.6g} s); at most {MAX_UNIFORM_ROWS:.3g} rows per run: lower the rate"
                )
            target = start + uniform_grid(end - start, view.rate) if end >= start else np.empty(0)
        else:
            clock = data[view.clock]
            keep = (clock.time >= start) & (clock.time <= end)
            target = clock.time[keep]
            columns.update({name: values[keep] for name, values in clock.values.items()})
        if len(target) == 0:
            raise DataError(
                f"view {view.name!r}: streams {', '.join(view.streams)} do not overlap in time",
                file=data[view.streams[0]].file,
                run=run.name,
            )
        for name, method in view.align.items():
            stream = data[name]
            aligned = align(method, stream.time, np.column_stack(list(stream.values.values())), target)
            columns.update(zip(stream.values, aligned.T, strict=True))
        table = {"time": target, **columns}
        for index in view.derived:
            table.update(derive(self.spec.derived[index], table, definition))
        return pd.DataFrame(table)

    def input_plan(
        self, definition: DatasetDefinition, view: str, features: tuple[str, ...], options: dict[str, Any]
    ) -> InputPlan:
        """`spec_plan`: the plan follows from the spec as the definition records it."""
        return spec_plan(definition, view, features, options)


def _voltages(inputs: dict[str, NDArray], c: dict[str, float]) -> NDArray:
    """Measured voltages, else U = I·R·sign(ω) + Ke·ω with shaft speed ω = v / wheel_radius · gear_ratio."""
    if "voltages" in inputs:
        return inputs["voltages"]
    shaft = inputs["speeds"]
    if "wheel_radius" in c:
        shaft = shaft / c["wheel_radius"]
    if "gear_ratio" in c:
        shaft = shaft * c["gear_ratio"]
    return motor_voltage(inputs["currents"], shaft, c["armature_resistance"], c["back_emf_constant"])


def _all(values: NDArray) -> list[int]:
    return list(range(values.shape[1]))


DERIVE: dict[str, Callable[[dict[str, NDArray], dict[str, float]], list[NDArray]]] = {
    "ke1": lambda x, c: [ke1(x["currents"], _voltages(x, c), c["no_load_current"])],
    "motor_voltage": lambda x, c: list(_voltages(x, c).T),
    "electrical_power": lambda x, c: list(electrical_power(x["currents"], _voltages(x, c)).T),
    "mechanical_power": lambda x, c: list(mechanical_power(x["torque"], x["speed"]).T),
    "side_mean": lambda x, c: [side_mean(x["columns"], _all(x["columns"]))],
    "yaw_rate": lambda x, c: [
        yaw_rate(side_mean(x["left"], _all(x["left"])), side_mean(x["right"], _all(x["right"])), c["track"])
    ],
}


def derive(entry: Derived, table: dict[str, NDArray], definition: DatasetDefinition) -> dict[str, NDArray]:
    """The output columns of one derived entry, from the table's columns and the definition's constants."""
    inputs = {role: np.column_stack([table[c] for c in columns]) for role, columns in entry.inputs.items()}
    constants = {parameter: float(definition.constant(name)) for parameter, name in entry.constants.items()}
    return dict(zip(entry.names, DERIVE[entry.kind](inputs, constants), strict=True))


def spec_derivation(entry: Derived, definition: DatasetDefinition) -> Derivation:
    """One derived entry as a row-wise derivation (`derive`)."""
    inputs = tuple(dict.fromkeys(c for columns in entry.inputs.values() for c in columns))
    return Derivation(inputs, entry.names, lambda columns: derive(entry, columns, definition))


def spec_plan(
    definition: DatasetDefinition, view: str, features: tuple[str, ...], options: dict[str, Any]
) -> InputPlan:
    """The input plan of a spec dataset's view, from the spec its definition records (`loader_options`).

    The derivations are the spec's derived entries that prepare computes in the view. A view on a stream
    clock reads its streams separately (the clock stream, the others aligned onto it as the spec says, under
    the logs' own column names and time unit); a view on a uniform grid reads one frame already on that grid.
    """
    record = definition.loader_options
    plan = record["views"][view]
    streams = list(plan["align"]) if plan["clock"] == UNIFORM else [plan["clock"], *plan["align"]]
    stream_columns = {name: list(record["streams"][name]["columns"]) for name in streams}
    available = {c for columns in stream_columns.values() for c in columns}
    entries = []
    for raw_entry in record["derived"]:  # the entries prepare computes in this view: inputs available, in order
        entry = Derived(
            kind=raw_entry["kind"],
            names=tuple(raw_entry["names"]),
            inputs={role: tuple(columns) for role, columns in raw_entry["inputs"].items()},
            constants=dict(raw_entry["constants"]),
        )
        if all(c in available for columns in entry.inputs.values() for c in columns):
            entries.append(spec_derivation(entry, definition))
            available.update(entry.names)
    check_known(features, available, definition.name)
    derivations, raw = needed(features, entries)

    def renames(names: list[str]) -> tuple[tuple[str, str, float], ...]:
        logged = {c: spec for name in names for c, spec in record["streams"][name]["columns"].items()}
        return tuple((c, logged[c]["source"], float(logged[c]["scale"])) for c in raw if c in logged)

    if plan["clock"] == UNIFORM:
        every = [c for name in streams for c in stream_columns[name]]
        uniform = Source(view, definition.views[view].rate, ordered(every, raw), renames=renames(streams))
        sources: tuple[Source, ...] = (uniform,)
    else:
        rates = record["rates"]
        sources = tuple(
            Source(
                name,
                float(rates[name]["rate"]),
                ordered(stream_columns[name], raw),
                align=None if name == plan["clock"] else plan["align"][name],
                tail=1.0 / float(rates[name]["rate"]) if plan["align"].get(name) == "hold" else 0.0,
                time_column=record["streams"][name]["time"],
                ticks_per_second=float(TICKS_PER_SECOND[record["streams"][name]["time_unit"]]),
                renames=renames([name]),
            )
            for name in streams
        )
    return InputPlan(definition.loader, sources, tuple(derivations), features)
