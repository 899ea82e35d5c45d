"""Sampling rates measured from timestamps, and whether they match a declared rate."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

#: by default a stream's measured rate must lie within this factor of its declared rate: wide enough for
#: jitter and dropped samples, narrow enough to catch times in the wrong unit or data of another sensor rate
RATE_FACTOR = 2.0


def median_step(time: ArrayLike) -> float | None:
    """The median step (s) between consecutive timestamps; None for fewer than two."""
    time = np.asarray(time, dtype=np.float64)
    return float(np.median(np.diff(time))) if len(time) >= 2 else None


def rate_matches(step: float | None, rate: float, low: float = 1 / RATE_FACTOR, high: float = RATE_FACTOR) -> bool:
    """Whether a median time step (s) gives a rate within `low`..`high` times `rate` (Hz); no step passes."""
    return step is None or (step > 0 and low <= 1.0 / (step * rate) <= high)


def rate_text(step: float | None) -> str:
    """A median step and the rate it gives, for messages."""
    if step is None:
        return "no rate (fewer than two samples)"
    return f"median time step {step:.6g} s ({1.0 / step:.4g} Hz)" if step > 0 else f"median time step {step:.6g} s"
