"""Leave-one-surface-out: how well a model trained without one surface tells that surface's windows apart.

    python benchmarks/open_set.py --workdir WORK --table results/borealtc/table.json --model cnn --set set_6 \
        --seeds 0 --out results/open-set/borealtc-cnn-set6.json

For each class in turn, the table's tuned cell (`surfclass.reproduce.runner.table_cell_config`, paper protocol)
is trained on the other classes only: their training windows (the scaler too), validation windows for early
stopping, the temperature and the rejection threshold (5 % of validation windows). The held-out class's test
windows are then scored against the known classes' test windows with three scores: the maximum calibrated
probability (what bundles reject with by default), the energy score and the Mahalanobis score on the penultimate
layer (class means and a shared covariance of training windows; `train --rejection mahalanobis`). Reported per
held-out class: AUROC, FPR at 95 % TPR, and at each bundle score's threshold (5 % of the validation windows'
scores) the known-class accuracy (all windows and accepted ones), the known windows rejected and the unknown
windows accepted. Rows already in `--out` are kept (the script resumes).
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from scipy.special import softmax

from surfclass.datasets.store import PreparedDataset
from surfclass.evaluation.calibration import calibration_figures, fit_temperature
from surfclass.evaluation.open_set import (
    FALSE_REJECTION,
    detection_figures,
    energy_score,
    max_probability,
    rejection_figures,
    rejection_threshold,
)
from surfclass.io import read_json, write_json_atomic
from surfclass.models import create_model
from surfclass.models.rejection import MahalanobisScore
from surfclass.reproduce.runner import table_cell_config
from surfclass.splits import get_split
from surfclass.splits.scaling import fit_scaler, scale
from surfclass.training.config import TrainConfig
from surfclass.training.fit import FitState, Fitter, fit, predict_array
from surfclass.windows import WindowSet

SCORES = ("max_probability", "energy", "mahalanobis")


def logits_and_features(model: torch.nn.Module, windows: WindowSet, batch_size: int) -> tuple[np.ndarray, np.ndarray]:
    """The logits and the penultimate activations (`model.embed`, the input of `model.head`) of every window."""
    model.eval()
    features = predict_array(model.embed, windows, batch_size, torch.device("cpu"))
    with torch.no_grad():
        return model.head(torch.from_numpy(features)).numpy(), features


def held_out_row(config: TrainConfig, prepared: PreparedDataset, held: int) -> dict[str, Any]:
    """Train `config` without class `held` and score its test windows against the known classes' ones."""
    view, features = prepared.feature_view(config.features)
    split = get_split(prepared, view.name, config.split)
    classes = prepared.classes
    known = [c for c in range(len(classes)) if c != held]
    codes = np.full(len(classes), -1, dtype=np.int64)
    codes[known] = np.arange(len(known))
    labels = codes[view.labels]

    def segments(role: str, keep_held: bool = False) -> np.ndarray:
        chosen = split.segments(role)
        return chosen[(view.labels[chosen[:, 0]] == held) == keep_held]

    train_segments = segments("train")
    rows = np.concatenate([np.arange(a, b) for a, b in train_segments])
    data = scale(fit_scaler(view.array(features.columns), rows), view.array(features.columns))
    length, stride = config.seq_len, config.train_stride
    train = WindowSet(data, labels, train_segments, length, stride)
    val = WindowSet(data, labels, segments("val"), length, stride)
    test_known = WindowSet(data, labels, segments("test"), length)
    test_unknown = WindowSet(data, np.zeros_like(labels), segments("test", keep_held=True), length)
    torch.manual_seed(config.seed)
    model = create_model(config.model, data.shape[1], len(known), length, **config.resolved_params())
    state = fit(Fitter(model, config, torch.device("cpu")), train, val, FitState(max_epochs=config.epochs))
    model.load_state_dict(state.best_state)

    val_logits, _ = logits_and_features(model, val, config.batch_size)
    temperature = fit_temperature(val_logits, val.labels)
    threshold = rejection_threshold(max_probability(softmax(val_logits / temperature, axis=1)), FALSE_REJECTION)
    _, train_features = logits_and_features(model, train, config.batch_size)
    mahalanobis = MahalanobisScore.fit(train_features, train.labels, len(known))
    with torch.no_grad():
        mahalanobis_threshold = rejection_threshold(
            mahalanobis(torch.from_numpy(logits_and_features(model, val, config.batch_size)[1])).numpy(),
            FALSE_REJECTION,
        )
    scores: dict[str, dict[str, np.ndarray]] = {}
    probabilities = {}
    for name, windows in (("known", test_known), ("unknown", test_unknown)):
        logits, penultimate = logits_and_features(model, windows, config.batch_size)
        probabilities[name] = softmax(logits / temperature, axis=1)
        scores[name] = {
            "max_probability": max_probability(probabilities[name]),
            "energy": energy_score(logits / temperature),
            "mahalanobis": mahalanobis(torch.from_numpy(penultimate)).detach().numpy(),
        }
    known = rejection_figures(probabilities["known"], test_known.labels, threshold)
    by_distance = rejection_figures(
        probabilities["known"], test_known.labels, mahalanobis_threshold, scores["known"]["mahalanobis"]
    )
    return {
        "held_out": classes[held],
        "known_test_windows": len(test_known),
        "unknown_test_windows": len(test_unknown),
        "epochs": state.epoch,
        "temperature": temperature,
        "threshold": threshold,
        "known_accuracy": float((probabilities["known"].argmax(axis=1) == test_known.labels).mean()),
        "known_accepted_accuracy": known["accepted_accuracy"],
        "known_rejected": known["rejected"],
        "unknown_accepted": float((scores["unknown"]["max_probability"] >= threshold).mean()),
        "mahalanobis_threshold": mahalanobis_threshold,
        "mahalanobis_known_rejected": by_distance["rejected"],
        "mahalanobis_known_accepted_accuracy": by_distance["accepted_accuracy"],
        "mahalanobis_unknown_accepted": float((scores["unknown"]["mahalanobis"] >= mahalanobis_threshold).mean()),
        "known_ece": calibration_figures(probabilities["known"], test_known.labels)["ece"],
        **{score: detection_figures(scores["known"][score], scores["unknown"][score]) for score in SCORES},
    }


