"""Belyaev–Kushnarev: `gray.csv green.csv red.csv table.csv` (straight-line runs) and `circle.csv square.csv`.

Runs. A surface file (label = its stem; a `surf` column, if present, must agree) is cut into one run
per contiguous `exp_idx` block; without `exp_idx`, per contiguous block of equal (movedir, speedamp).
Without `speedamp` it is derived per row as the set-speed level sqrt(2/3·Σ m{i}setvel²) — the
wheel-speed amplitude of a pure translation of a 3-wheel omni base (wheels 120° apart), in m{i}setvel
units, not m/s. Trajectory files feed the separate view `trajectories` only, never `main`: a run is a
contiguous block (within one `exp_idx`, if present) where all three wheels report the same surface
(w1surf..w3surf; a `surf` column is ignored); rows whose wheels disagree are `undefined` and dropped.

Time. The files have no documented time column: `time` = row in run / rate (30 Hz), unless the file
has a `time` column (taken as seconds), which must increase within each run and is shifted to start at 0.

Filter. The per-motor Kalman filter runs once over every whole file in file order (as the authors'
code does), before the file is cut into runs. `discover` validates each file and records row ranges;
`load_run` reads and filters a file on the first of its runs and keeps that one file's table until
its last run is served, so memory stays bounded by one file.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from surfclass.datasets.base import (
    RunSource,
    check_table,
    check_view_rate,
    read_csv,
    require_columns,
    require_regular_file,
)
from surfclass.datasets.definition import DatasetDefinition
from surfclass.datasets.spec.loader import spec_derivation
from surfclass.datasets.spec.schema import Derived
from surfclass.errors import ConfigError, DataError, shown
from surfclass.features.energy import electrical_power, ke1, motor_voltage
from surfclass.features.kalman import MotorModel, kalman_filter
from surfclass.features.plan import InputPlan, Source, check_known, needed, ordered

MOTORS = (1, 2, 3)
CURRENT = [f"m{i}cur" for i in MOTORS]
SPEED = [f"m{i}vel" for i in MOTORS]
SETPOINT = [f"m{i}setvel" for i in MOTORS]
WHEEL_SURFACE = [f"w{i}surf" for i in MOTORS]
RAW_COLUMNS = [*CURRENT, *SPEED, *SETPOINT, "movedir"]
OPTIONAL_COLUMNS = ["speedamp", "exp_idx"]
UNDEFINED = "undefined"
MAIN_VIEW = "main"
TRAJECTORY_VIEW = "trajectories"
MOVEDIR_STEP = 5.0
ROW = "_row"  # row number: the order check_table enforces on a whole file


@dataclass(kw_only=True)
class FileRun(RunSource):
    """A run that is the rows [start, stop) of one source file, feeding one view."""

    view: str
    rows: tuple[int, int]
    last_in_file: bool


@dataclass
class SourceTable:
    """A validated source file: numeric channels (float64) and, per row, its surface and trial id."""

    values: pd.DataFrame  # time (if given), RAW_COLUMNS, speedamp (given or derived)
    surface: NDArray  # class name per row, or UNDEFINED
    trial: NDArray  # exp_idx, or a derived block id


def motor_models(definition: DatasetDefinition) -> list[MotorModel]:
    """The three motor models of the definition's constants, with its reset covariance."""
    raw = definition.constant("motor_models")
    if len(raw) != len(MOTORS):
        raise ConfigError(f"dataset {definition.name!r}: motor_models needs {len(MOTORS)} entries; got {len(raw)}")
    covariance = definition.constant("kalman_reset_covariance")
    return [MotorModel.from_mapping(entry, covariance) for entry in raw]


def set_speed_level(setpoints: NDArray) -> NDArray:
    """sqrt(2/3·Σ_i u_i²) per row: the wheel-speed amplitude of a translation of a 120° 3-wheel omni base."""
    return np.sqrt(2.0 / 3.0 * np.square(setpoints).sum(axis=1))


def block_starts(*keys: NDArray) -> NDArray:
    """Indices of the rows where any key differs from the previous row (row 0 included)."""
    changed = np.zeros(len(keys[0]), dtype=bool)
    changed[:1] = True
    for key in keys:
        changed[1:] |= key[1:] != key[:-1]
    return np.flatnonzero(changed)


