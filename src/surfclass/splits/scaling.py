"""Per-channel standardisation fitted on training rows only."""

from __future__ import annotations

from typing import Any

import numpy as np
from sklearn.preprocessing import StandardScaler


def fit_scaler(data: np.ndarray, rows: np.ndarray) -> StandardScaler:
    """A StandardScaler fitted on `data[rows]` (the training rows) alone."""
    if len(rows) == 0:
        raise ValueError("cannot fit a scaler on zero training rows")
    return StandardScaler().fit(data[rows].astype(np.float64))


def scale(scaler: StandardScaler, data: np.ndarray) -> np.ndarray:
    """Apply a fitted scaler; returns a C-contiguous float32 array."""
    return np.ascontiguousarray(scaler.transform(data.astype(np.float64)), dtype=np.float32)


def scaler_to_dict(scaler: StandardScaler, columns: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """Scaler statistics as plain JSON data (never pickled)."""
    return {"columns": list(columns), "mean": scaler.mean_.tolist(), "scale": scaler.scale_.tolist()}


def scaler_from_dict(raw: dict[str, Any]) -> StandardScaler:
    scaler = StandardScaler()
    scaler.mean_ = np.asarray(raw["mean"], dtype=np.float64)
    scaler.scale_ = np.asarray(raw["scale"], dtype=np.float64)
    scaler.var_ = scaler.scale_**2
    scaler.n_features_in_ = len(scaler.mean_)
    return scaler
