"""Smoothed estimates over whole runs: window accuracy with and without a filter, and the delay until a change
of surface is recognised.

    python benchmarks/smoothing.py --workdir WORK --table results/borealtc/table.json --model cnn --set set_6 \
        --out results/smoothing/borealtc-cnn-set6.json

The table's tuned cell is trained under the `runs` protocol (whole runs in train, validation and test;
`surfclass train` with the table's window length, hyper-parameters and budget). Its bundle then classifies every
validation and test run as a robot would: a window every `--hop` rows, in time order, through each filter of
`--filters` (`surfclass.inference.smoothing`). The filter is chosen by its accuracy over the validation runs;
the test runs report all of them. Surface changes: for every test run, the next test run of another surface is
appended to it (their feature rows back to back) and the delay is the time from the first row of the second run
to the first estimate that names its surface (and the share of the second run's estimates that do). With
`--mixed MIXED/pro_00.csv` and a motors-only set (BorealTC `pro` view), the one BorealTC run that changes
surface is replayed too: its `terrain` column labels some rows, which give its accuracy and change delays.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch

import surfclass
from surfclass.datasets.store import PreparedDataset
from surfclass.io import read_json, write_json_atomic
from surfclass.reproduce.runner import table_cell_config
from surfclass.splits import get_split
from surfclass.training import train

FILTERS = "none,ema:0.5,ema:1,ema:2,hmm:0.05,hmm:0.2,hmm:1"


def role_runs(prepared: PreparedDataset, view_name: str, split_config, role: str) -> list[tuple[int, int, int]]:
    """(start, stop, label) rows of each whole run of a role of a runs-protocol split."""
    view = prepared.view(view_name)
    split = get_split(prepared, view_name, split_config)
    starts = split.segments(role)[:, 0]
    bounds = np.asarray(view.run_bounds)
    chosen = np.unique(np.searchsorted(bounds[:, 0], starts, side="right") - 1)
    return [(int(bounds[r, 0]), int(bounds[r, 1]), int(view.labels[bounds[r, 0]])) for r in chosen]


def run_probabilities(predictor, values: np.ndarray, hop: int) -> np.ndarray:
    """Probabilities of the windows ending at every `hop`-th row of unscaled feature rows (from row seq_len − 1)."""
    windows = np.lib.stride_tricks.sliding_window_view(values, predictor.seq_len, axis=0)[::hop].transpose(0, 2, 1)
    return predictor.predict_windows_proba(windows)


def filtered(predictor, probabilities: np.ndarray, spec: str, hop: int) -> np.ndarray:
    """The probabilities of one run's consecutive windows through the filter `spec` (`none`: unchanged)."""
    return predictor.smoothed(probabilities, hop, None if spec == "none" else spec)


def accuracy_by_filter(predictor, values, runs, filters, hop) -> dict[str, float]:
    """Window accuracy over whole runs (each filtered from a fresh state), per filter."""
    correct = dict.fromkeys(filters, 0)
    total = 0
    for start, stop, label in runs:
        probabilities = run_probabilities(predictor, values[start:stop], hop)
        total += len(probabilities)
        for spec in filters:
            correct[spec] += int((filtered(predictor, probabilities, spec, hop).argmax(axis=1) == label).sum())
    return {spec: correct[spec] / max(total, 1) for spec in filters}


def change_delays(predictor, values, runs, filters, hop) -> dict[str, dict[str, float]]:
    """Per filter: median and 90th-percentile delay (s) to name the second run's surface, the share of changes
    never named, and the share of the second runs' estimates that name it."""
    delays: dict[str, list[float]] = {spec: [] for spec in filters}
    shares: dict[str, list[float]] = {spec: [] for spec in filters}
    for i, (start, stop, label) in enumerate(runs):
        following = next((r for r in runs[i + 1 :] + runs[:i] if r[2] != label), None)
        if following is None:
            continue
        joined = np.concatenate([values[start:stop], values[following[0] : following[1]]])
        probabilities = run_probabilities(predictor, joined, hop)
        ends = np.arange(predictor.seq_len - 1, len(joined), hop)
        after = ends >= stop - start
        for spec in filters:
            named = filtered(predictor, probabilities, spec, hop).argmax(axis=1)[after] == following[2]
            hits = np.flatnonzero(named)
            boundary_rows = ends[after] - (stop - start)
            delays[spec].append(float(boundary_rows[hits[0]] / predictor.rate) if len(hits) else np.inf)
            shares[spec].append(float(named.mean()))
    out = {}
    for spec in filters:
        finite = [d for d in delays[spec] if np.isfinite(d)]
        out[spec] = {
            "changes": len(delays[spec]),
            "median_delay_s": float(np.median(finite)) if finite else float("nan"),
            "p90_delay_s": float(np.percentile(finite, 90)) if finite else float("nan"),
            "never_named": 1 - len(finite) / max(len(delays[spec]), 1),
            "named_share": statistics.fmean(shares[spec]) if shares[spec] else float("nan"),
        }
    return out


