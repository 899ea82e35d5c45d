"""Synthetic Belyaev–Kushnarev source files in the format of docs/DATASETS.md §2.2 and §2.6.

Surface files (gray, green, red, table .csv) hold a few straight-line runs each: directions × speeds,
60–120 rows, constant m{i}setvel per run except a short half-speed start (a setpoint change inside the
run), wheels at rest (all m{i}vel exactly 0) in the first rows of every run, and one motor commanded to
exactly 0 where the direction is perpendicular to its wheel. circle.csv and square.csv cross surfaces:
w1surf..w3surf change one wheel at a time, so some rows disagree; circle's setpoints change every row.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

SURFACES = ("gray", "green", "red", "table")
WHEEL_ANGLES = np.deg2rad([90.0, 210.0, 330.0])  # 3-wheel omni base, wheels 120° apart
SPEED_SCALE = 1000.0  # m{i}setvel units per m/s of target speed
SURFACE_LOAD = {"gray": 0.30, "green": 0.45, "red": 0.60, "table": 0.20}  # extra current (A)


def wheel_setpoints(movedir_deg: float, speed: float) -> np.ndarray:
    """Commanded speed of the three wheels for a pure translation (rounded so a perpendicular wheel gets 0)."""
    theta = np.deg2rad(movedir_deg)
    return np.round(SPEED_SCALE * speed * np.sin(theta - WHEEL_ANGLES), 6) + 0.0  # + 0.0 turns -0.0 into 0.0


def motor_signals(
    rng: np.random.Generator, setpoints: np.ndarray, surfaces: list[str], rest_rows: int
) -> dict[str, np.ndarray]:
    """Noisy m{i}vel around 0.95·setvel (exactly 0 in the first `rest_rows` rows) and m{i}cur ≥ 0."""
    rows = len(setpoints)
    load = np.array([SURFACE_LOAD[s] for s in surfaces])
    columns = {}
    for m in range(3):
        u = setpoints[:, m]
        speed = np.where(u == 0, 0.0, 0.95 * u + rng.normal(0.0, 2.0, rows))
        speed[:rest_rows] = 0.0
        current = np.abs(0.1 + load + 0.0004 * np.abs(speed) + rng.normal(0.0, 0.03, rows))
        columns[f"m{m + 1}cur"] = current
        columns[f"m{m + 1}vel"] = speed
        columns[f"m{m + 1}setvel"] = u
    return columns


def surface_file(
    rng: np.random.Generator, surface: str, first_exp: int, directions: list[int], speeds: list[float], ramp_rows: int
) -> pd.DataFrame:
    """One surface's runs, one per (direction, speed), in file order."""
    parts = []
    exp = first_exp
    for direction in directions:
        for speed in speeds:
            rows = int(rng.integers(60, 121))
            setpoints = np.tile(wheel_setpoints(direction, speed), (rows, 1))
            setpoints[:ramp_rows] = wheel_setpoints(direction, speed / 2)
            run = {"surf": surface, "movedir": float(direction), "speedamp": speed, "exp_idx": exp}
            parts.append(pd.DataFrame({**motor_signals(rng, setpoints, [surface] * rows, rest_rows=3), **run}))
            exp += 1
    return pd.concat(parts, ignore_index=True)


def trajectory_file(rng: np.random.Generator, kind: str, exp: int) -> pd.DataFrame:
    """A trajectory over gray → green → table → red; each wheel crosses a border a few rows after the previous."""
    patches = ["gray", "green", "table", "red"]
    patch_rows = 70
    rows = patch_rows * len(patches)
    wheels = []
    for w in range(3):
        shift = 4 * w  # wheel w reaches the next surface 4·w rows after wheel 1
        index = np.clip((np.arange(rows) - shift) // patch_rows, 0, len(patches) - 1)
        wheels.append(np.array(patches)[index])
    if kind == "circle":
        movedir = (np.round(np.linspace(0, 355, rows) / 5) * 5) % 360
        setpoints = np.stack([wheel_setpoints(d + 0.5 * k, 0.2) for k, d in enumerate(movedir)])
    else:
        movedir = np.repeat([0.0, 90.0, 180.0, 270.0], rows // 4)
        setpoints = np.stack([wheel_setpoints(d, 0.2) for d in movedir])
    agree = (wheels[0] == wheels[1]) & (wheels[1] == wheels[2])
    signals = motor_signals(rng, setpoints, list(wheels[0]), rest_rows=3)
    frame = pd.DataFrame({**signals, "movedir": movedir, "speedamp": 0.2, "exp_idx": exp})
    frame["surf"] = np.where(agree, wheels[0], "undefined")
    for w in range(3):
        frame[f"w{w + 1}surf"] = wheels[w]
    return frame


def write_bk_fixture(
    folder: Path,
    seed: int = 0,
    *,
    directions: tuple[int, ...] = (0, 90, 215),
    speeds: tuple[float, ...] = (0.1, 0.3),
    ramp_rows: int = 2,
    exp_idx: bool = True,
    speedamp: bool = True,
) -> dict[str, pd.DataFrame]:
    """Write the six BK CSVs into `folder` (created) and return the written tables by file stem.

    `exp_idx` and `speedamp` drop those columns when False; with neither, pass `ramp_rows=0` so that
    runs are recoverable from contiguous (movedir, set-speed level) blocks.
    """
    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True, exist_ok=True)
    tables = {}
    exp = 0
    for surface in SURFACES:
        tables[surface] = surface_file(rng, surface, exp, list(directions), list(speeds), ramp_rows)
        exp += len(directions) * len(speeds)
    for kind in ("circle", "square"):
        tables[kind] = trajectory_file(rng, kind, exp)
        exp += 1
    dropped = [name for name, keep in (("exp_idx", exp_idx), ("speedamp", speedamp)) if not keep]
    for stem, table in tables.items():
        tables[stem] = table.drop(columns=dropped)
        tables[stem].to_csv(folder / f"{stem}.csv", index=False)
    return tables
