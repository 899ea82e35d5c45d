"""Energy features: motor voltage, the energy coefficient Ke1, power, side means and yaw rate.

Formulas follow the paper (eq. 1 and 2) and the dataset notes; each function is a plain NumPy
computation over rows so that it applies to any robot with the same kind of signals.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def motor_voltage(current: ArrayLike, shaft_speed: ArrayLike, resistance: float, back_emf: float) -> NDArray:
    """Armature voltage of a DC motor, U = I·R·sign(ω) + Ke·ω.

    `current` is the measured magnitude (A), `shaft_speed` the signed motor shaft speed (rad/s).
    A motor at rest (ω = 0) gets U = 0, as sign(0) = 0.
    """
    current = np.asarray(current, dtype=np.float64)
    shaft_speed = np.asarray(shaft_speed, dtype=np.float64)
    return current * resistance * np.sign(shaft_speed) + back_emf * shaft_speed


def ke1(currents: ArrayLike, voltages: ArrayLike, no_load_current: float) -> NDArray:
    """Energy coefficient Ke = Σ|U_i·I_i| / Σ|U_i·I_nl| over the motors (paper eq. 1).

    `currents` and `voltages` have shape (rows, motors). Where every voltage is zero (all motors at
    rest) the ratio is 0/0; its equal-weight limit, mean(|I_i|) / I_nl, is used there.
    """
    current = np.abs(np.asarray(currents, dtype=np.float64))
    voltage = np.abs(np.asarray(voltages, dtype=np.float64))
    if current.shape != voltage.shape or current.ndim != 2:
        raise ValueError(f"currents and voltages must both be (rows, motors); got {current.shape} and {voltage.shape}")
    weight = voltage.sum(axis=1)
    weighted = (voltage * current).sum(axis=1)
    at_rest = weight == 0
    safe_weight = np.where(at_rest, 1.0, weight)
    return np.where(at_rest, current.mean(axis=1), weighted / safe_weight) / no_load_current


def electrical_power(current: ArrayLike, voltage: ArrayLike) -> NDArray:
    """Electrical power magnitude per motor, |U|·|I| (W)."""
    return np.abs(np.asarray(current, dtype=np.float64)) * np.abs(np.asarray(voltage, dtype=np.float64))


def mechanical_power(torque: ArrayLike, angular_speed: ArrayLike) -> NDArray:
    """Estimated power P = τ·ω (paper eq. 2)."""
    return np.asarray(torque, dtype=np.float64) * np.asarray(angular_speed, dtype=np.float64)


def side_mean(values: ArrayLike, wheels: list[int]) -> NDArray:
    """Row-wise mean over the given wheel columns (0-based indices into `values`' last axis)."""
    values = np.asarray(values, dtype=np.float64)
    return values[:, wheels].mean(axis=1)


def yaw_rate(left_speed: ArrayLike, right_speed: ArrayLike, track: float) -> NDArray:
    """Differential-drive yaw rate ω_z = (v_R − v_L) / B, B the (effective) track width."""
    left = np.asarray(left_speed, dtype=np.float64)
    right = np.asarray(right_speed, dtype=np.float64)
    return (right - left) / track
