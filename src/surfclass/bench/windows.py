"""Window benchmark: on-demand gathering vs the usual way, which materialises every window.

The usual way is what published sequence-classification code does: per chunk, copy every window out of a
float64 DataFrame into one array, then iterate a shuffling DataLoader over a tensor dataset of all of them.
"""

from __future__ import annotations

import statistics
import time
import tracemalloc
from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np
import pandas as pd

from surfclass.datasets.store import PreparedDataset, prepare
from surfclass.splits import SplitConfig, make_split
from surfclass.splits.scaling import fit_scaler, scale
from surfclass.windows import WindowSet


def naive_windows(
    data: np.ndarray, labels: np.ndarray, segments: np.ndarray, seq_len: int, stride: int = 1
) -> tuple[np.ndarray, np.ndarray]:
    """Reference: a plain Python loop that copies every window (the slow way the WindowSet avoids)."""
    windows, window_labels = [], []
    for start, stop in segments:
        for s in range(start, stop - seq_len + 1, stride):
            windows.append(data[s : s + seq_len].copy())
            window_labels.append(labels[s + seq_len - 1])
    if not windows:
        return np.empty((0, seq_len, data.shape[1]), dtype=data.dtype), np.empty(0, dtype=np.int64)
    return np.stack(windows), np.asarray(window_labels, dtype=np.int64)


def iterate_windows(data, labels, segments, seq_len: int, batch_size: int, seed: int) -> int:
    """Build a WindowSet and gather all its windows in shuffled batches; returns the window count."""
    total = 0
    for x, _ in WindowSet(data, labels, segments, seq_len).batches(batch_size, shuffle=True, seed=seed):
        total += x.shape[0]
    return total


def frame_windows(
    frame: pd.DataFrame, labels: np.ndarray, segments: np.ndarray, seq_len: int
) -> tuple[np.ndarray, np.ndarray]:
    """Every window of every segment copied out of a float64 DataFrame, chunk by chunk, into one float64
    array (the usual way)."""
    counts = np.maximum(segments[:, 1] - segments[:, 0] - seq_len + 1, 0)
    windows = np.empty((counts.sum(), seq_len, frame.shape[1]), dtype=np.float64)
    window_labels = np.empty(counts.sum(), dtype=np.int64)
    filled = 0
    for (start, stop), count in zip(segments, counts, strict=True):
        values = frame.iloc[start:stop].to_numpy(dtype=np.float64)
        for s in range(count):
            windows[filled + s] = values[s : s + seq_len]
        window_labels[filled : filled + count] = labels[start + seq_len - 1 : stop]
        filled += count
    return windows, window_labels


def iterate_naive(frame: pd.DataFrame, labels, segments, seq_len: int, batch_size: int, seed: int) -> int:
    """Copy all windows out of the DataFrame, then iterate a shuffling DataLoader over them as float64
    tensors, each batch cast to float32 for a model; returns the window count."""
    import torch
    from torch.utils.data import DataLoader, TensorDataset

    x_all, y_all = frame_windows(frame, labels, segments, seq_len)
    dataset = TensorDataset(torch.from_numpy(x_all), torch.from_numpy(y_all))
    loader = DataLoader(dataset, batch_size=batch_size, shuffle=True, generator=torch.Generator().manual_seed(seed))
    return sum(x.float().shape[0] for x, _ in loader)


def measure(function: Callable[[], Any], repeats: int = 3) -> tuple[list[float], int, Any]:
    """CPU times (s) of `repeats` calls after one untimed warm-up call, and the peak traced memory (bytes)
    of one more call under tracemalloc (traced apart, so that tracing does not inflate the timings).

    CPU time rather than wall time, so that another job on the machine does not skew the comparison."""
    result = function()
    times = []
    for _ in range(repeats):
        began = time.process_time()
        function()
        times.append(time.process_time() - began)
    tracemalloc.start()
    function()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return times, peak, result


def bench_windows(
    prepared: PreparedDataset,
    feature_set: str = "set_6",
    seq_len: int = 80,
    chunk_seconds: tuple[float, ...] = (1.0, 10.0),
    batch_size: int = 4096,
    seed: int = 0,
    repeats: int = 3,
) -> list[dict[str, Any]]:
    """Build and iterate (shuffled batches) all training windows both ways; one result row per chunk length.

    `WindowSet` gathers float32 windows of the scaled array on demand; the naive side copies them out of a
    float64 DataFrame of the same data (`frame_windows`, `iterate_naive`). Each side is warmed up once and
    timed `repeats` times in CPU seconds: `*_s` is the fastest call, `*_median_s` the median.
    """
    view, spec = prepared.feature_view(feature_set)
    raw = view.array(spec.columns)
    results = []
    for seconds in chunk_seconds:
        split = make_split(prepared, view.name, SplitConfig(protocol="paper", chunk_seconds=seconds))
        segments = split.segments("train")
        data = scale(fit_scaler(raw, split.rows("train")), raw)

        args = (data, view.labels, segments, seq_len)
        frame_args = (pd.DataFrame(data.astype(np.float64), columns=spec.columns), view.labels, segments, seq_len)
        sides = {
            "build": partial(WindowSet, *args),
            "build_and_iterate": partial(iterate_windows, *args, batch_size, seed),
            "naive_build": partial(frame_windows, *frame_args),
            "naive_build_and_iterate": partial(iterate_naive, *frame_args, batch_size, seed),
        }
        row: dict[str, Any] = {}
        for name, function in sides.items():
            times, peak, _ = measure(function, repeats)
            row.update(
                {f"{name}_s": min(times), f"{name}_median_s": statistics.median(times), f"{name}_peak_mb": peak / 2**20}
            )
        windows = WindowSet(*args)
        assert iterate_windows(*args, batch_size, seed) == iterate_naive(*frame_args, batch_size, seed) == len(windows)
        results.append(
            {
                "dataset": prepared.name,
                "view": view.name,
                "feature_set": feature_set,
                "seq_len": seq_len,
                "chunk_seconds": seconds,
                "train_windows": len(windows),
                "batch_size": batch_size,
                "repeats": repeats,
                **row,
                "speedup_build": row["naive_build_s"] / row["build_s"],
                "speedup_build_and_iterate": row["naive_build_and_iterate_s"] / row["build_and_iterate_s"],
                "memory_ratio_build_and_iterate": row["naive_build_and_iterate_peak_mb"]
                / row["build_and_iterate_peak_mb"],
            }
        )
    return results


def bench_prepare(name: str, source: str | None, workdir: str) -> dict[str, Any]:
    """Wall time of a full (forced) `prepare`, then of the no-op re-run on unchanged inputs."""
    began = time.perf_counter()
    result = prepare(name, source=source, workdir=workdir, progress=False, force=True)
    first = time.perf_counter() - began
    began = time.perf_counter()
    repeat = prepare(name, source=source, workdir=workdir, progress=False)
    again = time.perf_counter() - began
    views = {v: r["rows"] for v, r in result.manifest["views"].items()}
    return {
        "dataset": name,
        "prepare_s": first,
        "rerun_unchanged_s": again,
        "rerun_status": repeat.status,
        "runs": len(result.manifest["runs"]),
        "rows": views,
    }
