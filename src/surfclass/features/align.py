"""Putting streams sampled at different times onto one time axis."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

ALIGN_METHODS = ("hold", "spline", "linear")


def zero_order_hold(source_time: NDArray, values: NDArray, target_time: NDArray) -> NDArray:
    """Causal alignment: each target time takes the last source sample at or before it.

    Target times before the first source sample take the first sample.
    """
    index = np.searchsorted(source_time, target_time, side="right") - 1
    return values[np.clip(index, 0, len(source_time) - 1)]


def linear(source_time: NDArray, values: NDArray, target_time: NDArray) -> NDArray:
    """Linear interpolation per column; end values are held outside the source range."""
    values = np.asarray(values, dtype=np.float64)
    columns = [np.interp(target_time, source_time, values[:, j]) for j in range(values.shape[1])]
    return np.stack(columns, axis=1) if columns else np.empty((len(target_time), 0))


def cubic_spline(source_time: NDArray, values: NDArray, target_time: NDArray) -> NDArray:
    """Cubic-spline interpolation per column (non-causal); clamped to the source time range."""
    if len(source_time) < 4:
        return linear(source_time, values, target_time)
    from scipy.interpolate import CubicSpline  # local: keeps `import surfclass` light

    spline = CubicSpline(source_time, np.asarray(values, dtype=np.float64), axis=0)
    return spline(np.clip(target_time, source_time[0], source_time[-1]))


def align(method: str, source_time: NDArray, values: NDArray, target_time: NDArray) -> NDArray:
    """Align `values` (rows, columns) sampled at `source_time` onto `target_time` with a named method."""
    if method == "hold":
        return zero_order_hold(source_time, values, target_time)
    if method == "spline":
        return cubic_spline(source_time, values, target_time)
    if method == "linear":
        return linear(source_time, values, target_time)
    raise ValueError(f"unknown alignment method {method!r}; expected one of {', '.join(ALIGN_METHODS)}")


def sample_points(time: NDArray, values: NDArray) -> tuple[NDArray, NDArray]:
    """Recover the samples of a forward-filled stream: the rows where its values change.

    The first row always counts. Rows sharing a timestamp keep the last of them.
    """
    changed = np.ones(len(time), dtype=bool)
    changed[1:] = np.any(values[1:] != values[:-1], axis=1)
    time, values = time[changed], values[changed]
    last_of_time = np.ones(len(time), dtype=bool)
    last_of_time[:-1] = time[1:] != time[:-1]
    return time[last_of_time], values[last_of_time]


def uniform_grid(duration: float, rate: float) -> NDArray:
    """Times 0, 1/rate, 2/rate, … up to and including `duration` (within rounding)."""
    count = int(np.floor(duration * rate + 1e-9)) + 1
    return np.arange(count, dtype=np.float64) / rate
