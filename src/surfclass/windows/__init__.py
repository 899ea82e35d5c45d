"""Windows over one contiguous array: rows [s, s+L) inside one segment, labelled by their last row.

A `WindowSet` stores only the start row of each window. Batches are gathered on demand from the
shared (rows, channels) array, so the memory of all windows is never allocated.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from surfclass.errors import ConfigError


def window_positions(segments: np.ndarray, seq_len: int, stride: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Segment index and rank inside its segment of every window of length `seq_len` with `stride`.

    A segment shorter than `seq_len` yields no window; a segment of n rows yields
    (n − seq_len) // stride + 1 windows, the first starting at the segment start.
    """
    if seq_len < 1 or stride < 1:
        raise ConfigError(f"seq_len and stride must be >= 1, got seq_len={seq_len}, stride={stride}")
    segments = np.asarray(segments, dtype=np.int64).reshape(-1, 2)
    lengths = segments[:, 1] - segments[:, 0]
    counts = np.where(lengths >= seq_len, (lengths - seq_len) // stride + 1, 0)
    segment = np.repeat(np.arange(len(segments)), counts)
    rank = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    return segment, rank


class WindowSet:
    """All windows of one role (e.g. train) over a shared data array.

    `data` is (rows, channels) float32; `labels` holds one class code per row. Window i covers
    rows [starts[i], starts[i] + seq_len) and is labelled by its last row; `segment[i]` is the index of the
    segment (a split's chunk) it lies in.
    """

    def __init__(
        self, data: np.ndarray, labels: np.ndarray, segments: np.ndarray, seq_len: int, stride: int = 1
    ) -> None:
        if data.ndim != 2:
            raise ConfigError(f"data must be (rows, channels), got shape {data.shape}")
        if len(labels) != len(data):
            raise ConfigError(f"labels ({len(labels)}) and data ({len(data)}) differ in length")
        self.data = np.ascontiguousarray(data)
        self.seq_len = int(seq_len)
        self.stride = int(stride)
        segments = np.asarray(segments, dtype=np.int64).reshape(-1, 2)
        self.segment, rank = window_positions(segments, self.seq_len, self.stride)
        self.starts = segments[self.segment, 0] + rank * self.stride
        self.labels = np.asarray(labels)[self.starts + self.seq_len - 1].astype(np.int64)
        self._offsets = np.arange(self.seq_len, dtype=np.int64)

    def __len__(self) -> int:
        return len(self.starts)

    @property
    def num_channels(self) -> int:
        return self.data.shape[1]

    def window(self, index: int) -> np.ndarray:
        """One window as a (seq_len, channels) view of the data (no copy)."""
        start = self.starts[index]
        return self.data[start : start + self.seq_len]

    def gather(self, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Windows `indices` as a (batch, seq_len, channels) array and their labels."""
        rows = self.starts[indices][:, None] + self._offsets
        return self.data[rows], self.labels[indices]

    def batches(
        self, batch_size: int, shuffle: bool = False, seed: int | None = None, drop_last: bool = False
    ) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """Iterate (x, y) batches; with `shuffle`, in a seeded random order."""
        order = np.random.default_rng(seed).permutation(len(self)) if shuffle else np.arange(len(self))
        return self.batches_of(order, batch_size, drop_last)

    def batches_of(
        self, indices: np.ndarray, batch_size: int, drop_last: bool = False
    ) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """Iterate (x, y) batches of the windows `indices`, in that order."""
        if batch_size < 1:
            raise ConfigError(f"batch_size must be >= 1, got {batch_size}")
        stop = len(indices) - (len(indices) % batch_size if drop_last else 0)
        for begin in range(0, stop, batch_size):
            yield self.gather(indices[begin : begin + batch_size])


class ResampledWindows:
    """Every `stride`-th window of each segment, from a random phase per segment drawn afresh at each
    shuffled pass: the cost of a strided epoch, and over the epochs every window of the role.

    A pass without shuffling (evaluation) takes phase 0, the fixed strided windows.
    """

    def __init__(self, data: np.ndarray, labels: np.ndarray, segments: np.ndarray, seq_len: int, stride: int) -> None:
        self.all = WindowSet(data, labels, segments, seq_len)
        self.seq_len = self.all.seq_len
        self.stride = int(stride)
        segments = np.asarray(segments, dtype=np.int64).reshape(-1, 2)
        self.num_segments = len(segments)
        self._segment, self._row = window_positions(segments, self.seq_len)
        self._fixed = self.sample(np.zeros(self.num_segments, dtype=np.int64))

    def __len__(self) -> int:
        """Windows of one pass at phase 0 (a random phase gives at most one fewer per segment)."""
        return len(self._fixed)

    @property
    def num_channels(self) -> int:
        return self.all.num_channels

    @property
    def labels(self) -> np.ndarray:
        """Labels of the phase-0 windows."""
        return self.all.labels[self._fixed]

    def sample(self, phases: np.ndarray) -> np.ndarray:
        """Indices into `all` of the windows whose row offset in their segment is phase + k·stride."""
        shifted = self._row - phases[self._segment]
        return np.flatnonzero((shifted >= 0) & (shifted % self.stride == 0))

    def batches(
        self, batch_size: int, shuffle: bool = False, seed: int | None = None, drop_last: bool = False
    ) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """Iterate (x, y) batches; with `shuffle`, of freshly phased windows in a seeded random order."""
        if not shuffle:
            return self.all.batches_of(self._fixed, batch_size, drop_last)
        rng = np.random.default_rng(seed)
        chosen = rng.permutation(self.sample(rng.integers(0, self.stride, self.num_segments)))
        return self.all.batches_of(chosen, batch_size, drop_last)


#: what the training loop iterates: a fixed window set or one resampled at each pass
Windows = WindowSet | ResampledWindows
