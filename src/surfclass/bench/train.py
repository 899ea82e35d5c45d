"""Training throughput: samples per second of each model on real windows (forward, backward, AdamW step)."""

from __future__ import annotations

import copy
import itertools
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import torch
from torch import nn

from surfclass.datasets.store import PreparedDataset
from surfclass.errors import ConfigError
from surfclass.models import create_model, list_models
from surfclass.splits import SplitConfig
from surfclass.training.data import WindowData, window_data
from surfclass.windows import Windows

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
    cases_data = [(s, training_windows(prepared, s, seq_len, max(batch_sizes))) for s, seq_len in cases]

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


def training_windows(prepared: PreparedDataset, feature_set: str, seq_len: int, batch_size: int) -> WindowData:
    """The training windows of a case, refused when they do not fill two batches (the first step only warms up)."""
    data = window_data(prepared, feature_set, SplitConfig(), seq_len, roles=("train",))
    count = len(data.windows["train"])
    if count < 2 * batch_size:
        raise ConfigError(
            f"{prepared.name} {feature_set}: {count} training windows of {seq_len} rows make fewer than two"
            f" batches of {batch_size} (the first step only warms up); use a smaller batch size"
        )
    return data


def _fit_minirocket(data: WindowData, threads: int) -> str:
    """Fit MiniRocket (2,000 training windows, 1,008 kernels) with `threads`; numba's threading layer then."""
    from surfclass.models import baseline_module

    minirocket = baseline_module("minirocket")
    windows = data.windows["train"]
    x, _ = windows.gather(np.arange(min(len(windows), 2000)))
    transform = minirocket.MiniRocket(n_kernels=1008, n_jobs=threads, random_state=0)
    transform.fit_transform(minirocket.channels_first(x))
    return minirocket.use_numba_threading_layer()


