"""The `demo` dataset: logs of the built-in simulator (`surfclass.datasets.simulator`).

Layout: `<root>/<surface>/motors_XX.csv` (time, curL, curR, velL, velR at 20 Hz) and `imu_XX.csv` (time,
wx, wy, wz, ax, ay, az at 100 Hz) on one clock, one run per index XX. The `motors` view holds the motor
rows with the energy features of BorealTC (Ke1, movedir, powerL, powerR); the `imu` view holds the IMU
rows with the motor channels attached as BorealTC does (zero-order hold by default).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pandas as pd

from surfclass.datasets.base import RunSource, check_table, check_view_rate, read_csv
from surfclass.datasets.definition import DatasetDefinition
from surfclass.datasets.sources.borealtc import (
    IMU_COLUMNS,
    PRO_COLUMNS,
    derive_energy_features,
    energy_plan,
    imu_alignment,
)
from surfclass.errors import DataError
from surfclass.features.align import align
from surfclass.features.plan import InputPlan

RUN_FILE = re.compile(r"^(motors|imu)_(\d+)\.csv$")


def read_log(path: Path, run: str, columns: list[str]) -> pd.DataFrame:
    """A checked log: time and `columns` as float64."""
    return check_table(read_csv(path, run), file=path, run=run, columns=columns, time_column="time")


class DemoLoader:
    """Loader for the simulator's folder layout: one folder per surface, both streams for every run."""

    def index_files(self, definition: DatasetDefinition, source: Path) -> list[Path]:
        return []

    def discover(self, definition: DatasetDefinition, source: Path) -> list[RunSource]:
        runs = []
        for folder in sorted(p for p in source.iterdir() if p.is_dir() and not p.name.startswith(".")):
            if folder.name not in definition.classes:
                raise DataError(
                    f"unknown surface folder {folder.name!r}; expected one of {', '.join(definition.classes)}",
                    file=folder,
                )
            files: dict[str, dict[str, Path]] = {"motors": {}, "imu": {}}
            for path in folder.iterdir():
                match = RUN_FILE.match(path.name)
                if match:
                    files[match.group(1)][match.group(2)] = path
            for index in sorted(files["motors"].keys() ^ files["imu"].keys()):
                stream, other = ("motors", "imu") if index in files["motors"] else ("imu", "motors")
                raise DataError(f"{stream}_{index}.csv has no matching {other}_{index}.csv", file=folder)
            runs += [
                RunSource(
                    name=f"{folder.name}/{index}",
                    label=folder.name,
                    files={"motors": files["motors"][index], "imu": files["imu"][index]},
                )
                for index in sorted(files["motors"])
            ]
        missing = [c for c in definition.classes if c not in {r.label for r in runs}]
        if missing:
            raise DataError(f"no runs for surface(s) {', '.join(missing)} (one folder each)", file=source)
        return runs

    def load_run(
        self, definition: DatasetDefinition, run: RunSource, options: dict[str, Any]
    ) -> dict[str, pd.DataFrame]:
        method = imu_alignment(options)
        motors = read_log(run.files["motors"], run.name, PRO_COLUMNS)
        imu = read_log(run.files["imu"], run.name, IMU_COLUMNS)
        check_view_rate(motors["time"].to_numpy(), definition, "motors", file=run.files["motors"], run=run.name)
        check_view_rate(imu["time"].to_numpy(), definition, "imu", file=run.files["imu"], run=run.name)
        motor_time = motors["time"].to_numpy()
        # IMU rows covered by the motor stream: up to one motor period after its last sample
        horizon = motor_time[-1] + 1.0 / definition.views["motors"].rate
        imu = imu[(imu["time"] >= motor_time[0]) & (imu["time"] <= horizon)].reset_index(drop=True)
        if len(imu) == 0:
            raise DataError("IMU and motor streams do not overlap in time", file=run.files["imu"], run=run.name)
        held = align(method, motor_time, motors[PRO_COLUMNS].to_numpy(), imu["time"].to_numpy())
        held = pd.DataFrame(held, columns=PRO_COLUMNS)
        return {
            "motors": pd.concat([motors, pd.DataFrame(derive_energy_features(motors, definition))], axis=1),
            "imu": pd.concat([imu, held, pd.DataFrame(derive_energy_features(held, definition))], axis=1),
        }

    def input_plan(
        self, definition: DatasetDefinition, view: str, features: tuple[str, ...], options: dict[str, Any]
    ) -> InputPlan:
        """BorealTC's plan (`energy_plan`): the simulator logs its channels, with the motor view `motors` (20 Hz)."""
        return energy_plan(definition, view, features, options, motor_view="motors")
