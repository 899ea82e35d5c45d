"""BorealTC: `<root>/<CLASS>/pro_XX.csv` (6.5 Hz motors) and `imu_XX.csv` (100 Hz IMU)."""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from surfclass.datasets.base import RunSource, check_table, check_view_rate, read_csv
from surfclass.datasets.definition import DatasetDefinition
from surfclass.errors import DataError
from surfclass.features.align import ALIGN_METHODS, align
from surfclass.features.energy import electrical_power, ke1, motor_voltage, yaw_rate
from surfclass.features.plan import Derivation, InputPlan, Source, check_known, needed, ordered

PRO_COLUMNS = ["curL", "curR", "velL", "velR"]
IMU_COLUMNS = ["wx", "wy", "wz", "ax", "ay", "az"]
DERIVED_COLUMNS = ["Ke1", "movedir", "powerL", "powerR"]
RUN_FILE = re.compile(r"^(pro|imu)_(\d+)\.csv$")


def derive_energy_features(motors: Mapping[str, ArrayLike], definition: DatasetDefinition) -> dict[str, NDArray]:
    """Ke1, movedir (yaw rate from wheel speeds) and per-side electrical power from curL/R and velL/R.

    `motors` is any mapping of column to values (a DataFrame, or plain arrays when streaming).
    """
    c = definition.constant
    currents = np.column_stack([np.asarray(motors["curL"], np.float64), np.asarray(motors["curR"], np.float64)])
    speeds = np.column_stack([np.asarray(motors["velL"], np.float64), np.asarray(motors["velR"], np.float64)])
    voltages = motor_voltage(
        currents, speeds / c("wheel_radius") * c("gear_ratio"), c("armature_resistance"), c("back_emf_constant")
    )
    power = electrical_power(currents, voltages)
    return {
        "Ke1": ke1(currents, voltages, c("no_load_current")),
        "movedir": yaw_rate(speeds[:, 0], speeds[:, 1], c("effective_track")),
        "powerL": power[:, 0],
        "powerR": power[:, 1],
    }


def imu_alignment(options: dict[str, Any]) -> str:
    """The prepare option that puts motor samples onto IMU rows (default zero-order hold), checked."""
    method = options.get("imu_alignment", "hold")
    if method not in ALIGN_METHODS:
        raise DataError(f"unknown IMU alignment {method!r}; expected one of {', '.join(ALIGN_METHODS)}")
    return method


def energy_plan(
    definition: DatasetDefinition, view: str, features: tuple[str, ...], options: dict[str, Any], motor_view: str
) -> InputPlan:
    """The input plan of BorealTC's channels (also the simulator's), `motor_view` naming the motor view.

    `derive_energy_features` computes Ke1, movedir and powerL/R from curL/R and velL/R. The motor view reads
    one stream, `motors`; the `imu` view reads `imu` (the clock: one window row per sample) and `motors`, put
    onto the IMU times as in prepare (`imu_alignment`, zero-order hold by default).
    """
    derivation = Derivation(
        inputs=tuple(PRO_COLUMNS),
        outputs=tuple(DERIVED_COLUMNS),
        compute=lambda columns: derive_energy_features(columns, definition),
    )
    check_known(features, {*PRO_COLUMNS, *IMU_COLUMNS, *DERIVED_COLUMNS}, definition.name)
    derivations, raw = needed(features, [derivation])
    motors = Source("motors", definition.views[motor_view].rate, ordered(PRO_COLUMNS, raw))
    if view == motor_view:
        sources: tuple[Source, ...] = (motors,)
    else:
        method = options.get("imu_alignment", "hold")
        imu = Source("imu", definition.views["imu"].rate, ordered(IMU_COLUMNS, raw))
        # prepare keeps IMU rows up to one motor period after the last motor sample, for every alignment method
        sources = (imu, Source(motors.name, motors.rate, motors.columns, align=method, tail=1.0 / motors.rate))
    return InputPlan(definition.loader, sources, tuple(derivations), features)


