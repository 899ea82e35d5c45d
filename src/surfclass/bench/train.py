"""Training throughput: samples per second of each model on real windows (forward, backward, AdamW step)."""

from __future__ import annotations

import time
from typing import Any

import torch
from torch import nn

from surfclass.datasets.store import PreparedDataset
from surfclass.errors import ConfigError
from surfclass.models import create_model, list_models
from surfclass.splits import SplitConfig
from surfclass.training.data import window_data

DEFAULT_CASES = (("set_6", 80), ("set_1", 8))


def bench_train(
    prepared: PreparedDataset,
    cases: tuple[tuple[str, int], ...] = DEFAULT_CASES,
    models: list[str] | None = None,
    batch_sizes: tuple[int, ...] = (256, 1024),
    threads: int = 2,
    seconds: float = 5.0,
) -> list[dict[str, Any]]:
    """Train each model on shuffled real training windows for about `seconds` per case; one row per case."""
    torch.set_num_threads(threads)
    rows = []
    for feature_set, seq_len in cases:
        data = window_data(prepared, feature_set, SplitConfig(), seq_len, roles=("train",))
        windows = data.windows["train"]
        if len(windows) < 2 * max(batch_sizes):
            raise ConfigError(
                f"{prepared.name} {feature_set}: {len(windows)} training windows of {seq_len} rows make fewer than "
                f"two batches of {max(batch_sizes)} (the first step only warms up); use a smaller batch size"
            )
        for name in models or list_models():
            torch.manual_seed(0)
            model = create_model(name, len(data.features.columns), len(prepared.classes), seq_len)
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
                        "seq_len": seq_len,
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
