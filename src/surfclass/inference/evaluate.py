"""Re-evaluate a bundle on its own split of the prepared data, through the bundle's predictor (`surfclass evaluate`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from surfclass.datasets.store import PreparedDataset
from surfclass.errors import ConfigError
from surfclass.evaluation.calibration import calibration_figures
from surfclass.evaluation.metrics import classification_metrics
from surfclass.evaluation.open_set import rejection_figures
from surfclass.inference.bundle import load
from surfclass.splits import SplitConfig, get_split
from surfclass.windows import WindowSet


def evaluate_bundle(
    path: str | Path, role: str = "test", workdir: str | Path | None = None, batch_size: int = 4096
) -> dict[str, Any]:
    """Metrics of a bundle on one role of the split it was trained with (raw data → bundle scaler → model), with
    the calibration figures (ECE, NLL, Brier score) of its probabilities at the bundle's temperature."""
    predictor = load(path)
    meta = predictor.meta
    split_meta = meta.get("split")
    if not isinstance(meta.get("data_fingerprint"), str) or not (
        isinstance(split_meta, dict) and isinstance(split_meta.get("config"), dict) and "protocol" in split_meta
    ):
        raise ConfigError(
            f"{predictor.path}: bundle.json lacks the split (`split.config`, `split.protocol`) or the data fingerprint"
            " it was trained with, which evaluation needs (it still predicts)"
        )
    prepared = PreparedDataset.open(meta["dataset"], workdir)
    if prepared.fingerprint != meta["data_fingerprint"]:
        raise ConfigError(
            f"the prepared {meta['dataset']} data differs from the data this bundle was trained on "
            f"(fingerprint {prepared.fingerprint[:12]} vs {meta['data_fingerprint'][:12]}); re-prepare it from "
            f"the same inputs and options"
        )
    view = prepared.view(meta["view"]["name"])
    try:
        split_config = SplitConfig(**split_meta["config"])
    except TypeError as exc:
        raise ConfigError(f"{predictor.path}: bundle.json's split.config is not a split ({exc})") from None
    split = get_split(prepared, view.name, split_config)
    segments = split.segments(role)
    windows = WindowSet(view.array(predictor.feature_names), view.labels, segments, predictor.seq_len)
    if len(windows) == 0:
        longest = int((segments[:, 1] - segments[:, 0]).max()) if len(segments) else 0
        raise ConfigError(
            f"{predictor.path}: the {role} role of its {meta['split']['protocol']}-protocol split holds no window of "
            f"{predictor.seq_len} rows ({len(segments)} segment(s), the longest {longest} rows); nothing to evaluate"
        )
    scored = [predictor.predict_windows_scored(x) for x, _ in windows.batches(batch_size)]
    probabilities, scores = np.concatenate([p for p, _ in scored]), np.concatenate([s for _, s in scored])
    return {
        "bundle": str(predictor.path),
        "role": role,
        "protocol": meta["split"]["protocol"],
        "split_seed": meta["split"]["config"]["seed"],
        "train_seed": meta["train_config"]["seed"],
        **classification_metrics(windows.labels, probabilities.argmax(axis=1), predictor.classes),
        "calibration": {
            "temperature": predictor.temperature,
            **calibration_figures(probabilities, windows.labels),
        },
        **(
            {
                "rejection": {
                    "score": predictor.rejection_score,
                    **rejection_figures(probabilities, windows.labels, predictor.threshold, scores),
                }
            }
            if predictor.threshold is not None
            else {}
        ),
    }