def block_ids(*keys: NDArray) -> NDArray:
    """0, 1, 2, … per row: the index of its contiguous block of equal keys."""
    ids = np.zeros(len(keys[0]), dtype=np.int64)
    ids[block_starts(*keys)[1:]] = 1
    return np.cumsum(ids)


def first_row(bad: NDArray) -> int | None:
    """Index of the first True row, or None."""
    rows = np.flatnonzero(bad)
    return int(rows[0]) if len(rows) else None


def check_increasing(time: NDArray, start: int, stop: int, *, file: Path, run: str) -> None:
    """Reject a given time column that does not strictly increase within the run's rows [start, stop)."""
    row = first_row(np.diff(time[start:stop]) <= 0)
    if row is not None:
        at = start + row + 1
        raise DataError(
            f"time does not increase ({shown(time[at - 1])} then {shown(time[at])}) within the run",
            file=file,
            run=run,
            column="time",
            row=at,
        )


def surface_labels(frame: pd.DataFrame, path: Path, definition: DatasetDefinition) -> NDArray:
    """Common surface of the three wheels per row, UNDEFINED where they disagree."""
    stem = path.stem
    require_columns(frame, WHEEL_SURFACE, file=path, run=stem)
    wheels = []
    for column in WHEEL_SURFACE:
        values = frame[column]
        row = first_row(values.isna().to_numpy())
        if row is not None:
            raise DataError("contains an empty cell", file=path, run=stem, column=column, row=row)
        values = values.astype(str).str.strip().to_numpy()
        row = first_row(~np.isin(values, definition.classes))
        if row is not None:
            raise DataError(
                f"unknown surface {shown(values[row])}; expected one of {', '.join(definition.classes)}",
                file=path,
                run=stem,
                column=column,
                row=row,
            )
        wheels.append(values)
    agree = (wheels[0] == wheels[1]) & (wheels[1] == wheels[2])
    return np.where(agree, wheels[0], UNDEFINED)


def check_ranges(values: pd.DataFrame, path: Path) -> None:
    """Currents must be magnitudes (≥ 0) and movedir a multiple of 5 in 0..355."""
    for column in CURRENT:
        row = first_row(values[column].to_numpy() < 0)
        if row is not None:
            raise DataError(
                f"negative current {shown(values[column].iloc[row])}; m{{i}}cur must be a magnitude (≥ 0)",
                file=path,
                run=path.stem,
                column=column,
                row=row,
            )
    movedir = values["movedir"].to_numpy()
    steps = movedir / MOVEDIR_STEP
    row = first_row((np.abs(steps - np.round(steps)) > 1e-9) | (movedir < 0) | (movedir >= 360))
    if row is not None:
        raise DataError(
            f"movedir {shown(movedir[row])} is not a multiple of 5 in 0..355",
            file=path,
            run=path.stem,
            column="movedir",
            row=row,
        )


def file_surface(frame: pd.DataFrame, path: Path) -> NDArray:
    """The label of every row of a surface file: its stem; a `surf` column, if any, must agree."""
    stem = path.stem
    if "surf" in frame.columns:
        given = frame["surf"].astype(str).str.strip().to_numpy()
        row = first_row(given != stem)
        if row is not None:
            raise DataError(
                f"surf {shown(given[row])} differs from the file's surface {stem!r}",
                file=path,
                run=stem,
                column="surf",
                row=row,
            )
    return np.full(len(frame), stem, dtype=object)


def experiment_ids(exp_idx: NDArray, path: Path) -> NDArray:
    """exp_idx as integers; each value must form one contiguous block."""
    row = first_row(exp_idx != np.round(exp_idx))
    if row is not None:
        raise DataError(
            f"exp_idx {shown(exp_idx[row])} is not an integer", file=path, run=path.stem, column="exp_idx", row=row
        )
    trial = exp_idx.astype(np.int64)
    first_block: dict[int, int] = {}
    for start in block_starts(trial):
        earlier = first_block.setdefault(int(trial[start]), int(start))
        if earlier != start:
            raise DataError(
                f"exp_idx {trial[start]} appears again after other experiments (first block at row {earlier})",
                file=path,
                run=path.stem,
                column="exp_idx",
                row=int(start),
            )
    return trial


