"""Training throughput: samples per second of each model on real windows (forward, backward, AdamW step)."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import torch
from torch import nn

from surfclass.datasets.store import PreparedDataset
from surfclass.errors import ConfigError
from surfclass.models import create_model, list_models
from surfclass.splits import SplitConfig
from surfclass.training.data import WindowData, window_data

DEFAULT_CASES = (("set_6", 80), ("set_1", 8))


def bench_train(
    prepared: PreparedDataset,
    cases: tuple[tuple[str, int], ...] = DEFAULT_CASES,
    models: list[str] | None = None,
    batch_sizes: tuple[int, ...] = (256, 1024),
    threads: int = 2,
    seconds: float = 5.0,
    after_minirocket: bool = False,
) -> list[dict[str, Any]]:
    """Train each model on shuffled real training windows for about `seconds` per case; one row per case.

    With `after_minirocket`, every case is timed again after a MiniRocket fit in this process (numba's
    threads beside PyTorch's): those rows have `phase` "after minirocket" and `ratio`, their samples/s
    over the first timing's.
    """
    torch.set_num_threads(threads)
    cases_data = []
    for feature_set, seq_len in cases:
        data = window_data(prepared, feature_set, SplitConfig(), seq_len, roles=("train",))
        count = len(data.windows["train"])
        if count < 2 * max(batch_sizes):
            raise ConfigError(
                f"{prepared.name} {feature_set}: {count} training windows of {seq_len} rows make fewer than two"
                f" batches of {max(batch_sizes)} (the first step only warms up); use a smaller batch size"
            )
        cases_data.append((feature_set, data))

    def time_cases() -> list[dict[str, Any]]:
        return [
            row
            for feature_set, data in cases_data
            for row in _time_case(prepared, feature_set, data, models, batch_sizes, threads, seconds)
        ]

    rows = time_cases()
    if not after_minirocket:
        return rows
    layer = _fit_minirocket(cases_data[0][1], threads)
    after = time_cases()
    for before, row in zip(rows, after, strict=True):
        before.update(phase="before minirocket")
        row.update(phase="after minirocket", numba_layer=layer, ratio=row["samples_per_s"] / before["samples_per_s"])
    return rows + after


def _fit_minirocket(data: WindowData, threads: int) -> str:
    """Fit MiniRocket (2,000 training windows, 1,008 kernels) with `threads`; numba's threading layer then."""
    from surfclass.baselines import baseline_module

    minirocket = baseline_module("minirocket")
    windows = data.windows["train"]
    x, _ = windows.gather(np.arange(min(len(windows), 2000)))
    transform = minirocket.MiniRocket(n_kernels=1008, n_jobs=threads, random_state=0)
    transform.fit_transform(minirocket.channels_first(x))
    return minirocket.use_numba_threading_layer()


def _time_case(
    prepared: PreparedDataset,
    feature_set: str,
    data: WindowData,
    models: list[str] | None,
    batch_sizes: tuple[int, ...],
    threads: int,
    seconds: float,
) -> list[dict[str, Any]]:
    windows = data.windows["train"]
    rows = []
    for name in models or list_models():
        torch.manual_seed(0)
        model = create_model(name, len(data.features.columns), len(prepared.classes), data.seq_len)
        optimizer = torch.optim.AdamW(model.parameters(), lr=1e-3)
        loss_fn = nn.CrossEntropyLoss()
        for batch_size in batch_sizes:
            samples, began, steps = 0, None, 0
            for x, y in windows.batches(batch_size, shuffle=True, seed=steps, drop_last=True):
                loss = loss_fn(model(torch.from_numpy(x)), torch.from_numpy(y))
                optimizer.zero_grad(set_to_none=True)
                loss.backward()
                optimizer.step()
                steps += 1
                if began is None:  # the first step warms up allocations and kernels
                    began = time.perf_counter()
                    continue
                samples += len(y)
                if time.perf_counter() - began >= seconds:
                    break
            elapsed = time.perf_counter() - began
            rows.append(
                {
                    "dataset": prepared.name,
                    "view": data.view.name,
                    "feature_set": feature_set,
                    "seq_len": data.seq_len,
                    "model": name,
                    "parameters": sum(p.numel() for p in model.parameters()),
                    "batch_size": batch_size,
                    "threads": threads,
                    "train_windows": len(windows),
                    "samples_per_s": samples / elapsed,
                    "epoch_s": len(windows) / (samples / elapsed),
                }
            )
    return rows
