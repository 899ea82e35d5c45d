"""Per-window summary features of each channel: moments, order statistics, last value and band energies."""

from __future__ import annotations

from collections.abc import Sequence
from itertools import pairwise

import numpy as np
from numpy.typing import NDArray

#: quantiles of each channel within a window
QUANTILES = (0.1, 0.25, 0.5, 0.75, 0.9)


def band_edges(seq_len: int, bands: int) -> list[tuple[int, int]]:
    """rfft bin ranges [lo, hi) of `bands` equal-width frequency bands from the first bin above DC to Nyquist.

    Bands that would hold no bin (short windows) are left out.
    """
    edges = np.unique(np.linspace(1, seq_len // 2 + 1, bands + 1).round().astype(int))
    return list(pairwise(edges.tolist()))


def statistic_names(bands: Sequence[tuple[int, int]], quantiles: Sequence[float] = QUANTILES) -> list[str]:
    """Names of the statistics computed per channel, in feature order."""
    order = [f"q{round(q * 100):02d}" for q in quantiles]
    return ["mean", "std", "min", "max", *order, "last", *(f"band{k}" for k in range(len(bands)))]


def feature_names(
    columns: Sequence[str], bands: Sequence[tuple[int, int]], quantiles: Sequence[float] = QUANTILES
) -> list[str]:
    """`<channel>_<statistic>` for every feature, channel by channel."""
    return [f"{column}_{stat}" for column in columns for stat in statistic_names(bands, quantiles)]


def summary_features(
    windows: NDArray, bands: Sequence[tuple[int, int]], quantiles: Sequence[float] = QUANTILES
) -> NDArray:
    """Features (batch, channels × statistics) of windows (batch, seq_len, channels), in float64.

    Per channel: mean, standard deviation, minimum, maximum, the `quantiles` (linear interpolation),
    the last value, and the energy Σ|X_k|² / seq_len of the window's rfft X in each band of bins.
    """
    x = np.asarray(windows, dtype=np.float64)
    power = np.abs(np.fft.rfft(x, axis=1)) ** 2 / x.shape[1]
    stats = [
        x.mean(axis=1),
        x.std(axis=1),
        x.min(axis=1),
        x.max(axis=1),
        *np.quantile(x, quantiles, axis=1),
        x[:, -1],
        *(power[:, lo:hi].sum(axis=1) for lo, hi in bands),
    ]
    return np.stack(stats, axis=2).reshape(len(x), -1)
