"""Does a validation-fitted temperature transfer to test? The validation temperature, its spread over
validation chunks, and the temperature the test windows would ask for, per tuned cell of a table.

    python benchmarks/calibration_transfer.py --workdir WORK --table results/borealtc/table.json --model cnn \
        --out results/calibration/borealtc-cnn-transfer.json

Each cell (`--model` × every feature set of the table, paper protocol, training seed 0) is trained as
`benchmarks/recipe.py --variants single` trains it (a finished run is reused). Its bundle's logits on the
validation and test windows then give: the temperature fitted on validation (what the bundle stores), a 90 %
interval of it over `--resamples` bootstrap resamplings of the validation chunks (how much it would move
with other validation chunks), and, as a diagnosis only, the temperature fitted on the test windows. When
the test temperature lies outside the validation interval, the validation and test chunks differ more than
drawing other chunks explains. Nothing here changes a bundle.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch
from scipy.special import softmax

import surfclass
from surfclass.datasets.store import PreparedDataset
from surfclass.evaluation.calibration import expected_calibration_error, fit_temperature
from surfclass.evaluation.chunks import assign_chunks
from surfclass.io import read_json, write_json_atomic
from surfclass.reproduce.runner import table_cell_config
from surfclass.training import train
from surfclass.training.fit import predict_logits
from surfclass.training.trainer import config_window_data


def role_logits(config, prepared: PreparedDataset, run_dir: Path) -> dict[str, tuple[np.ndarray, ...]]:
    """Per role (val, test): the bundle's logits, the labels and each window's chunk."""
    model = surfclass.load(run_dir).model  # the bare network: its logits, before the bundle's temperature
    data = config_window_data(config, prepared)
    out = {}
    for role in ("val", "test"):
        windows = data.windows[role]
        logits = predict_logits(model, windows, 1024, torch.device("cpu"))
        chunks = (
            assign_chunks(
                pd.DataFrame({"start": windows.starts, "order": np.arange(len(windows))}),
                data.split.chunks,
                data.seq_len,
            )
            .sort_values("order")["chunk"]
            .to_numpy()
        )
        out[role] = (logits, windows.labels, chunks)
    return out


def bootstrap_temperatures(logits, labels, chunks, resamples: int, seed: int) -> np.ndarray:
    """The temperature fitted on `resamples` resamplings (with replacement) of the chunks."""
    rng = np.random.default_rng(seed)
    unique = np.unique(chunks)
    rows = {c: np.flatnonzero(chunks == c) for c in unique}
    found = []
    for _ in range(resamples):
        picked = np.concatenate([rows[c] for c in rng.choice(unique, len(unique), replace=True)])
        found.append(fit_temperature(logits[picked], labels[picked]))
    return np.asarray(found)


def cell_row(config, prepared, workdir: Path, resamples: int) -> dict[str, Any]:
    run = train(config, workdir=workdir, resume=True, progress=False)
    roles = role_logits(config, prepared, run.path)
    (val_logits, val_labels, val_chunks), (test_logits, test_labels, test_chunks) = roles["val"], roles["test"]
    t_val, t_test = fit_temperature(val_logits, val_labels), fit_temperature(test_logits, test_labels)
    spread = bootstrap_temperatures(val_logits, val_labels, val_chunks, resamples, seed=0)
    low, high = np.percentile(spread, [5, 95])

    def ece(temperature: float) -> float:
        return expected_calibration_error(softmax(test_logits / temperature, axis=1), test_labels)

    return {
        "features": config.features,
        "run": run.path.name,
        "val_chunks": len(np.unique(val_chunks)),
        "test_chunks": len(np.unique(test_chunks)),
        "val_accuracy": float((val_logits.argmax(1) == val_labels).mean()),
        "test_accuracy": float((test_logits.argmax(1) == test_labels).mean()),
        "val_temperature": t_val,
        "val_temperature_interval": [float(low), float(high)],
        "test_temperature": t_test,
        "test_temperature_inside": bool(low <= t_test <= high),
        "test_ece": {"raw": ece(1.0), "val_temperature": ece(t_val), "test_temperature": ece(t_test)},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workdir", type=Path, required=True)
    parser.add_argument("--table", type=Path, required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--model", default="cnn")
    parser.add_argument("--sets", default="set_1,set_2,set_3,set_4,set_5,set_6")
    parser.add_argument("--resamples", type=int, default=200)
    args = parser.parse_args()
    torch.set_num_threads(1)
    table = read_json(args.table)
    prepared = PreparedDataset.open(table["dataset"], args.workdir)
    rows = []
    for features in args.sets.split(","):
        config = replace(table_cell_config(table, prepared, args.model, features), seed=0)
        row = cell_row(config, prepared, args.workdir, args.resamples)
        rows.append({"dataset": table["dataset"], "model": args.model, **row})
        print(json.dumps(rows[-1]), flush=True)
    write_json_atomic(args.out, rows)
    print("| set | val / test accuracy | T val [90 % over val chunks] | T test | test ECE raw / T val / T test |")
    print("|---|---|---|---|---|")
    for r in rows:
        low, high = r["val_temperature_interval"]
        e = r["test_ece"]
        outside = "" if r["test_temperature_inside"] else " (outside)"
        print(
            f"| {r['features']} | {r['val_accuracy']:.3f} / {r['test_accuracy']:.3f} | {r['val_temperature']:.2f} "
            f"[{low:.2f}, {high:.2f}] | {r['test_temperature']:.2f}{outside} "
            f"| {e['raw']:.4f} / {e['val_temperature']:.4f} / {e['test_temperature']:.4f} |"
        )


if __name__ == "__main__":
    main()
