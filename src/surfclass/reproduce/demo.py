"""`surfclass demo`: the whole pipeline on the built-in simulated robot, in under two minutes on two cores.

Simulates and prepares the `demo` dataset, tunes each model briefly (window length, then
hyper-parameters), trains, evaluates on the test windows and writes the same table and plots as
`surfclass reproduce`.
"""

from __future__ import annotations

from pathlib import Path

from surfclass.datasets.store import prepare
from surfclass.paths import resolve_workdir
from surfclass.reproduce.budgets import Budget
from surfclass.reproduce.runner import ReproduceConfig, Reproduction

#: one training window every 0.5 s in batches of 128: as many optimiser steps as every 0.25 s in 256s
DEMO_BUDGET = Budget("demo", 2, 3, 2, 3, 10, 0, 3, 3, 0.5, batch_size=128)
DEMO_SETS = ("energy", "energy_imu")
DEMO_MODELS = ("cnn", "rnn")


def demo_config(models: tuple[str, ...] = DEMO_MODELS, threads: int | None = None, workers: int = 2) -> ReproduceConfig:
    """The demo's reproduction: CNN and GRU on an energy-only and an energy + IMU set, paper protocol, one seed;
    `workers` processes compute its four chains (model × view)."""
    return ReproduceConfig(
        dataset="demo",
        budget=DEMO_BUDGET,
        models=models,
        feature_sets=DEMO_SETS,
        chunk_seconds=5.0,
        threads=threads,
        workers=workers,
    )


def demo_reproduction(
    workdir: str | Path | None = None,
    models: tuple[str, ...] = DEMO_MODELS,
    threads: int | None = None,
    workers: int = 2,
    progress: bool = True,
) -> Reproduction:
    """Simulate and prepare the demo dataset (a no-op when unchanged); the reproduction still has to `run()`."""
    prepare("demo", workdir=workdir, progress=progress)
    return Reproduction(demo_config(models, threads, workers), workdir)


def demo_results_dir(workdir: str | Path | None, results_dir: str | Path | None = None) -> Path:
    """Where the demo's report goes: `results_dir`, else `<workdir>/demo-results`."""
    return Path(results_dir) if results_dir else resolve_workdir(workdir) / "demo-results"
