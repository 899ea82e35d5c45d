"""Kędzierski et al.: the authors' processed export (`labels.json` + `csv/<run>.csv.gz`).

The export merged IMU and servo rows on bag time with forward fill (irregular ~3 ms rows, some
timestamps repeated). Each stream's own samples are recovered (rows where it changes) and
linearly interpolated onto a uniform 100 Hz grid; per-wheel power, the side means (wrong for 6W in
the export) and `robot_omega` are recomputed from the per-wheel columns.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from surfclass.datasets.base import RunSource, check_table, check_view_rate, read_csv, require_regular_file
from surfclass.datasets.definition import DatasetDefinition
from surfclass.errors import DataError
from surfclass.features.align import linear, sample_points, uniform_grid
from surfclass.features.energy import mechanical_power, side_mean
from surfclass.features.plan import Derivation, InputPlan, Source, check_known, needed, ordered
from surfclass.io import read_utf8

#: The sources are resampled onto the view's 100 Hz grid, so their own rates are only checked to within this
#: factor of it: in the export (all 669 runs) the IMU columns change at 250–415 Hz and the servo columns at
#: 21–31 Hz, in the bags IMU and servo messages come at ~100 and ~21 Hz; timestamps in a wrong unit are off
#: by a factor 1000 or more.
SOURCE_RATE_FACTOR = 10.0

IMU_COLUMNS = [
    "linear_acceleration.x",
    "linear_acceleration.y",
    "linear_acceleration.z",
    "angular_velocity.x",
    "angular_velocity.y",
    "angular_velocity.z",
]


def surface_lookup(definition: DatasetDefinition) -> dict[str, str]:
    """Every known spelling of a surface (folder, display, class name), lower-cased → class name."""
    lookup = {}
    for label, spellings in definition.loader_options["surface_names"].items():
        for name in [label, *spellings]:
            lookup[name.lower()] = label
    return lookup


def derive_wheel_features(grid: Mapping[str, ArrayLike], definition: DatasetDefinition) -> dict[str, NDArray]:
    """estimated_power.k = load·speed (eq. 2), side means of power and robot_omega (right − left speed).

    `grid` is any mapping of column to values (a DataFrame, or plain arrays when streaming).
    """
    wheels = range(1, definition.loader_options["wheels"] + 1)
    load = np.column_stack([np.asarray(grid[f"wheel_load.{k}"], np.float64) for k in wheels])
    speed = np.column_stack([np.asarray(grid[f"wheel_angular_velocity.{k}"], np.float64) for k in wheels])
    power = mechanical_power(load, speed)
    left = [k - 1 for k in definition.constant("left_wheels")]
    right = [k - 1 for k in definition.constant("right_wheels")]
    derived = {f"estimated_power.{k}": power[:, k - 1] for k in wheels}
    derived["mean_power_left"] = side_mean(power, left)
    derived["mean_power_right"] = side_mean(power, right)
    derived["robot_omega"] = side_mean(speed, right) - side_mean(speed, left)
    return derived


def wheel_plan(definition: DatasetDefinition, view: str, features: tuple[str, ...]) -> InputPlan:
    """The input plan of a view: one stream holding the grid's IMU, wheel_load.k and wheel_angular_velocity.k
    channels, with `derive_wheel_features` computing estimated_power.k, the side means and robot_omega."""
    wheels = range(1, definition.loader_options["wheels"] + 1)
    servo = [f"wheel_load.{k}" for k in wheels] + [f"wheel_angular_velocity.{k}" for k in wheels]
    outputs = [f"estimated_power.{k}" for k in wheels] + ["mean_power_left", "mean_power_right", "robot_omega"]
    derivation = Derivation(
        inputs=tuple(servo),
        outputs=tuple(outputs),
        compute=lambda columns: derive_wheel_features(columns, definition),
    )
    check_known(features, {*IMU_COLUMNS, *servo, *outputs}, definition.name)
    derivations, raw = needed(features, [derivation])
    source = Source(view, definition.views[view].rate, ordered([*IMU_COLUMNS, *servo], raw))
    return InputPlan(definition.loader, (source,), tuple(derivations), features)


def check_source_rate(time: NDArray, definition: DatasetDefinition, *, file: Path, run: str, column: str) -> None:
    """`check_view_rate` of a source stream against the `imu` grid, within `SOURCE_RATE_FACTOR`."""
    factor = SOURCE_RATE_FACTOR
    check_view_rate(time, definition, "imu", file=file, run=run, column=column, low=1 / factor, high=factor)


class KedzierskiExportLoader:
    """Loader for one kinematics (4W or 6W) of the processed export."""

    def index_files(self, definition: DatasetDefinition, source: Path) -> list[Path]:
        return [source / "labels.json"]

    def discover(self, definition: DatasetDefinition, source: Path) -> list[RunSource]:
        labels_file = source / "labels.json"
        require_regular_file(labels_file, missing="labels file is missing (expected labels.json beside csv/)")
        try:
            labels = json.loads(read_utf8(labels_file))
        except json.JSONDecodeError as exc:
            raise DataError(f"is not valid JSON ({exc})", file=labels_file) from None
        lookup = surface_lookup(definition)
        kinematics = definition.loader_options["kinematics"]
        runs = []
        for name in sorted(labels):
            entry = labels[name]
            if not isinstance(entry, dict) or "surface" not in entry or "kinematics" not in entry:
                raise DataError("entry needs keys 'surface' and 'kinematics'", file=labels_file, run=name)
            if entry["kinematics"] != kinematics:
                continue
            label = lookup.get(str(entry["surface"]).lower())
            if label is None:
                raise DataError(
                    f"unknown surface {entry['surface']!r}; expected one of {', '.join(sorted(lookup))}",
                    file=labels_file,
                    run=name,
                )
            candidates = [source / "csv" / f"{name}.csv.gz", source / "csv" / f"{name}.csv"]
            found = next((p for p in candidates if p.exists() or p.is_symlink()), None)
            if found is None:
                raise DataError(
                    f"run file is missing (looked for {candidates[0].name} and {candidates[1].name})",
                    file=candidates[0],
                    run=name,
                )
            runs.append(RunSource(name=name, label=label, files={"imu": found}))
        if not runs:
            raise DataError(f"no {kinematics} runs listed", file=labels_file)
        return runs

    def load_run(
        self, definition: DatasetDefinition, run: RunSource, options: dict[str, Any]
    ) -> dict[str, pd.DataFrame]:
        wheels = range(1, definition.loader_options["wheels"] + 1)
        streams = {
            "imu": (IMU_COLUMNS, IMU_COLUMNS),
            "load": ([f"Load_{k}" for k in wheels], [f"wheel_load.{k}" for k in wheels]),
            "speed": ([f"AngVel_{k}" for k in wheels], [f"wheel_angular_velocity.{k}" for k in wheels]),
        }
        path = run.files["imu"]
        raw_columns = [c for source_columns, _ in streams.values() for c in source_columns]
        table = check_table(
            read_csv(path, run.name),
            file=path,
            run=run.name,
            columns=raw_columns,
            time_column="Time",
            repeated_times=True,
        )
        time = table["Time"].to_numpy() - table["Time"].iloc[0]
        samples = {}
        for source_columns, names in streams.values():
            values = table[source_columns].to_numpy()
            samples[tuple(names)] = sample_points(time, values if source_columns is IMU_COLUMNS else np.abs(values))
        # one Time column for all streams: the IMU, which changes every sample, tests its unit
        check_source_rate(samples[tuple(IMU_COLUMNS)][0], definition, file=path, run=run.name, column="Time")
        rate = definition.views["imu"].rate
        grid_time = uniform_grid(time[-1], rate)
        if len(grid_time) < 2:
            raise DataError(f"run is shorter than one sample at {rate:g} Hz", file=path, run=run.name)
        grid = {"time": grid_time}
        for names, (sample_time, values) in samples.items():
            grid.update(zip(names, linear(sample_time, values, grid_time).T, strict=True))
        frame = pd.DataFrame(grid)
        return {"imu": pd.concat([frame, pd.DataFrame(derive_wheel_features(frame, definition))], axis=1)}
