"""The fast per-motor Kalman filter against a direct textbook implementation (docs/DATASETS.md §2.4)."""

from __future__ import annotations

import numpy as np
import pytest

from surfclass.datasets import get_dataset
from surfclass.datasets.sources.belyaev_kushnarev import motor_models
from surfclass.errors import ConfigError
from surfclass.features.kalman import RESET_COVARIANCE, MotorModel, gain_schedule, kalman_filter

MODELS = motor_models(get_dataset("belyaev-kushnarev"))


def textbook_kalman(
    model: MotorModel, setpoint: np.ndarray, current: np.ndarray, speed: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Row by row: reset on a setpoint change, predict, correct with the matrices as written in §2.4."""
    x = np.zeros(3)
    P = model.reset_covariance.copy()
    out_current, out_speed = np.empty(len(setpoint)), np.empty(len(setpoint))
    for t, u in enumerate(setpoint):
        if t == 0 or u != setpoint[t - 1]:
            x = np.zeros(3)
            P = model.reset_covariance.copy()
        x_pred = model.F @ x + model.G * u
        P_pred = model.F @ P @ model.F.T + model.Q
        S = model.H @ P_pred @ model.H.T + model.R
        K = P_pred @ model.H.T @ np.linalg.inv(S)
        z = np.array([current[t] * np.sign(speed[t]), speed[t]])
        x = x_pred + K @ (z - model.H @ x_pred)
        P = (np.eye(3) - K @ model.H) @ P_pred
        out_current[t], out_speed[t] = abs(x[0]), x[1]
    return out_current, out_speed


def signals(seed: int, lengths: list[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Piecewise-constant setpoints (segments of the given lengths), noisy speeds with exact zeros, currents ≥ 0."""
    rng = np.random.default_rng(seed)
    levels = rng.uniform(-300.0, 300.0, len(lengths))
    levels[1] = 0.0
    setpoint = np.repeat(levels, lengths)
    rows = len(setpoint)
    speed = np.where(setpoint == 0, 0.0, 0.95 * setpoint + rng.normal(0.0, 3.0, rows))
    speed[rng.random(rows) < 0.05] = 0.0
    current = np.abs(rng.normal(0.5, 0.2, rows))
    return setpoint, current, speed


# one long segment (past the gain's fixed point), single-row segments, typical 60–120-row runs
LENGTHS = [400, 90, 1, 1, 1, 75, 120, 2, 60, 250, 1]


@pytest.mark.parametrize("motor", [0, 1, 2])
def test_matches_textbook_implementation(motor: int) -> None:
    setpoint, current, speed = signals(motor, LENGTHS)
    fast = kalman_filter(MODELS[motor], setpoint, current, speed)
    slow = textbook_kalman(MODELS[motor], setpoint, current, speed)
    np.testing.assert_allclose(fast[0], slow[0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(fast[1], slow[1], rtol=0, atol=1e-9)


def test_every_setpoint_change_resets_to_a_fresh_filter() -> None:
    setpoint, current, speed = signals(3, LENGTHS)
    whole = kalman_filter(MODELS[0], setpoint, current, speed)
    changes = np.flatnonzero(setpoint[1:] != setpoint[:-1]) + 1
    assert len(changes) == len(LENGTHS) - 1
    for start in changes:
        fresh = kalman_filter(MODELS[0], setpoint[start:], current[start:], speed[start:])
        np.testing.assert_allclose(whole[0][start:], fresh[0], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(whole[1][start:], fresh[1], rtol=1e-12, atol=1e-12)


def test_no_reset_without_a_change() -> None:
    """Rows after an unchanged setpoint carry the filter state: restarting there gives other values."""
    setpoint, current, speed = signals(4, [200, 100])
    whole = kalman_filter(MODELS[1], setpoint, current, speed)
    restarted = kalman_filter(MODELS[1], setpoint[50:], current[50:], speed[50:])
    assert not np.allclose(whole[1][50:200], restarted[1][:150])


def test_setpoint_compared_exactly() -> None:
    """A one-ulp change of the setpoint resets: the output after it restarts (equals a fresh filter's)."""
    rows = 40
    setpoint = np.full(rows, 120.0)
    setpoint[20:] = np.nextafter(120.0, 200.0)
    current = np.full(rows, 0.4)
    speed = np.full(rows, 114.0)
    whole = kalman_filter(MODELS[2], setpoint, current, speed)
    fresh = kalman_filter(MODELS[2], setpoint[20:], current[20:], speed[20:])
    np.testing.assert_allclose(whole[1][20:], fresh[1], rtol=1e-12)
    unchanged = kalman_filter(MODELS[2], np.full(rows, 120.0), current, speed)
    assert not np.allclose(whole[1][20:], unchanged[1][20:], rtol=1e-9)
    np.testing.assert_allclose(whole[1], textbook_kalman(MODELS[2], setpoint, current, speed)[1], rtol=0, atol=1e-9)


def test_zero_speed_rows_measure_zero_current() -> None:
    """sign(0) = 0: at rest the current measurement is 0 whatever m{i}cur says, as in the textbook filter."""
    rows = 30
    setpoint = np.zeros(rows)
    speed = np.zeros(rows)
    with_current = kalman_filter(MODELS[0], setpoint, np.full(rows, 0.8), speed)
    without_current = kalman_filter(MODELS[0], setpoint, np.zeros(rows), speed)
    np.testing.assert_array_equal(with_current[0], without_current[0])
    np.testing.assert_array_equal(with_current[0], 0.0)
    np.testing.assert_array_equal(with_current[1], 0.0)


def test_first_row_is_one_correction_from_zero_state() -> None:
    model = MODELS[0]
    u, current, speed = 150.0, 0.6, -140.0
    P_pred = model.F @ RESET_COVARIANCE @ model.F.T + model.Q
    K = P_pred @ model.H.T @ np.linalg.inv(model.H @ P_pred @ model.H.T + model.R)
    x_pred = model.G * u
    x = x_pred + K @ (np.array([-current, speed]) - model.H @ x_pred)
    out = kalman_filter(model, [u], [current], [speed])
    np.testing.assert_allclose([out[0][0], out[1][0]], [abs(x[0]), x[1]], rtol=1e-12)


def test_gain_schedule_stops_at_its_fixed_point() -> None:
    schedule = gain_schedule(MODELS[0], 10_000)
    assert 1 < len(schedule.K) < 1_000
    assert gain_schedule(MODELS[0], 3).K.shape == (3, 3, 2)


def test_empty_and_mismatched_inputs() -> None:
    empty = kalman_filter(MODELS[0], [], [], [])
    assert empty[0].shape == empty[1].shape == (0,)
    with pytest.raises(ValueError, match="1-D of one length"):
        kalman_filter(MODELS[0], [1.0, 2.0], [0.1], [1.0, 2.0])


def test_model_shapes_are_checked() -> None:
    raw = {"F": np.eye(3), "G": np.zeros(3), "H": np.eye(3)[:2], "Q": np.eye(3), "R": np.eye(2)}
    model = MotorModel.from_mapping(raw)
    assert model.F.dtype == np.float64 and not model.F.flags.writeable
    np.testing.assert_array_equal(model.reset_covariance, np.diag([9.0, 90000.0, 0.04]))
    with pytest.raises(ConfigError, match=r"G must have shape \(3,\)"):
        MotorModel.from_mapping({**raw, "G": np.zeros(2)})
    with pytest.raises(ConfigError, match="lacks Q"):
        MotorModel.from_mapping({k: v for k, v in raw.items() if k != "Q"})
