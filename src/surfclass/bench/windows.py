"""Window benchmark: on-demand gathering vs a naive loop that materialises every window."""

from __future__ import annotations

import statistics
import time
import tracemalloc
from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np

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


def iterate_naive(data, labels, segments, seq_len: int, batch_size: int, seed: int) -> int:
    """Materialise all windows, then gather them in the same shuffled batches; returns the window count."""
    x_all, y_all = naive_windows(data, labels, segments, seq_len)
    order = np.random.default_rng(seed).permutation(len(x_all))
    total = 0
    for begin in range(0, len(order), batch_size):
        picked = order[begin : begin + batch_size]
        x, _ = x_all[picked], y_all[picked]
        total += x.shape[0]
    return total


def measure(function: Callable[[], Any], repeats: int = 3) -> tuple[list[float], int, Any]:
    """Wall times (s) of `repeats` calls after one untimed warm-up call, and the peak traced memory (bytes)
    of one more call under tracemalloc (traced apart, so that tracing does not inflate the timings)."""
    result = function()
    times = []
    for _ in range(repeats):
        began = time.perf_counter()
        function()
        times.append(time.perf_counter() - began)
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

    Each side is warmed up once and timed `repeats` times: `*_s` is the fastest call, `*_median_s` the median.
    """
    view, spec = prepared.feature_view(feature_set)
    raw = view.array(spec.columns)
    results = []
    for seconds in chunk_seconds:
        split = make_split(prepared, view.name, SplitConfig(protocol="paper", chunk_seconds=seconds))
        segments = split.segments("train")
        data = scale(fit_scaler(raw, split.rows("train")), raw)

        args = (data, view.labels, segments, seq_len)
        sides = {
            "build": partial(WindowSet, *args),
            "build_and_iterate": partial(iterate_windows, *args, batch_size, seed),
            "naive_build": partial(naive_windows, *args),
            "naive_build_and_iterate": partial(iterate_naive, *args, batch_size, seed),
        }
        row: dict[str, Any] = {}
        for name, function in sides.items():
            times, peak, _ = measure(function, repeats)
            row.update(
                {f"{name}_s": min(times), f"{name}_median_s": statistics.median(times), f"{name}_peak_mb": peak / 2**20}
            )
        windows = WindowSet(*args)
        assert iterate_windows(*args, batch_size, seed) == iterate_naive(*args, batch_size, seed) == len(windows)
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
