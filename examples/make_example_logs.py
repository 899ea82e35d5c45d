"""Write synthetic logs of a small differential-drive robot in the layout that `my_robot.yaml` describes.

    logs/<surface>/<date>_<n>/motors.csv   t_ms, I_left, I_right, v_left, v_right      (20 Hz, ms, A, m/s)
    logs/<surface>/<date>_<n>/imu.csv      stamp, acc_x..acc_z, gyro_x..gyro_z         (50 Hz, s)

Both files of a run share one clock (Unix time); the IMU starts a little earlier and ends a little
later than the motors. Rougher surfaces draw more current and shake the IMU more, so the example
classes can be told apart. Usage: `python examples/make_example_logs.py [OUT] [--runs N] [--seconds S]`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

#: surface → (rolling resistance: extra current in A, vibration: IMU noise in m/s²)
SURFACES = {"carpet": (2.0, 0.6), "tile": (0.6, 0.2), "wood": (1.0, 0.35)}
START = 1_714_550_400.0  # 2024-05-01 08:00 UTC


def motors_frame(start: float, seconds: float, load: float, rng: np.random.Generator) -> pd.DataFrame:
    """Motor log at 20 Hz: currents grow with the surface load and with acceleration."""
    n = int(seconds * 20)
    t = start + np.arange(n) / 20
    command = np.repeat(rng.uniform(-0.2, 0.6, size=(n // 40 + 1, 2)), 40, axis=0)[:n]
    command[:10] = 0.0  # the robot starts at rest
    speed = command + rng.normal(0, 0.01, size=(n, 2))
    current = 0.4 + load * np.abs(speed) + np.abs(np.gradient(speed, axis=0)) * 8 + rng.normal(0, 0.05, (n, 2))
    return pd.DataFrame(
        {
            "t_ms": np.round(t * 1000).astype(np.int64),
            "I_left": np.abs(current[:, 0]),
            "I_right": np.abs(current[:, 1]),
            "v_left": speed[:, 0],
            "v_right": speed[:, 1],
        }
    )


def imu_frame(start: float, seconds: float, vibration: float, rng: np.random.Generator) -> pd.DataFrame:
    """IMU log at 50 Hz with a few milliseconds of timestamp jitter."""
    n = int(seconds * 50)
    t = start + np.arange(n) / 50 + rng.uniform(-0.002, 0.002, size=n)
    acc = rng.normal(0, vibration, size=(n, 3))
    acc[:, 2] += 9.81  # gravity
    gyro = rng.normal(0, vibration / 5, size=(n, 3))
    return pd.DataFrame(
        {
            "stamp": np.round(t, 4),
            "acc_x": acc[:, 0],
            "acc_y": acc[:, 1],
            "acc_z": acc[:, 2],
            "gyro_x": gyro[:, 0],
            "gyro_y": gyro[:, 1],
            "gyro_z": gyro[:, 2],
        }
    )


def write_logs(root: Path, runs: int = 4, seconds: float = 60.0, seed: int = 0) -> Path:
    """Write `runs` runs of `seconds` per surface under `root`; return `root`."""
    rng = np.random.default_rng(seed)
    for surface, (load, vibration) in SURFACES.items():
        for index in range(runs):
            folder = root / surface / f"2024-05-0{1 + index % 9}_{index}"
            folder.mkdir(parents=True, exist_ok=True)
            start = START + 3600 * index + rng.uniform(0, 60)
            motors_frame(start, seconds, load, rng).to_csv(folder / "motors.csv", index=False)
            imu_frame(start - 0.3, seconds + 0.6, vibration, rng).to_csv(folder / "imu.csv", index=False)
    return root


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", type=Path, default=Path(__file__).parent / "logs", help="output folder")
    parser.add_argument("--runs", type=int, default=4, help="runs per surface")
    parser.add_argument("--seconds", type=float, default=60.0, help="duration of each run")
    args = parser.parse_args()
    print(f"wrote {write_logs(args.out, args.runs, args.seconds)}")


if __name__ == "__main__":
    main()
