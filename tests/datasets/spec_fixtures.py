"""Synthetic logs of a robot unlike the built-in datasets, and robot specs that describe them.

Layouts (`layout`):
- `folder`:  `<root>/<surface>/<date>_<n>/motors.csv + imu.csv`, the label is the first folder;
- `mapping`: `<root>/run_<k>/motors.csv + imu.csv` and `<root>/labels.csv` (run, label);
- `column`:  `<root>/run_<k>/motors.csv + imu.csv`, motors.csv has a `surface` column.

motors.csv: 20 Hz, time `t_ms` in ms (Unix), columns in an unusual order and naming; imu.csv: 50 Hz,
time `stamp_us` in µs on the same clock, starting 0.3 s before the motors and ending 0.5 s after.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

SURFACES = ("carpet", "tile", "wood")
START_S = 1_700_000_000.0
MOTOR_RATE = 20.0
IMU_RATE = 50.0

CONSTANTS = {
    "wheel_radius": {"value": 0.06, "unit": "m", "source": "fixture"},
    "gear_ratio": {"value": 25.0, "unit": "1", "source": "fixture"},
    "armature_resistance": {"value": 1.5, "unit": "ohm", "source": "fixture"},
    "back_emf_constant": {"value": 0.02, "unit": "V·s/rad", "source": "fixture"},
    "no_load_current": {"value": 0.2, "unit": "A", "source": "fixture"},
    "track": {"value": 0.4, "unit": "m", "source": "fixture"},
}

BASE_SPEC: dict[str, Any] = {
    "name": "fixture-robot",
    "title": "Fixture robot",
    "streams": {
        "motors": {
            "file": "*/*/motors.csv",
            "time": "t_ms",
            "time_unit": "ms",
            "rate": MOTOR_RATE,
            "columns": {
                "curL": "I_left",
                "curR": "I_right",
                "velL": "v_left",
                "velR": "v_right",
                "tauL": "tau_left",
                "tauR": "tau_right",
                "wL": "w_left",
                "wR": "w_right",
            },
        },
        "imu": {
            "file": "*/*/imu.csv",
            "time": "stamp_us",
            "time_unit": "us",
            "columns": {"ax": "acc_x", "ay": "acc_y", "az": "acc_z", "wx": "gyro_x", "wy": "gyro_y", "wz": "gyro_z"},
        },
    },
    "label": {"from": "folder", "level": 0},
    "views": {"motors": {"clock": "motors"}, "imu": {"clock": "imu", "align": {"motors": "hold"}}},
    "constants": CONSTANTS,
    "derived": [
        {"name": "Ke1", "kind": "ke1", "currents": ["curL", "curR"], "speeds": ["velL", "velR"]},
        {
            "name": ["powerL", "powerR"],
            "kind": "electrical_power",
            "currents": ["curL", "curR"],
            "speeds": ["velL", "velR"],
        },
        {"name": ["pmechL", "pmechR"], "kind": "mechanical_power", "torque": ["tauL", "tauR"], "speed": ["wL", "wR"]},
        {"name": "pmech_mean", "kind": "side_mean", "columns": ["pmechL", "pmechR"]},
        {"name": "movedir", "kind": "yaw_rate", "left": "velL", "right": "velR"},
    ],
    "feature_sets": {
        "energy": {"view": "motors", "columns": ["curL", "curR", "velL", "velR", "Ke1"]},
        "power": {"view": "motors", "columns": ["movedir", "powerL", "powerR", "pmech_mean"]},
        "energy_imu": {"view": "imu", "columns": ["curL", "curR", "Ke1", "ax", "ay", "az", "wx", "wy", "wz"]},
    },
}


def motors_frame(start_s: float, seconds: float, rng: np.random.Generator, surface: str | None = None) -> pd.DataFrame:
    n = int(seconds * MOTOR_RATE)
    speed = rng.uniform(-0.4, 0.8, size=(n, 2))
    speed[:5] = 0.0  # at rest: the 0/0 rule of Ke1
    current = np.abs(rng.normal(1.5, 0.7, size=(n, 2))) + 0.2
    frame = pd.DataFrame(
        {
            "v_right": speed[:, 1],
            "t_ms": np.round((start_s + np.arange(n) / MOTOR_RATE) * 1000).astype(np.int64),
            "I_left": current[:, 0],
            "tau_right": rng.normal(0.5, 0.2, n),
            "w_left": speed[:, 0] / 0.06,
            "v_left": speed[:, 0],
            "I_right": current[:, 1],
            "tau_left": rng.normal(0.5, 0.2, n),
            "w_right": speed[:, 1] / 0.06,
        }
    )
    if surface is not None:
        frame["surface"] = surface
    return frame


def imu_frame(start_s: float, seconds: float, rng: np.random.Generator) -> pd.DataFrame:
    n = int(seconds * IMU_RATE)
    values = rng.normal(0, 1, size=(n, 6))
    return pd.DataFrame(
        {
            "acc_z": values[:, 0] + 9.81,
            "gyro_x": values[:, 1],
            "stamp_us": np.round((start_s + np.arange(n) / IMU_RATE) * 1e6).astype(np.int64),
            "acc_x": values[:, 2],
            "gyro_z": values[:, 3],
            "acc_y": values[:, 4],
            "gyro_y": values[:, 5],
        }
    )


def write_robot_logs(root: Path, layout: str = "folder", runs: int = 3, seconds: float = 12.0, seed: int = 0) -> Path:
    """Write `runs` runs per surface in one of the layouts; return `root`."""
    rng = np.random.default_rng(seed)
    labels = []
    for s, surface in enumerate(SURFACES):
        for index in range(runs):
            if layout == "folder":
                folder = root / surface / f"2024-05-0{index + 1}_{index}"
            else:
                folder = root / f"run_{s * runs + index:02d}"
                labels.append({"run": folder.name, "label": surface})
            folder.mkdir(parents=True, exist_ok=True)
            start = START_S + 1000 * (s * runs + index)
            column_label = surface if layout == "column" else None
            motors_frame(start, seconds, rng, column_label).to_csv(folder / "motors.csv", index=False)
            imu_frame(start - 0.3, seconds + 0.8, rng).to_csv(folder / "imu.csv", index=False)
    if layout == "mapping":
        pd.DataFrame(labels).to_csv(root / "labels.csv", index=False)
    return root


def robot_spec(layout: str = "folder", source: Path | None = None) -> dict[str, Any]:
    """A spec (as data) for the logs of `write_robot_logs(..., layout)`, read from `source`."""
    spec = copy.deepcopy(BASE_SPEC)
    if source is not None:
        spec["source"] = str(source)
    if layout != "folder":
        for stream in spec["streams"].values():
            stream["file"] = stream["file"].replace("*/*/", "*/")
    if layout == "mapping":
        spec["label"] = {"from": "mapping", "file": "labels.csv"}
    if layout == "column":
        spec["label"] = {"from": "column", "column": "surface"}
    return spec


def write_spec(path: Path, spec: dict[str, Any]) -> Path:
    """Write a spec as YAML; return its path."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(spec, sort_keys=False, allow_unicode=True))
    return path
