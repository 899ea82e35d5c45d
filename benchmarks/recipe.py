"""Training-recipe knobs measured one by one on the tuned cells of a committed reproduction table.

    python benchmarks/recipe.py --workdir WORK --table results/borealtc/table.json --models cnn \
        --sets set_1,set_6 --seeds 0,1,2 --variants single,ensemble5,accuracy,ensemble5+accuracy \
        --out results/ablations/borealtc-paper-cnn.json

Each cell (model × feature set of `--protocol`) is trained again with the window length, hyper-parameters and
learning rate its record in the table holds (tuned on the proxy split only) and on the table's budget schedule and
stride (`surfclass.reproduce.runner.table_cell_config`), once per seed and variant. A variant is knobs joined by
`+`: `single` (the cell as the table trained it), `ensembleK` (a cross-fitted ensemble of K members), `accuracy`
(`--monitor val_accuracy`), `resampled` (`--resample-train`), `smoothX` (`--label-smoothing X`), `noiseX` and
`scaleX` (`--augment-noise X`, `--augment-scale X`), `emaD` (`--ema-decay D`), `epochsN` (a first round of N
epochs, `--epochs N`; the extension stays the budget's), `gapS` (a guard gap of S seconds, `--gap-seconds`),
`splitN` (split seed N instead of the table's), `calibF` (a share F of the non-test chunks set aside to calibrate,
`--calibration-fraction`), and cross-validation: `kfold` or `runs-kfold` (pooled over the folds), `foldsK`,
`chunkS` (chunk seconds). The table's tuned cell of `--protocol` is used for every variant. Selection and early
stopping use validation data only; the test uses every window once per run. Rows already in `--out` are kept, so
the script resumes after an interruption; CPU seconds are the process's (one thread).
`--summarize FILE ...` prints the mean ± std table of result files together.
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from surfclass.datasets.store import PreparedDataset
from surfclass.io import read_json, write_json_atomic
from surfclass.reproduce.budgets import Budget
from surfclass.reproduce.runner import table_cell_config
from surfclass.training import TrainConfig, train
from surfclass.training.crossval import cross_validate

#: numbered knobs: name → (TrainConfig or SplitConfig, field, type of the number)
NUMBERED_KNOBS: dict[str, tuple[str, str, type]] = {
    "ensemble": ("train", "ensemble", int),
    "smooth": ("train", "label_smoothing", float),
    "noise": ("train", "augment_noise", float),
    "scale": ("train", "augment_scale", float),
    "ema": ("train", "ema_decay", float),
    "epochs": ("train", "epochs", int),
    "gap": ("split", "gap_seconds", float),
    "folds": ("split", "folds", int),
    "chunk": ("split", "chunk_seconds", float),
    "split": ("split", "seed", int),
    "calib": ("split", "calibration_fraction", float),
}
#: knobs without a number: name → (TrainConfig or SplitConfig, field, value)
NAMED_KNOBS: dict[str, tuple[str, str, Any]] = {
    "accuracy": ("train", "monitor", "val_accuracy"),
    "resampled": ("train", "resample_train", True),
    "kfold": ("split", "protocol", "kfold"),
    "runs-kfold": ("split", "protocol", "runs-kfold"),
}


def variant_changes(variant: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """The TrainConfig and SplitConfig fields a variant sets, e.g. `ensemble5+accuracy` or `kfold+chunk5`."""
    changes: dict[str, dict[str, Any]] = {"train": {}, "split": {}}
    for knob in variant.split("+"):
        number = re.fullmatch(r"([a-z-]+?)(\d+(?:\.\d+)?)?", knob)
        name, value = (number.group(1), number.group(2)) if number else (knob, None)
        if knob == "single":
            continue
        if knob in NAMED_KNOBS:
            target, field, setting = NAMED_KNOBS[knob]
        elif name in NUMBERED_KNOBS and value:
            target, field, kind = NUMBERED_KNOBS[name]
            setting = kind(value)
        else:
            raise SystemExit(f"unknown knob {knob!r} in variant {variant!r}")
        changes[target][field] = setting
    return changes["train"], changes["split"]


def run_variant(config: TrainConfig, workdir: Path) -> dict[str, Any]:
    """Train one variant (cross-validated under a kfold protocol); its test figures."""
    if config.split.cross_validated:
        pooled = cross_validate(config, workdir=workdir, resume=True, progress=False).result
        figures = pooled["pooled"]
        return {
            "test_accuracy": figures["accuracy"],
            "test_macro_f1": figures["macro"]["f1"],
            "test_interval": figures["intervals"]["accuracy"],
            "fold_accuracy_mean": pooled["fold_mean"]["test_accuracy"],
            "fold_accuracy_std": pooled["fold_std"]["test_accuracy"],
            "chunk_vote_accuracy": figures["voting"]["chunk"]["mean_probability"],
            "val_accuracy": statistics.fmean(f["val_accuracy"] for f in pooled["per_fold"]),
            "epochs": None,
            "test_calibrated": figures.get("calibration"),
        }
    metrics = train(config, workdir=workdir, resume=True, progress=False).metrics
    return {
        "test_accuracy": metrics["test"]["accuracy"],
        "test_macro_f1": metrics["test"]["macro"]["f1"],
        "test_interval": metrics["test"].get("intervals", {}).get("accuracy"),  # None for runs from before intervals
        "val_accuracy": metrics["val"]["accuracy"],
        "epochs": metrics["training"]["epochs"],
        **calibration_columns(metrics),
    }


def calibration_columns(metrics: dict[str, Any]) -> dict[str, Any]:
    """The test calibration figures (ECE, NLL, Brier) before and after the temperature, and the temperature."""
    if "calibration" not in metrics:  # a run from before calibration
        return {}
    calibration = metrics["calibration"]
    return {
        "temperature": calibration["temperature"],
        "test_uncalibrated": calibration["test"]["before"],
        "test_calibrated": calibration["test"]["after"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--summarize", nargs="+", type=Path, help="only print the summary of these result files")
    parser.add_argument("--workdir", type=Path)
    parser.add_argument("--table", type=Path)
    parser.add_argument("--out", type=Path)
    parser.add_argument("--protocol", default="paper")
    parser.add_argument("--models", default="cnn")
    parser.add_argument("--sets", default="set_1,set_2,set_3,set_4,set_5,set_6")
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--variants", default="single,ensemble5")
    args = parser.parse_args()
    if args.summarize:
        print(summary([row for path in args.summarize for row in read_json(path)]))
        return
    if not (args.workdir and args.table and args.out):
        parser.error("--workdir, --table and --out are required unless --summarize is given")
    table = read_json(args.table)
    budget = Budget(**table["budget"])
    prepared = PreparedDataset.open(table["dataset"], args.workdir)
    rows = read_json(args.out) if args.out.is_file() else []
    done = {(r["model"], r["features"], r["variant"], r["seed"]) for r in rows}
    for model in args.models.split(","):
        for features in args.sets.split(","):
            base = table_cell_config(table, prepared, model, features, args.protocol)
            for seed in [int(s) for s in args.seeds.split(",")]:
                for variant in args.variants.split(","):
                    if (model, features, variant, seed) in done:
                        continue
                    train_changes, split_changes = variant_changes(variant)
                    config = replace(base, seed=seed, split=replace(base.split, **split_changes), **train_changes)
                    wall, cpu = time.perf_counter(), time.process_time()
                    figures = run_variant(config, args.workdir)
                    rows.append(
                        {
                            "dataset": table["dataset"],
                            "protocol": config.split.protocol,
                            "budget": budget.key,
                            "model": model,
                            "features": features,
                            "variant": variant,
                            "seed": seed,
                            **figures,
                            "cpu_s": time.process_time() - cpu,
                            "wall_s": time.perf_counter() - wall,
                        }
                    )
                    args.out.parent.mkdir(parents=True, exist_ok=True)
                    write_json_atomic(args.out, rows)
                    print(json.dumps(rows[-1]), flush=True)
    print(summary(rows))


def summary(rows: list[dict[str, Any]]) -> str:
    """Per cell (dataset, budget, model, set): each variant's mean ± std test accuracy over the seeds all its
    variants share."""
    variants = list(dict.fromkeys(r["variant"] for r in rows))
    lines = [
        "| dataset | budget | model | set | seeds | " + " | ".join(variants) + " |",
        "|---|---|---|---|---|" + "---|" * len(variants),
    ]
    cells = dict.fromkeys((r["dataset"], r["budget"], r["model"], r["features"]) for r in rows)
    for cell in cells:
        pick = [r for r in rows if (r["dataset"], r["budget"], r["model"], r["features"]) == cell]
        present = [v for v in variants if any(r["variant"] == v for r in pick)]
        seeds = set.intersection(*({r["seed"] for r in pick if r["variant"] == v} for v in present))
        texts = []
        for variant in variants:
            values = [r["test_accuracy"] for r in pick if r["variant"] == variant and r["seed"] in seeds]
            spread = f" ± {statistics.stdev(values):.4f}" if len(values) > 1 else ""
            texts.append(f"{statistics.fmean(values):.4f}{spread}" if values else "–")
        lines.append(f"| {' | '.join(cell)} | {','.join(map(str, sorted(seeds)))} | " + " | ".join(texts) + " |")
    calibrated = [r for r in rows if r.get("test_uncalibrated")]
    if calibrated:
        lines += [
            "",
            "| dataset | model | set | variant | seed | temperature | test ECE raw → calibrated | NLL | Brier |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for r in calibrated:
            raw, after = r["test_uncalibrated"], r["test_calibrated"]
            lines.append(
                f"| {r['dataset']} | {r['model']} | {r['features']} | {r['variant']} | {r['seed']} | "
                f"{r['temperature']:.3f} | {raw['ece']:.4f} → {after['ece']:.4f} | {raw['nll']:.4f} → "
                f"{after['nll']:.4f} | {raw['brier']:.4f} → {after['brier']:.4f} |"
            )
    return "\n".join(lines)


if __name__ == "__main__":
    main()