def read_source(path: Path, definition: DatasetDefinition, trajectory: bool) -> SourceTable:
    """Read and validate one source file; raises DataError naming the file, column and row of a problem."""
    frame = read_csv(path, path.stem)
    optional = [c for c in ("time", *OPTIONAL_COLUMNS) if c in frame.columns]
    # a given time column may restart per experiment: discover checks it per run, check_table only row order
    values = check_table(
        frame.assign(**{ROW: np.arange(len(frame))}),
        file=path,
        run=path.stem,
        columns=[*RAW_COLUMNS, *optional],
        time_column=ROW,
    ).drop(columns=ROW)
    check_ranges(values, path)
    if "speedamp" not in values:
        values["speedamp"] = set_speed_level(values[SETPOINT].to_numpy())
    surface = surface_labels(frame, path, definition) if trajectory else file_surface(frame, path)
    if "exp_idx" in values:
        trial = experiment_ids(values.pop("exp_idx").to_numpy(), path)
    elif trajectory:
        trial = np.zeros(len(values), dtype=np.int64)
    else:
        trial = block_ids(values["movedir"].to_numpy(), values["speedamp"].to_numpy())
    return SourceTable(values=values, surface=surface, trial=trial)


def derive_energy_features(values: pd.DataFrame, definition: DatasetDefinition) -> pd.DataFrame:
    """Voltage, Ke1 and power per row from the raw currents and speeds, and their `_corr` twins.

    The `_corr` columns come from the per-motor Kalman filter run over all rows of `values` in order:
    m{i}cur_corr = |x₀|, m{i}vel_corr = x₁, then the same voltage, Ke1 and power formulas.
    """
    c = definition.constant
    current = values[CURRENT].to_numpy()
    speed = values[SPEED].to_numpy()
    setpoint = values[SETPOINT].to_numpy()
    filtered = [
        kalman_filter(model, setpoint[:, m], current[:, m], speed[:, m])
        for m, model in enumerate(motor_models(definition))
    ]
    signals = {
        "": (current, speed),
        "_corr": (np.stack([f[0] for f in filtered], axis=1), np.stack([f[1] for f in filtered], axis=1)),
    }
    derived: dict[str, NDArray] = {}
    for suffix, (cur, vel) in signals.items():
        voltage = motor_voltage(cur, vel, c("armature_resistance"), c("back_emf_constant"))
        power = electrical_power(cur, voltage)
        if suffix:
            derived.update({f"{name}{suffix}": cur[:, m] for m, name in enumerate(CURRENT)})
            derived.update({f"{name}{suffix}": vel[:, m] for m, name in enumerate(SPEED)})
        derived.update({f"m{i}vol{suffix}": voltage[:, m] for m, i in enumerate(MOTORS)})
        derived[f"Ke1{suffix}"] = ke1(cur, voltage, c("no_load_current"))
        derived.update({f"m{i}pow{suffix}": power[:, m] for m, i in enumerate(MOTORS)})
    return pd.DataFrame(derived, index=values.index)


@dataclass
class FileCache:
    """One file's channels (raw and derived, all rows) as one array, with what identifies its inputs."""

    key: tuple[str, int, int]
    definition: DatasetDefinition
    time: NDArray | None  # the file's own time column, if it has one
    channels: list[str]
    values: NDArray  # (rows, channels) float64


