"""The demo simulator: byte-identical files per seed, log formats and rates, and its physics."""

import numpy as np
import pandas as pd
import pytest

from surfclass.datasets.simulator import (
    IMU_RATE,
    MOTOR_RATE,
    SURFACES,
    Conditions,
    Segment,
    simulate_run,
    write_demo_logs,
)
from surfclass.errors import ConfigError

NOMINAL = Conditions()


def drive(surface: str, segments: list[Segment], seconds: float, seed: int = 0) -> tuple[pd.DataFrame, pd.DataFrame]:
    """One run of the nominal robot on `surface`."""
    return simulate_run(SURFACES[surface], segments, NOMINAL, np.random.default_rng(seed), seconds)


def steady(frame: pd.DataFrame, start: float) -> pd.DataFrame:
    return frame[frame["time"] >= start]


def test_same_seed_gives_identical_bytes_and_another_seed_different_ones(tmp_path):
    first = write_demo_logs(tmp_path / "a", seed=0, runs_per_surface=1, seconds=8.0)
    again = write_demo_logs(tmp_path / "b", seed=0, runs_per_surface=1, seconds=8.0)
    other = write_demo_logs(tmp_path / "c", seed=1, runs_per_surface=1, seconds=8.0)
    assert len(first) == 2 * len(SURFACES)
    for a, b, c in zip(first, again, other, strict=True):
        assert a.relative_to(tmp_path / "a") == b.relative_to(tmp_path / "b") == c.relative_to(tmp_path / "c")
        assert a.read_bytes() == b.read_bytes()
        assert a.read_bytes() != c.read_bytes()
    assert not [p for p in (tmp_path / "a").rglob("*") if p.name.startswith(".")]  # no temporary files left


def test_more_runs_leave_the_first_ones_unchanged(tmp_path):
    few = write_demo_logs(tmp_path / "few", runs_per_surface=1, seconds=8.0)
    more = write_demo_logs(tmp_path / "more", runs_per_surface=2, seconds=8.0)
    assert {p.relative_to(tmp_path / "few") for p in few} < {p.relative_to(tmp_path / "more") for p in more}
    for path in few:
        assert path.read_bytes() == (tmp_path / "more" / path.relative_to(tmp_path / "few")).read_bytes()


def test_layout_columns_and_rates(tmp_path):
    written = write_demo_logs(tmp_path, runs_per_surface=2, seconds=6.0)
    assert sorted(p.relative_to(tmp_path).as_posix() for p in written) == sorted(
        f"{s}/{stream}_{i:02d}.csv" for s in SURFACES for stream in ("motors", "imu") for i in range(2)
    )
    motors = pd.read_csv(tmp_path / "gravel" / "motors_01.csv")
    imu = pd.read_csv(tmp_path / "gravel" / "imu_01.csv")
    assert list(motors.columns) == ["time", "curL", "curR", "velL", "velR"]
    assert list(imu.columns) == ["time", "wx", "wy", "wz", "ax", "ay", "az"]
    assert len(motors) == 6 * MOTOR_RATE + 1 and len(imu) == 6 * IMU_RATE + 1
    np.testing.assert_allclose(np.diff(motors["time"]), 1 / MOTOR_RATE, atol=1e-9)
    np.testing.assert_allclose(np.diff(imu["time"]), 1 / IMU_RATE, atol=1e-9)
    assert motors["time"].iloc[0] == imu["time"].iloc[0] == 0.0
    assert (motors[["curL", "curR"]] >= 0).all().all()  # currents are logged as magnitudes
    for path in written:
        assert pd.read_csv(path).notna().all().all(), path
    assert imu["az"].mean() == pytest.approx(9.81, abs=0.05)  # gravity


def test_current_grows_with_rolling_resistance_at_the_same_speed():
    straight = [Segment(1.0, 0.0, 0.0), Segment(10.0, 0.8, 0.0)]
    current = {}
    for name in SURFACES:
        motors, _ = drive(name, straight, 10.0)
        current[name] = steady(motors, 5.0)[["curL", "curR"]].to_numpy().mean()
    by_resistance = sorted(SURFACES, key=lambda name: SURFACES[name].rolling_resistance)
    assert [current[name] for name in by_resistance] == sorted(current.values())
    assert current["snow"] > 3 * current["asphalt"]


def test_turning_costs_current_and_follows_the_commanded_yaw_rate():
    curve = [Segment(1.0, 0.0, 0.0), Segment(10.0, 0.6, 0.4)]
    motors, imu = drive("asphalt", curve, 10.0)
    straight, _ = drive("asphalt", [Segment(1.0, 0.0, 0.0), Segment(10.0, 0.6, 0.0)], 10.0)
    turning, imu = steady(motors, 5.0), steady(imu, 5.0)
    assert imu["wz"].mean() == pytest.approx(0.4, abs=0.01)
    assert (turning["velR"] > turning["velL"]).all()  # a left turn: the right side runs faster
    assert turning["curR"].mean() > 2 * steady(straight, 5.0)["curR"].mean()
    assert imu["ay"].mean() == pytest.approx(0.6 * 0.4, abs=0.05)  # centripetal acceleration v·ω


def test_wheels_slip_more_on_snow_than_on_asphalt():
    straight = [Segment(1.0, 0.0, 0.0), Segment(10.0, 1.0, 0.0)]
    wheel = {name: steady(drive(name, straight, 10.0)[0], 5.0)["velL"].mean() for name in ("asphalt", "snow")}
    assert wheel["asphalt"] == pytest.approx(1 / (1 - SURFACES["asphalt"].slip), abs=0.01)
    assert wheel["snow"] == pytest.approx(1 / (1 - SURFACES["snow"].slip), abs=0.01)


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_vibration_lies_in_the_surface_band_and_grows_with_speed(name):
    def vertical_power(speed: float) -> np.ndarray:
        _, imu = drive(name, [Segment(1.0, 0.0, 0.0), Segment(20.0, speed, 0.0)], 20.0)
        az = steady(imu, 4.0)["az"].to_numpy()
        return np.abs(np.fft.rfft(az - az.mean())) ** 2

    power = vertical_power(1.0)
    frequency = np.fft.rfftfreq(2 * len(power) - 1, 1 / IMU_RATE)
    low, high = SURFACES[name].band
    in_band = (frequency >= low) & (frequency <= high)
    assert power[in_band].sum() > 0.6 * power.sum()
    assert low <= frequency[np.argmax(power)] <= high
    assert power[in_band].sum() > 3 * vertical_power(0.5)[in_band].sum()  # amplitude ∝ speed: power ∝ speed²


def test_a_plan_shorter_than_the_run_is_refused():
    with pytest.raises(ConfigError, match="drive plan covers 500 simulation steps"):
        drive("grass", [Segment(5.0, 0.5, 0.0)], 10.0)