def summary(rows: list[dict[str, Any]]) -> str:
    """A markdown table: one line per held-out class, then the mean. At the thresholds: MSP / Mahalanobis."""
    head = (
        "| held-out class | " + " | ".join(f"AUROC {s}" for s in SCORES) + " | FPR@95 MSP | known rejected | "
        "unknown accepted | known acc (accepted) |"
    )
    lines = [head, "|" + "---|" * (len(SCORES) + 5)]
    pairs = (("known_rejected", "mahalanobis_known_rejected"), ("unknown_accepted", "mahalanobis_unknown_accepted"))
    for row in [*rows, None]:
        if row is None:
            mean = {key: statistics.fmean(r[key] for r in rows) for pair in pairs for key in pair}
            cells = [
                "**mean**",
                *(f"{statistics.fmean(r[s]['auroc'] for r in rows):.3f}" for s in SCORES),
                f"{statistics.fmean(r['max_probability']['fpr_at_95_tpr'] for r in rows):.3f}",
                *(f"{mean[a]:.3f} / {mean[b]:.3f}" for a, b in pairs),
                f"{statistics.fmean(r['known_accuracy'] for r in rows):.4f} "
                f"({statistics.fmean(r['known_accepted_accuracy'] for r in rows):.4f})",
            ]
        else:
            cells = [
                row["held_out"],
                *(f"{row[s]['auroc']:.3f}" for s in SCORES),
                f"{row['max_probability']['fpr_at_95_tpr']:.3f}",
                *(f"{row[a]:.3f} / {row[b]:.3f}" for a, b in pairs),
                f"{row['known_accuracy']:.4f} ({row['known_accepted_accuracy']:.4f})",
            ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workdir", type=Path, required=True)
    parser.add_argument("--table", type=Path, required=True)
    parser.add_argument("--model", default="cnn")
    parser.add_argument("--set", dest="features", default="set_6")
    parser.add_argument("--seeds", default="0")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    torch.set_num_threads(1)
    table = read_json(args.table)
    prepared = PreparedDataset.open(table["dataset"], args.workdir)
    base = table_cell_config(table, prepared, args.model, args.features)
    rows = read_json(args.out) if args.out.is_file() else []
    done = {(r["held_out"], r["seed"]) for r in rows}
    for seed in [int(s) for s in args.seeds.split(",")]:
        for held, name in enumerate(prepared.classes):
            if (name, seed) in done:
                continue
            config = replace(base, seed=seed)
            cpu = time.process_time()
            row = held_out_row(config, prepared, held)
            rows.append(
                {
                    "dataset": table["dataset"],
                    "model": base.model,
                    "features": args.features,
                    "protocol": base.split.protocol,
                    "budget": table["budget"]["name"],
                    "seed": seed,
                    **row,
                    "cpu_s": time.process_time() - cpu,
                }
            )
            write_json_atomic(args.out, rows)
            print(f"{name} seed {seed}: AUROC MSP {row['max_probability']['auroc']:.3f}", flush=True)
    print(summary(rows))


if __name__ == "__main__":
    main()
