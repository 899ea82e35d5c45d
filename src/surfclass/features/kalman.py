"""Per-motor Kalman filter of the Belyaev–Kushnarev dataset code (current, speed and a load term).

State x = [signed current, speed, load term], control u = commanded speed, measurement
z = [current·sign(speed), speed]. Each step predicts (x⁻ = F x + G u, P⁻ = F P Fᵀ + Q) and corrects
(K = P⁻ Hᵀ (H P⁻ Hᵀ + R)⁻¹, x = x⁻ + K (z − H x⁻), P = (I − K H) P⁻). Before a step whose setpoint
differs (exact float comparison) from the previous one — and before the first step — the filter
resets to x = 0, P = P₀.

The covariance, and so the gain, depends only on the number of steps since the last reset. The
filter therefore computes the gain schedule once (until it reaches its fixed point) and runs the
state recursion for all constant-setpoint segments at once, one NumPy step per position in a segment.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from surfclass.errors import ConfigError

#: P₀ after a reset: diag(9, 90000, 0.04) ([EB] python/utils/kalman_filter.py)
RESET_COVARIANCE = np.diag([9.0, 90000.0, 0.04])

SHAPES = {"F": (3, 3), "G": (3,), "H": (2, 3), "Q": (3, 3), "R": (2, 2), "reset_covariance": (3, 3)}


@dataclass(frozen=True)
class MotorModel:
    """Discrete linear model of one motor: x' = F x + G u + w (cov Q), z = H x + v (cov R).

    All matrices are float64; `reset_covariance` is the state covariance P₀ set on every reset.
    """

    F: NDArray
    G: NDArray
    H: NDArray
    Q: NDArray
    R: NDArray
    reset_covariance: NDArray = field(default_factory=RESET_COVARIANCE.copy)

    def __post_init__(self) -> None:
        for name, shape in SHAPES.items():
            value = np.array(getattr(self, name), dtype=np.float64)
            if value.shape != shape:
                raise ConfigError(f"motor model {name} must have shape {shape}; got {value.shape}")
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @classmethod
    def from_mapping(cls, raw: dict[str, Any], reset_covariance: ArrayLike | None = None) -> MotorModel:
        """A model from a mapping with keys F, G, H, Q, R (nested lists); P₀ defaults to RESET_COVARIANCE."""
        missing = [k for k in ("F", "G", "H", "Q", "R") if k not in raw]
        if missing:
            raise ConfigError(f"motor model lacks {', '.join(missing)}")
        covariance = RESET_COVARIANCE if reset_covariance is None else reset_covariance
        return cls(F=raw["F"], G=raw["G"], H=raw["H"], Q=raw["Q"], R=raw["R"], reset_covariance=covariance)


@dataclass(frozen=True)
class GainSchedule:
    """Per step since a reset: x_k = M_k x_{k−1} + B_k u + K_k z_k, the last entry holding from then on."""

    M: NDArray  # (steps, 3, 3) = (I − K_k H) F
    B: NDArray  # (steps, 3)    = (I − K_k H) G
    K: NDArray  # (steps, 3, 2)


def gain_schedule(model: MotorModel, steps: int) -> GainSchedule:
    """Gains of the first `steps` steps after a reset, stopping early once the covariance stops changing."""
    identity = np.eye(3)
    covariance = model.reset_covariance
    M, B, K = [], [], []
    for _ in range(steps):
        predicted = model.F @ covariance @ model.F.T + model.Q
        innovation = model.H @ predicted @ model.H.T + model.R
        gain = np.linalg.solve(innovation, model.H @ predicted).T  # P⁻ Hᵀ S⁻¹ (S symmetric)
        correction = identity - gain @ model.H
        M.append(correction @ model.F)
        B.append(correction @ model.G)
        K.append(gain)
        updated = correction @ predicted
        if np.allclose(updated, covariance, rtol=1e-15, atol=0.0):
            break
        covariance = updated
    return GainSchedule(M=np.array(M), B=np.array(B), K=np.array(K))


def kalman_filter(
    model: MotorModel, setpoint: ArrayLike, current: ArrayLike, speed: ArrayLike
) -> tuple[NDArray, NDArray]:
    """Filter one motor's rows in order; returns (|x₀|, x₁) after each correction: current and speed.

    `current` is the measured magnitude (signed by sign(speed) for the measurement), `speed` the
    signed measured speed and `setpoint` the commanded speed (the control input).
    """
    u = np.asarray(setpoint, dtype=np.float64)
    current = np.asarray(current, dtype=np.float64)
    speed = np.asarray(speed, dtype=np.float64)
    if not (u.ndim == 1 and u.shape == current.shape == speed.shape):
        raise ValueError(
            f"setpoint, current and speed must be 1-D of one length; got {u.shape}, {current.shape}, {speed.shape}"
        )
    rows = len(u)
    if rows == 0:
        return np.empty(0), np.empty(0)
    z = np.stack([current * np.sign(speed), speed], axis=1)
    reset = np.ones(rows, dtype=bool)
    reset[1:] = u[1:] != u[:-1]
    starts = np.flatnonzero(reset)
    lengths = np.diff(np.append(starts, rows))
    order = np.argsort(-lengths, kind="stable")  # longest segment first: active segments are a prefix
    starts, lengths = starts[order], lengths[order]
    active = np.searchsorted(-lengths, -np.arange(lengths[0]), side="left")  # segments longer than k
    schedule = gain_schedule(model, int(lengths[0]))
    last = len(schedule.K) - 1
    segment_u = u[starts][:, None]
    x = np.zeros((len(starts), 3))
    out = np.empty((rows, 3))
    for k, n in enumerate(active):
        j = min(k, last)
        at = starts[:n] + k
        x[:n] = x[:n] @ schedule.M[j].T + segment_u[:n] * schedule.B[j] + z[at] @ schedule.K[j].T
        out[at] = x[:n]
    return np.abs(out[:, 0]), out[:, 1]