def endless_batches(windows: Windows, batch_size: int, seed: int = 0) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Shuffled full batches of `windows`, epoch after epoch (each epoch its own shuffle)."""
    for epoch in itertools.count(seed):
        yield from windows.batches(batch_size, shuffle=True, seed=epoch, drop_last=True)


def samples_per_second(step: Callable[[], int], seconds: float) -> float:
    """Samples/s of repeated `step()` calls (each returns how many samples it trained) over about `seconds`;
    the first call warms up allocations and kernels and is not timed."""
    step()
    began, samples = time.perf_counter(), 0
    while time.perf_counter() - began < seconds:
        samples += step()
    return samples / (time.perf_counter() - began)


def training_step(
    model: nn.Module, optimizer: torch.optim.Optimizer, batches: Iterator[tuple[np.ndarray, np.ndarray]]
) -> Callable[[], int]:
    """One training step (forward, cross-entropy, backward, optimizer step) on the next batch; returns its size."""
    phased = phased_step(model, optimizer, batches)
    return lambda: phased()[1]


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
        for batch_size in batch_sizes:
            rate = samples_per_second(training_step(model, optimizer, endless_batches(windows, batch_size)), seconds)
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
                    "samples_per_s": rate,
                    "epoch_s": len(windows) / rate,
                }
            )
    return rows


#: the parts of a training step `profile_training` times
PHASES = ("batch", "forward", "backward", "optimizer")


def profile_training(
    prepared: PreparedDataset,
    cases: tuple[tuple[str, int], ...] = DEFAULT_CASES,
    models: list[str] | None = None,
    batch_size: int = 256,
    threads: int = 2,
    steps: int = 20,
    top: int = 5,
) -> list[dict[str, Any]]:
    """Where a training step spends its time: per case and model, milliseconds per step in each of `PHASES`
    (gathering the batch from the windows, forward with the loss, backward, AdamW step), timed over `steps`
    steps after a warm-up one, and the `top` operators by self CPU time in `torch.profiler` over as many
    steps again, with their share of the profiled time."""
    torch.set_num_threads(threads)
    rows = []
    for feature_set, seq_len in cases:
        data = training_windows(prepared, feature_set, seq_len, batch_size)
        for name in models or list_models():
            torch.manual_seed(0)
            model = create_model(name, len(data.features.columns), len(prepared.classes), seq_len)
            optimizer = torch.optim.AdamW(model.parameters(), lr=1e-3)
            batches = endless_batches(data.windows["train"], batch_size)
            phased = phased_step(model, optimizer, batches)
            phased()
            totals = dict.fromkeys(PHASES, 0.0)
            for _ in range(steps):
                for phase, seconds in phased()[0].items():
                    totals[phase] += seconds
            with torch.profiler.profile(activities=[torch.profiler.ProfilerActivity.CPU]) as profiler:
                for _ in range(steps):
                    phased()
            events = profiler.key_averages()
            profiled = sum(e.self_cpu_time_total for e in events) or 1.0
            heaviest = sorted(events, key=lambda e: e.self_cpu_time_total, reverse=True)[:top]
            rows.append(
                {
                    "view": data.view.name,
                    "feature_set": feature_set,
                    "seq_len": seq_len,
                    "model": name,
                    "batch_size": batch_size,
                    "threads": threads,
                    "steps": steps,
                    **{f"{phase}_ms": 1e3 * totals[phase] / steps for phase in PHASES},
                    "samples_per_s": steps * batch_size / sum(totals.values()),
                    "top_operators": [
                        {"name": e.key, "share": e.self_cpu_time_total / profiled, "calls": e.count} for e in heaviest
                    ],
                }
            )
    return rows


def phased_step(
    model: nn.Module, optimizer: torch.optim.Optimizer, batches: Iterator[tuple[np.ndarray, np.ndarray]]
) -> Callable[[], tuple[dict[str, float], int]]:
    """A training step cut into `PHASES`: each call trains one batch and returns the seconds of each phase and
    the batch size."""
    loss_fn = nn.CrossEntropyLoss()

    def step() -> tuple[dict[str, float], int]:
        began = time.perf_counter()
        x, y = next(batches)
        inputs, targets = torch.from_numpy(x), torch.from_numpy(y)
        gathered = time.perf_counter()
        loss = loss_fn(model(inputs), targets)
        forward = time.perf_counter()
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        backward = time.perf_counter()
        optimizer.step()
        done = time.perf_counter()
        seconds = (gathered - began, forward - gathered, backward - forward, done - backward)
        return dict(zip(PHASES, seconds, strict=True)), len(y)

    return step


def bench_members(
    prepared: PreparedDataset,
    members: tuple[int, ...] = (1, 4, 8),
    cases: tuple[tuple[str, int], ...] = DEFAULT_CASES,
    models: list[str] | None = None,
    batch_size: int = 256,
    threads: int = 2,
    seconds: float = 3.0,
) -> list[dict[str, Any]]:
    """Samples/s of K models (the members of an ensemble) trained one after another, each step on its own
    batch, against the same K trained as one model batched over members with torch.func (`stack_module_state`
    + `vmap`, one AdamW over the stacked weights): one row per case, model and K."""
    torch.set_num_threads(threads)
    rows = []
    for feature_set, seq_len in cases:
        data = window_data(prepared, feature_set, SplitConfig(), seq_len, roles=("train",))
        windows = data.windows["train"]
        for name in models or list_models():
            for count in members:
                torch.manual_seed(0)
                shape = (len(data.features.columns), len(prepared.classes), seq_len)
                ensemble = [create_model(name, *shape) for _ in range(count)]
                streams = [endless_batches(windows, batch_size, seed=1000 * k) for k in range(count)]
                steps = [
                    training_step(m, torch.optim.AdamW(m.parameters(), lr=1e-3), s)
                    for m, s in zip(ensemble, streams, strict=True)
                ]
                separate = samples_per_second(lambda steps=steps: sum(step() for step in steps), seconds)
                try:
                    batched = samples_per_second(vmapped_step(ensemble, streams), seconds)
                    note = ""
                except RuntimeError as error:  # an operator without a batching rule (e.g. aten::gru)
                    batched, note = None, str(error).strip().splitlines()[0]
                rows.append(
                    {
                        "feature_set": feature_set,
                        "view": data.view.name,
                        "seq_len": seq_len,
                        "model": name,
                        "members": count,
                        "batch_size": batch_size,
                        "threads": threads,
                        "separate_samples_per_s": separate,
                        "batched_samples_per_s": batched,
                        "ratio": batched / separate if batched else None,
                        "note": note,
                    }
                )
    return rows


def vmapped_step(
    ensemble: list[nn.Module], streams: list[Iterator[tuple[np.ndarray, np.ndarray]]]
) -> Callable[[], int]:
    """One training step of all members at once: their weights stacked, the forward vmapped over members."""
    from torch.func import functional_call, stack_module_state, vmap

    params, buffers = stack_module_state(ensemble)
    params = {k: v.detach().requires_grad_() for k, v in params.items()}
    skeleton = copy.deepcopy(ensemble[0]).to("meta")
    optimizer = torch.optim.AdamW(params.values(), lr=1e-3)
    forward = vmap(lambda p, b, x: functional_call(skeleton, (p, b), (x,)), randomness="different")

    def step() -> int:
        batches = [next(stream) for stream in streams]
        x = torch.from_numpy(np.stack([b[0] for b in batches]))
        y = torch.from_numpy(np.stack([b[1] for b in batches]))
        logits = forward(params, buffers, x)
        loss = nn.functional.cross_entropy(logits.flatten(0, 1), y.flatten()) * len(streams)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        return y.numel()

    return step
