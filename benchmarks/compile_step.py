"""Training steps of the four models with `torch.compile` (inductor) against eager PyTorch, in one process.

Real BorealTC training windows (`imu` set_6 at L 80 and `pro` set_1 at L 8, batch 256), default-size models,
one AdamW step per batch; eager and compiled steps alternate so that both see the same machine load. Prints
the median CPU milliseconds per step of each (this process) and their ratio, and the CPU seconds of the first
two compiled steps, which compile (this process only: inductor also compiles in worker processes).

    python benchmarks/compile_step.py --workdir WORK [--threads 1] [--steps 15]
"""

from __future__ import annotations

import argparse
import copy
import statistics
import time
from pathlib import Path

import torch

from surfclass.bench.train import DEFAULT_CASES, endless_batches, training_step, training_windows
from surfclass.datasets.store import PreparedDataset
from surfclass.models import create_model, list_models


def cpu_seconds(step) -> float:
    began = time.process_time()
    step()
    return time.process_time() - began


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workdir", type=Path, required=True)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--steps", type=int, default=15)
    parser.add_argument("--batch-size", type=int, default=256)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    prepared = PreparedDataset.open("borealtc", args.workdir)
    print("| view, L | model | eager ms | compiled ms | eager / compiled | first two compiled steps, CPU s |")
    print("|---|---|---|---|---|---|")
    for feature_set, seq_len in DEFAULT_CASES:
        data = training_windows(prepared, feature_set, seq_len, args.batch_size)
        for name in list_models():
            torch.manual_seed(0)
            eager = create_model(name, len(data.features.columns), len(prepared.classes), seq_len)
            compiled = torch.compile(copy.deepcopy(eager))
            steps = {
                "eager": training_step(
                    eager,
                    torch.optim.AdamW(eager.parameters()),
                    endless_batches(data.windows["train"], args.batch_size),
                ),
                "compiled": training_step(
                    compiled,
                    torch.optim.AdamW(compiled.parameters()),
                    endless_batches(data.windows["train"], args.batch_size),
                ),
            }
            compiling = sum(cpu_seconds(steps["compiled"]) for _ in range(2))
            cpu_seconds(steps["eager"])
            times: dict[str, list[float]] = {"eager": [], "compiled": []}
            for _ in range(args.steps):
                for kind, step in steps.items():
                    times[kind].append(cpu_seconds(step))
            eager_ms, compiled_ms = (1e3 * statistics.median(times[k]) for k in ("eager", "compiled"))
            print(
                f"| {data.view.name}, {seq_len} | {name} | {eager_ms:.2f} | {compiled_ms:.2f} | "
                f"{eager_ms / compiled_ms:.2f} | {compiling:.1f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
