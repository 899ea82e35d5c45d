"""Inference cost of one bundle: latency, throughput, size, multiply-accumulates and streaming CPU share.

Per runtime (PyTorch, and onnxruntime when installed), with `threads` threads (default 1):
single-window latency p50/p99 of `predict_windows_proba` (scaling, model, softmax), throughput at
batch `batch_size`, and the CPU share of one core for one live stream at the bundle's clock rate
(100 Hz for an IMU view): `time.process_time` per clock-stream push over `pushes` pushes with a
prediction at every push (hop 1), interleaved with the other streams' pushes at their own rates,
times the rate. MACs per window are counted with `torch.utils.flop_counter.FlopCounterMode`
(MACs = FLOPs / 2): matrix products, convolutions and attention only, not element-wise operations.
Inputs are synthetic, drawn from the bundle's scaler statistics.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from torch.utils.flop_counter import FlopCounterMode, sdpa_flop_count

from surfclass.errors import ConfigError
from surfclass.inference.bundle import load
from surfclass.inference.onnx import OnnxPredictor, onnx_bytes, require, require_deep, synthetic_windows
from surfclass.inference.predictor import BasePredictor

MACS_COUNTED = "FlopCounterMode FLOPs / 2 (matmul, conv, attention; element-wise ops not counted)"


def _cpu_flash_attention_flops(query: Any, key: Any, value: Any, *args: Any, out_shape: Any = None, **kw: Any) -> int:
    """FLOPs of CPU scaled-dot-product attention, which FlopCounterMode does not register."""
    return sdpa_flop_count(query, key, value)


def count_macs(model: torch.nn.Module, seq_len: int, features: int) -> int:
    """Multiply-accumulates of one window through `model` (FLOPs / 2 of FlopCounterMode)."""
    mapping = {torch.ops.aten._scaled_dot_product_flash_attention_for_cpu: _cpu_flash_attention_flops}
    with torch.no_grad(), FlopCounterMode(display=False, custom_mapping=mapping) as counter:
        model(torch.zeros(1, seq_len, features))
    return counter.get_total_flops() // 2


def latency_ms(call: Callable[[], Any], repeats: int, warmup: int = 20) -> tuple[float, float]:
    """p50 and p99 wall time (ms) of `call`."""
    for _ in range(warmup):
        call()
    times = np.empty(repeats)
    for i in range(repeats):
        began = time.perf_counter()
        call()
        times[i] = time.perf_counter() - began
    p50, p99 = np.percentile(times * 1e3, [50, 99])
    return float(p50), float(p99)


def throughput(call: Callable[[], Any], windows: int, min_seconds: float = 0.5) -> float:
    """Windows per second of `call` (which classifies `windows` windows), over at least `min_seconds`."""
    call()
    runs, began = 0, time.perf_counter()
    while runs < 3 or time.perf_counter() - began < min_seconds:
        call()
        runs += 1
    return runs * windows / (time.perf_counter() - began)


def synthetic_samples(predictor: BasePredictor, count: int, seed: int = 0) -> dict[str, NDArray]:
    """Per input stream, `count` raw samples (count, channels): feature statistics where known, else in [0.5, 1.5]."""
    rng = np.random.default_rng(seed)
    scaler = predictor.meta["scaler"]
    stats = dict(zip(predictor.feature_names, zip(scaler["mean"], scaler["scale"], strict=True), strict=True))
    samples = {}
    for source in predictor.inputs.sources:
        columns = [rng.normal(*stats[c], count) if c in stats else rng.uniform(0.5, 1.5, count) for c in source.columns]
        samples[source.name] = np.stack(columns, axis=1) if columns else np.empty((count, 0))
    return samples


def stream_cpu_share(predictor: BasePredictor, pushes: int) -> dict[str, float]:
    """CPU time (process_time) per clock-stream push with a prediction each, and the share of one core at the rate."""
    plan = predictor.inputs
    clock_rate = plan.clock.rate
    total = predictor.seq_len + pushes
    duration = total / clock_rate
    counts = {s.name: int(np.ceil(duration * s.rate)) + 1 for s in plan.sources}
    samples = synthetic_samples(predictor, max(counts.values()))
    events = sorted(
        (i / s.rate, s is plan.clock, s.name, i) for s in plan.sources for i in range(counts[s.name])
    )  # in time order; an aligned sample before a clock sample at the same time
    stream = predictor.stream(hop=1)
    multi = len(plan.sources) > 1
    clock_pushes, began = 0, 0.0
    for t, is_clock, name, i in events:
        if is_clock and clock_pushes == predictor.seq_len:
            began = time.process_time()
        stream.push(t, samples[name][i], stream=name if multi else None)
        clock_pushes += is_clock
        if clock_pushes == total:
            break
    per_push = (time.process_time() - began) / pushes
    return {"rate_hz": clock_rate, "cpu_ms_per_push": per_push * 1e3, "core_share_percent": 100 * per_push * clock_rate}


def bench_latency(
    bundle: str | Path, repeats: int = 300, batch_size: int = 256, pushes: int = 2000, threads: int = 1
) -> dict[str, Any]:
    """Latency, throughput, parameters, MACs and streaming CPU share of a bundle (see the module docstring)."""
    for name, value in (("repeats", repeats), ("batch_size", batch_size), ("pushes", pushes), ("threads", threads)):
        if value < 1:
            raise ConfigError(f"{name} must be >= 1, got {value}")
    previous = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        predictor = require_deep(load(bundle))
        runtimes: list[tuple[str, BasePredictor]] = [("torch", predictor)]
        try:
            require("onnxruntime", "onnx timing")
            runtimes.append(("onnxruntime", OnnxPredictor(onnx_bytes(predictor), threads=threads)))
            onnx_status = "measured"
        except ConfigError as exc:
            onnx_status = str(exc)
        one, batch = synthetic_windows(predictor, 1), synthetic_windows(predictor, batch_size, seed=1)
        rows = []
        for name, runtime in runtimes:
            p50, p99 = latency_ms(lambda r=runtime: r.predict_windows_proba(one), repeats)
            rows.append(
                {
                    "runtime": name,
                    "latency_p50_ms": p50,
                    "latency_p99_ms": p99,
                    "batch_size": batch_size,
                    "windows_per_s": throughput(lambda r=runtime: r.predict_windows_proba(batch), batch_size),
                    **stream_cpu_share(runtime, pushes),
                }
            )
        meta = predictor.meta
        return {
            "bundle": str(predictor.path),
            "model": meta["model"]["name"],
            "features": meta["features"]["name"],
            "view": meta["view"]["name"],
            "seq_len": predictor.seq_len,
            "channels": len(predictor.feature_names),
            "threads": threads,
            "parameters": sum(p.numel() for p in predictor.model.parameters()),
            "macs_per_window": count_macs(predictor.model, predictor.seq_len, len(predictor.feature_names)),
            "macs_counted": MACS_COUNTED,
            "onnxruntime": onnx_status,
            "runtimes": rows,
        }
    finally:
        torch.set_num_threads(previous)