def mixed_run(predictor, path: Path, filters: list[str]) -> dict[str, Any]:
    """The BorealTC MIXED run (motors only; its `terrain` column labels some rows): per filter, the accuracy of
    the windows whose last row is labelled, and the delay to name each labelled stretch whose surface differs
    from the previous labelled stretch (from its first row; never named within the stretch: not counted)."""
    frame = pd.read_csv(path)
    terrain = frame.pop("terrain").fillna("").str.lower().to_numpy()
    table = predictor.predict_table(frame, hop=1)
    rows, times = table["row"].to_numpy(), table["time"].to_numpy()
    truth = terrain[rows]
    probabilities = table.filter(like="p_").to_numpy()
    stretches = [(k, t) for k, t in enumerate(terrain) if t and (k == 0 or terrain[k - 1] != t)]
    pairs = zip(stretches[1:], stretches[:-1], strict=True)
    changes = [(k, label) for (k, label), (_, before) in pairs if label != before]
    out: dict[str, Any] = {"labelled_windows": int((truth != "").sum()), "changes": len(changes)}
    classes = np.asarray(predictor.classes)
    for spec in filters:
        named = classes[filtered(predictor, probabilities, spec, 1).argmax(axis=1)]
        delays = []
        for start, label in changes:
            other = np.flatnonzero(terrain[start:] != label)
            stop = start + (other[0] if len(other) else len(terrain) - start)
            hits = np.flatnonzero((rows >= start) & (rows < stop) & (named == label))
            if len(hits):
                delays.append(float(times[hits[0]] - frame["time"].to_numpy()[start]))
        out[spec] = {
            "accuracy": float((named[truth != ""] == truth[truth != ""]).mean()),
            "median_delay_s": float(np.median(delays)) if delays else float("nan"),
            "named_changes": len(delays),
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workdir", type=Path, required=True)
    parser.add_argument("--table", type=Path, required=True)
    parser.add_argument("--model", default="cnn")
    parser.add_argument("--set", dest="features", default="set_6")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--hop", type=int, default=10)
    parser.add_argument("--filters", default=FILTERS)
    parser.add_argument("--mixed", type=Path, help="BorealTC MIXED/pro_00.csv (motors-only bundles: a pro-view set)")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    torch.set_num_threads(1)
    filters = args.filters.split(",")
    table = read_json(args.table)
    prepared = PreparedDataset.open(table["dataset"], args.workdir)
    cpu = time.process_time()
    config = table_cell_config(table, prepared, args.model, args.features, protocol="runs")
    config = replace(config, seed=args.seed)
    run = train(config, workdir=args.workdir, resume=True, progress=False)
    predictor = surfclass.load(run.path)
    view_name = predictor.meta["view"]["name"]
    values = prepared.view(view_name).array(predictor.feature_names)
    val_runs = role_runs(prepared, view_name, config.split, "val")
    test_runs = role_runs(prepared, view_name, config.split, "test")
    val = accuracy_by_filter(predictor, values, val_runs, filters, args.hop)
    chosen = max(filters, key=lambda spec: val[spec])
    result: dict[str, Any] = {
        "dataset": table["dataset"],
        "model": config.model,
        "features": args.features,
        "protocol": "runs",
        "budget": table["budget"]["name"],
        "seed": args.seed,
        "run": run.path.name,
        "hop": args.hop,
        "step_s": args.hop / predictor.rate,
        "val_runs": len(val_runs),
        "test_runs": len(test_runs),
        "val_accuracy": val,
        "chosen_on_val": chosen,
        "test_accuracy": accuracy_by_filter(predictor, values, test_runs, filters, args.hop),
        "changes": change_delays(predictor, values, test_runs, filters, args.hop),
        **({"mixed": mixed_run(predictor, args.mixed, filters)} if args.mixed else {}),
        "cpu_s": time.process_time() - cpu,
    }
    write_json_atomic(args.out, result)
    print(f"{table['dataset']} {args.model} {args.features}: chosen on validation {chosen}")
    print("| filter | val accuracy | test accuracy | median delay (s) | p90 delay (s) | never named | named share |")
    print("|---|---|---|---|---|---|---|")
    for spec in filters:
        change = result["changes"][spec]
        print(
            f"| {spec} | {val[spec]:.4f} | {result['test_accuracy'][spec]:.4f} | {change['median_delay_s']:.2f} | "
            f"{change['p90_delay_s']:.2f} | {change['never_named']:.2f} | {change['named_share']:.3f} |"
        )
    if args.mixed:
        mixed = result["mixed"]
        print(f"MIXED run: {mixed['labelled_windows']} labelled windows, {mixed['changes']} changes of surface")
        for spec in filters:
            m = mixed[spec]
            delay = f"median delay {m['median_delay_s']:.2f} s ({m['named_changes']} named)"
            print(f"  {spec}: accuracy {m['accuracy']:.4f}, {delay}")


if __name__ == "__main__":
    main()
