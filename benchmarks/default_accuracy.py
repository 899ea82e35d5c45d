"""Test accuracy of every model with its default hyper-parameters on BorealTC set_1 and set_6, both protocols.

    python benchmarks/default_accuracy.py --workdir WORK --out results/defaults/borealtc.json

Budgets: set_1 (pro view, L from the dataset defaults) trains with the full default schedule
(150 epochs, +150 if still improving, early stopping after 20 epochs without a better validation
loss); set_6 (imu view) uses a reduced budget — every 10th train/validation window, 30 (+30)
epochs, early stopping after 10 — so the whole grid fits on a 2-core CPU. Test windows are all
used. Runs already complete in WORK are reused, so the script resumes after an interruption.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from surfclass.io import write_json_atomic
from surfclass.splits import SplitConfig
from surfclass.training import TrainConfig, train

BUDGETS = {
    "set_1": {},
    "set_6": {"train_stride": 10, "epochs": 30, "extend_epochs": 30, "early_stopping": 10},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workdir", required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--models", default="cnn,rnn,mamba,transformer")
    parser.add_argument("--protocols", default="paper,runs")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rows = json.loads(args.out.read_text()) if args.out.is_file() else []
    done = {(r["protocol"], r["features"], r["model"]) for r in rows}
    for protocol in args.protocols.split(","):
        for features, budget in BUDGETS.items():
            for model in args.models.split(","):
                if (protocol, features, model) in done:
                    continue
                config = TrainConfig(
                    dataset="borealtc",
                    model=model,
                    features=features,
                    split=SplitConfig(protocol=protocol),
                    seed=args.seed,
                    threads=2,
                    **budget,
                )
                began = time.perf_counter()
                result = train(config, workdir=args.workdir, progress=False)
                test, training = result.metrics["test"], result.metrics["training"]
                rows.append(
                    {
                        "protocol": protocol,
                        "features": features,
                        "model": model,
                        "seed": args.seed,
                        "split_seed": 69,
                        "budget": budget or "default",
                        "test_accuracy": test["accuracy"],
                        "test_macro_f1": test["macro"]["f1"],
                        "val_accuracy": result.metrics["val"]["accuracy"],
                        "epochs": training["epochs"],
                        "best_epoch": training["best_epoch"],
                        "wall_s": time.perf_counter() - began,
                        "train_s": training["seconds_total"],
                        "run": str(result.path),
                    }
                )
                args.out.parent.mkdir(parents=True, exist_ok=True)
                write_json_atomic(args.out, rows)
                print(json.dumps(rows[-1]), flush=True)


if __name__ == "__main__":
    main()