class BorealTCLoader:
    """Loader for the BorealTC folder layout; MIXED (and any excluded class) is left out."""

    def index_files(self, definition: DatasetDefinition, source: Path) -> list[Path]:
        return []

    def discover(self, definition: DatasetDefinition, source: Path) -> list[RunSource]:
        runs = []
        known = set(definition.classes)
        excluded = set(definition.excluded_classes)
        for folder in sorted(p for p in source.iterdir() if p.is_dir() and not p.name.startswith(".")):
            label = folder.name.lower()
            if label in excluded:
                continue
            if label not in known:
                raise DataError(
                    f"unknown class folder {folder.name!r}; expected one of "
                    f"{', '.join(c.upper() for c in sorted(known | excluded))}",
                    file=folder,
                )
            files: dict[str, dict[str, Path]] = {"pro": {}, "imu": {}}
            for path in folder.iterdir():
                match = RUN_FILE.match(path.name)
                if match:
                    files[match.group(1)][match.group(2)] = path
            for index in sorted(files["imu"].keys() - files["pro"].keys()):
                raise DataError(f"imu_{index}.csv has no matching pro_{index}.csv", file=files["imu"][index])
            for index in sorted(files["pro"]):
                run = RunSource(name=f"{folder.name}/{index}", label=label, files={"pro": files["pro"][index]})
                if index in files["imu"]:
                    run.files["imu"] = files["imu"][index]
                else:
                    run.missing["imu"] = folder / f"imu_{index}.csv"
                runs.append(run)
        found = {r.label for r in runs}
        for label in definition.classes:
            if label not in found:
                raise DataError(f"no runs for class {label!r} (expected folder {label.upper()}/)", file=source)
        return runs

    def load_run(
        self, definition: DatasetDefinition, run: RunSource, options: dict[str, Any]
    ) -> dict[str, pd.DataFrame]:
        method = imu_alignment(options)
        pro_file = run.files["pro"]
        pro = check_table(
            read_csv(pro_file, run.name), file=pro_file, run=run.name, columns=PRO_COLUMNS, time_column="time"
        )
        # the real files step at exactly 6.5 Hz (pro) and 100 Hz (imu): a factor 2 only lets wrong units through
        check_view_rate(pro["time"].to_numpy(), definition, "pro", file=pro_file, run=run.name)
        tables = {"pro": pd.concat([pro, pd.DataFrame(derive_energy_features(pro, definition))], axis=1)}
        if "imu" not in run.files:
            return tables
        imu_file = run.files["imu"]
        imu = check_table(
            read_csv(imu_file, run.name), file=imu_file, run=run.name, columns=IMU_COLUMNS, time_column="time"
        )
        check_view_rate(imu["time"].to_numpy(), definition, "imu", file=imu_file, run=run.name)
        pro_time = pro["time"].to_numpy()
        # Keep IMU rows covered by the motor stream: up to one motor period after its last sample.
        horizon = pro_time[-1] + 1.0 / definition.views["pro"].rate
        imu = imu[(imu["time"] >= pro_time[0]) & (imu["time"] <= horizon)].reset_index(drop=True)
        if len(imu) == 0:
            raise DataError("IMU and motor streams do not overlap in time", file=imu_file, run=run.name)
        held = align(method, pro_time, pro[PRO_COLUMNS].to_numpy(), imu["time"].to_numpy())
        motors = pd.DataFrame(held, columns=PRO_COLUMNS)
        tables["imu"] = pd.concat([imu, motors, pd.DataFrame(derive_energy_features(motors, definition))], axis=1)
        return tables

    def input_plan(
        self, definition: DatasetDefinition, view: str, features: tuple[str, ...], options: dict[str, Any]
    ) -> InputPlan:
        """`energy_plan` with the 6.5 Hz motor view `pro` (the `imu` view: 100 Hz)."""
        return energy_plan(definition, view, features, options, motor_view="pro")
