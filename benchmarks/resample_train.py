"""Fixed against resampled strided training windows, on the tuned cells of a `fast` reproduction.

    python benchmarks/resample_train.py --workdir WORK --dataset borealtc --models cnn --seeds 0,1,2,3 \
        --out results/resample/borealtc-paper.json

Each cell is trained again with the window length, hyper-parameters and learning rate its reproduction
record holds (tuned with fixed windows), at the `fast` budget's schedule and stride, once with the same
strided windows every epoch (what the record used) and once with `resample_train` (a fresh random phase
per chunk every epoch). Validation keeps its fixed windows and picks the kept epoch; the test uses every
window. Rows already in `--out` are kept, so the script resumes after an interruption.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from surfclass.datasets.store import PreparedDataset
from surfclass.io import write_json_atomic
from surfclass.reproduce.budgets import get_budget
from surfclass.splits import SplitConfig
from surfclass.training import TrainConfig, train


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workdir", required=True, type=Path)
    parser.add_argument("--out", required=True, type=Path)
    parser.add_argument("--dataset", default="borealtc")
    parser.add_argument("--protocol", default="paper")
    parser.add_argument("--models", default="cnn")
    parser.add_argument("--sets", default="set_1,set_2,set_3,set_4,set_5,set_6")
    parser.add_argument("--seeds", default="0,1,2,3")
    args = parser.parse_args()
    budget = get_budget("fast")
    prepared = PreparedDataset.open(args.dataset, args.workdir)
    cells = args.workdir / "reproduce" / args.dataset / budget.key / args.protocol / "cells"
    rows = json.loads(args.out.read_text()) if args.out.is_file() else []
    done = {(r["model"], r["features"], r["seed"], r["resample_train"]) for r in rows}
    for model in args.models.split(","):
        for features in args.sets.split(","):
            record = json.loads((cells / f"{model}-{features}.json").read_text())
            rate = prepared.view(record["view"]).rate
            for seed in [int(s) for s in args.seeds.split(",")]:
                for resample in (False, True):
                    if (model, features, seed, resample) in done:
                        continue
                    config = TrainConfig(
                        dataset=args.dataset,
                        model=model,
                        features=features,
                        split=SplitConfig(protocol=args.protocol),
                        seq_len=record["seq_len"],
                        params=record["params"],
                        lr=record["lr"],
                        batch_size=budget.batch_size,
                        train_stride=budget.stride(rate),
                        resample_train=resample,
                        epochs=budget.epochs,
                        extend_epochs=budget.extend_epochs,
                        early_stopping=budget.early_stopping,
                        improving_window=budget.improving_window,
                        seed=seed,
                        threads=1,
                    )
                    began = time.perf_counter()
                    metrics = train(config, workdir=args.workdir, progress=False).metrics
                    rows.append(
                        {
                            "dataset": args.dataset,
                            "protocol": args.protocol,
                            "model": model,
                            "features": features,
                            "seed": seed,
                            "resample_train": resample,
                            "test_accuracy": metrics["test"]["accuracy"],
                            "val_accuracy": metrics["val"]["accuracy"],
                            "epochs": metrics["training"]["epochs"],
                            "best_epoch": metrics["training"]["best_epoch"],
                            "wall_s": time.perf_counter() - began,
                        }
                    )
                    args.out.parent.mkdir(parents=True, exist_ok=True)
                    write_json_atomic(args.out, rows)
                    print(json.dumps(rows[-1]), flush=True)
    print_summary(rows)


def print_summary(rows: list[dict]) -> None:
    """Mean test accuracy (and the seeds) per model and set, fixed against resampled."""
    print("| model | set | seeds | fixed | resampled | difference |")
    print("|---|---|---|---|---|---|")
    for model, features in dict.fromkeys((r["model"], r["features"]) for r in rows):
        pick = [r for r in rows if (r["model"], r["features"]) == (model, features)]
        by_mode = [{r["seed"] for r in pick if r["resample_train"] is mode} for mode in (False, True)]
        seeds = sorted(by_mode[0] & by_mode[1])
        means = [
            statistics.mean(r["test_accuracy"] for r in pick if r["resample_train"] is mode and r["seed"] in seeds)
            for mode in (False, True)
        ]
        print(
            f"| {model} | {features} | {','.join(map(str, seeds))} | {means[0]:.4f} | {means[1]:.4f} |"
            f" {100 * (means[1] - means[0]):+.2f} points |"
        )


if __name__ == "__main__":
    main()
