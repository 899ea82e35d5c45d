"""Small synthetic folders in exactly the BorealTC layout and format, for loader and error tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

CLASSES = ["ASPHALT", "FLOORING", "ICE", "SANDY_LOAM", "SNOW"]


def pro_frame(seconds: float, rng: np.random.Generator, surface: int = 0) -> pd.DataFrame:
    n = int(seconds * 6.5)
    vel = np.round(rng.uniform(-0.5, 0.8, size=(n, 2)) * 127) / 127
    vel[: max(1, n // 10)] = 0.0  # the robot starts at rest (0/0 rule of Ke1)
    current = np.abs(rng.normal(3.0 + surface, 1.0, size=(n, 2))) + 0.59  # harder surfaces draw more current
    return pd.DataFrame(
        {"time": np.arange(n) / 6.5, "curL": current[:, 0], "curR": current[:, 1], "velL": vel[:, 0], "velR": vel[:, 1]}
    )


def imu_frame(seconds: float, rng: np.random.Generator, surface: int = 0) -> pd.DataFrame:
    n = int(seconds * 100)
    values = rng.normal(0, 1 + 0.3 * surface, size=(n, 6))  # rougher surfaces vibrate more
    values[:, 5] += 9.81
    frame = pd.DataFrame(values, columns=["wx", "wy", "wz", "ax", "ay", "az"])
    frame.insert(0, "time", np.arange(n) / 100)
    return frame


def write_borealtc_fixture(
    root: Path, runs_per_class: int = 3, seconds: float = 30.0, seed: int = 0, with_mixed: bool = True
) -> Path:
    """Write `<root>/<CLASS>/pro_XX.csv` + `imu_XX.csv` for the five classes (and a MIXED run)."""
    rng = np.random.default_rng(seed)
    for surface, name in enumerate(CLASSES):
        folder = root / name
        folder.mkdir(parents=True, exist_ok=True)
        for index in range(runs_per_class):
            pro_frame(seconds, rng, surface).to_csv(folder / f"pro_{index:02d}.csv", index=False)
            imu_frame(seconds + 0.7, rng, surface).to_csv(folder / f"imu_{index:02d}.csv", index=False)
    if with_mixed:
        (root / "MIXED").mkdir(exist_ok=True)
        mixed = pro_frame(seconds, rng)
        mixed["terrain"] = "SNOW"
        mixed.to_csv(root / "MIXED" / "pro_00.csv", index=False)
    (root / "README.md").write_text("fixture\n")
    return root


def prepared_borealtc_fixture(root: Path, runs_per_class: int = 3, seconds: float = 40.0) -> Path:
    """The fixture written under `root/src` and prepared into `root/work`; returns the work directory."""
    from surfclass.datasets.store import prepare

    source = write_borealtc_fixture(root / "src", runs_per_class=runs_per_class, seconds=seconds)
    prepare("borealtc", source=source, workdir=root / "work", progress=False)
    return root / "work"