class BelyaevKushnarevLoader:
    """Loader for the six BK CSV files; caches the current file's filtered table across `load_run` calls."""

    def __init__(self) -> None:
        self._cache: FileCache | None = None

    def index_files(self, definition: DatasetDefinition, source: Path) -> list[Path]:
        """The trajectory files: they count even when none of their rows forms a run."""
        return [source / f"{stem}.csv" for stem in definition.loader_options["trajectory_files"]]

    def discover(self, definition: DatasetDefinition, source: Path) -> list[RunSource]:
        """Validate every file and list its runs (row ranges) in file order, surface files first."""
        trajectory_stems = list(definition.loader_options["trajectory_files"])
        expected = [*definition.classes, *trajectory_stems]
        for path in sorted(source.glob("*.csv")):
            if path.stem not in expected and not path.name.startswith("."):
                raise DataError(
                    f"unknown surface file {path.name!r}; expected {', '.join(f'{s}.csv' for s in expected)}",
                    file=path,
                )
        runs: list[RunSource] = []
        for stem in expected:
            path = source / f"{stem}.csv"
            require_regular_file(path)
            trajectory = stem in trajectory_stems
            view = TRAJECTORY_VIEW if trajectory else MAIN_VIEW
            table = read_source(path, definition, trajectory)
            starts = block_starts(table.trial, table.surface)
            stops = np.append(starts[1:], len(table.trial))
            file_runs = []
            for start, stop in zip(starts, stops, strict=True):
                label = str(table.surface[start])
                if label == UNDEFINED:
                    continue
                name = f"{stem}/{len(file_runs):03d}-{label}" if trajectory else f"{stem}/{table.trial[start]:03d}"
                if "time" in table.values:
                    time = table.values["time"].to_numpy()
                    check_increasing(time, start, stop, file=path, run=name)
                    check_view_rate(time[start:stop], definition, view, file=path, run=name)
                file_runs.append(
                    FileRun(
                        name=name,
                        label=label,
                        files={"csv": path},
                        view=view,
                        rows=(int(start), int(stop)),
                        last_in_file=False,
                    )
                )
            if file_runs:
                file_runs[-1].last_in_file = True
            runs.extend(file_runs)
        return runs

    def load_run(
        self, definition: DatasetDefinition, run: RunSource, options: dict[str, Any]
    ) -> dict[str, pd.DataFrame]:
        """The run's rows of its file's table (filtered over the whole file), `time` first."""
        if not isinstance(run, FileRun):
            raise TypeError(f"run {run.name!r} was not listed by this loader's discover")
        cached = self._file_table(definition, run.files["csv"], run.view)
        if run.last_in_file:
            self._cache = None
        start, stop = run.rows
        if cached.time is not None:
            time = cached.time[start:stop] - cached.time[start]
        else:
            time = np.arange(stop - start) / definition.views[run.view].rate
        values = np.column_stack([time, cached.values[start:stop]])
        return {run.view: pd.DataFrame(values, columns=["time", *cached.channels])}

    def input_plan(
        self, definition: DatasetDefinition, view: str, features: tuple[str, ...], options: dict[str, Any]
    ) -> InputPlan:
        """The no-filter feature sets on one stream: Ke1, m{i}vol and m{i}pow from the spec's generic derived
        kinds (the energy functions and constants of `derive_energy_features`); the Kalman `_corr` channels
        are refused, as prepare filters whole files."""
        filtered = [c for c in features if c.endswith("_corr")]
        if filtered:
            raise ConfigError(
                f"{definition.name}: the feature(s) {', '.join(filtered)} come from the per-motor Kalman filter, "
                f"which prepare runs over whole source files (state carried across runs); inference on raw "
                f"channels supports the no-filter feature sets only (set_1, set_2, set_3, set_4_extra)"
            )
        motor = {"armature_resistance": "armature_resistance", "back_emf_constant": "back_emf_constant"}
        inputs = {"currents": tuple(CURRENT), "speeds": tuple(SPEED)}
        entries = [
            Derived("motor_voltage", tuple(f"m{i}vol" for i in MOTORS), inputs, motor),
            Derived("ke1", ("Ke1",), inputs, {**motor, "no_load_current": "no_load_current"}),
            Derived("electrical_power", tuple(f"m{i}pow" for i in MOTORS), inputs, motor),
        ]
        derivations_all = [spec_derivation(e, definition) for e in entries]
        raw_known = [*CURRENT, *SPEED, "movedir"]
        check_known(features, {*raw_known, *(c for d in derivations_all for c in d.outputs)}, definition.name)
        derivations, raw = needed(features, derivations_all)
        source = Source(view, definition.views[view].rate, ordered(raw_known, raw))
        return InputPlan(definition.loader, (source,), tuple(derivations), features)

    def _file_table(self, definition: DatasetDefinition, path: Path, view: str) -> FileCache:
        """All rows of one file, raw and derived channels; served from the cache while the file is unchanged."""
        stat = path.stat()
        key = (str(path.resolve()), stat.st_mtime_ns, stat.st_size)
        cached = self._cache
        if cached is not None and cached.key == key and cached.definition == definition:
            return cached
        self._cache = None  # free the previous file before reading the next
        values = read_source(path, definition, view == TRAJECTORY_VIEW).values
        time = values.pop("time").to_numpy() if "time" in values else None
        table = pd.concat([values, derive_energy_features(values, definition)], axis=1)
        self._cache = FileCache(
            key=key, definition=definition, time=time, channels=list(table.columns), values=table.to_numpy(np.float64)
        )
        return self._cache
