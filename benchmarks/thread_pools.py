"""PyTorch training speed before and after each native thread pool the package starts, in one process.

    python benchmarks/thread_pools.py [--threads 2] [--seconds 3]

For each library (MiniRocket's numba, LightGBM, onnxruntime with its session kept alive, scikit-learn's
BLAS ridge) a fresh process times a Transformer training step on BorealTC `pro` shapes (batch 256,
L 8, 4 channels), runs that library once on synthetic data, and times the step again. A ratio under
1 means the library's threads slow PyTorch down in the same process.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import numpy as np

CHILD = "--child"


def training_rate(seconds: float) -> float:
    """Samples/s of Transformer training steps (batch 256, L 8, 4 channels) over about `seconds`."""
    import torch

    from surfclass.models import create_model

    torch.manual_seed(0)
    model = create_model("transformer", 4, 5, 8)
    optimizer = torch.optim.AdamW(model.parameters())
    x, y = torch.randn(256, 8, 4), torch.randint(0, 5, (256,))

    def step() -> None:
        loss = torch.nn.functional.cross_entropy(model(x), y)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()

    for _ in range(3):  # warm-up
        step()
    began, samples = time.perf_counter(), 0
    while time.perf_counter() - began < seconds:
        step()
        samples += len(y)
    return samples / (time.perf_counter() - began)


def run_library(name: str, threads: int) -> str:
    """Use library `name` once with `threads` threads; what it reports about its threads."""
    rng = np.random.default_rng(0)
    x = rng.normal(size=(400, 8, 4)).astype(np.float32)
    y = np.repeat(np.arange(4), 100)
    if name == "minirocket":
        from surfclass.baselines import minirocket

        minirocket.MiniRocket(n_kernels=1008, n_jobs=threads, random_state=0).fit_transform(
            minirocket.channels_first(x)
        )
        return f"numba layer {minirocket.use_numba_threading_layer()}"
    if name == "lightgbm":
        import lightgbm

        lightgbm.LGBMClassifier(n_estimators=50, num_threads=threads, verbose=-1).fit(x.reshape(len(x), -1), y)
        return f"{threads} threads"
    if name == "onnxruntime":
        import onnxruntime
        import torch

        from surfclass.models import create_model

        global _session  # kept alive while PyTorch trains, as a predictor held by an application would be
        model = create_model("cnn", 4, 5, 8).eval()
        path = "/tmp/surfclass-thread-pools.onnx"
        torch.onnx.export(
            model, (torch.from_numpy(x[:1]),), path, dynamo=False, input_names=["x"], dynamic_axes={"x": {0: "batch"}}
        )
        options = onnxruntime.SessionOptions()
        options.intra_op_num_threads = threads
        _session = onnxruntime.InferenceSession(path, options, providers=["CPUExecutionProvider"])
        for _ in range(20):
            _session.run(None, {"x": x[:256]})
        return f"{threads} intra-op threads, session alive"
    if name == "sklearn":
        from threadpoolctl import threadpool_info

        from surfclass.baselines.ridge import fit_ridge

        features = rng.normal(size=(2000, 500))
        labels = rng.integers(0, 4, 2000)
        fit_ridge(features, labels, features, labels, 4, [1.0, 10.0])
        return ", ".join(f"{p['internal_api']} {p['num_threads']}" for p in threadpool_info())
    raise SystemExit(f"unknown library {name!r}")


def child(name: str, threads: int, seconds: float) -> None:
    import torch

    torch.set_num_threads(threads)
    before = training_rate(seconds)
    detail = run_library(name, threads)
    after = training_rate(seconds)
    print(json.dumps({"library": name, "detail": detail, "before": before, "after": after, "ratio": after / before}))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--libraries", default="minirocket,lightgbm,onnxruntime,sklearn")
    parser.add_argument(CHILD, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child, args.threads, args.seconds)
        return
    print(f"{'library':<12} {'before':>9} {'after':>9} {'ratio':>6}  threads")
    for name in args.libraries.split(","):
        command = [
            sys.executable,
            __file__,
            CHILD,
            name,
            "--threads",
            str(args.threads),
            "--seconds",
            str(args.seconds),
        ]
        result = subprocess.run(command, capture_output=True, text=True, check=True)
        row = json.loads(result.stdout.strip().splitlines()[-1])
        print(f"{name:<12} {row['before']:>9.0f} {row['after']:>9.0f} {row['ratio']:>6.2f}  {row['detail']}")


if __name__ == "__main__":
    main()
