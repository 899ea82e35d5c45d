"""Gradient boosting (LightGBM) on per-window summary features, early-stopped on the validation windows.

The booster is kept in LightGBM's own text format (`lightgbm.txt`); the feature settings (quantiles,
frequency bands) go into bundle.json.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import lightgbm
from numpy.typing import NDArray

from surfclass.baselines.base import window_features
from surfclass.baselines.summary import QUANTILES, band_edges, feature_names, summary_features
from surfclass.io import write_text_atomic
from surfclass.windows import WindowSet

MODEL_FILE = "lightgbm.txt"
DEFAULT_PARAMS: dict[str, Any] = {
    "n_estimators": 2000,
    "learning_rate": 0.05,
    "num_leaves": 31,
    "min_child_samples": 20,
    "colsample_bytree": 0.8,
    #: stop when the validation log-loss has not improved for this many rounds
    "early_stopping_rounds": 50,
    #: frequency bands of the spectral energy features
    "bands": 4,
}


class GBMModel:
    """A LightGBM booster over summary features of scaled windows."""

    def __init__(
        self,
        booster: lightgbm.Booster,
        bands: list[tuple[int, int]],
        quantiles: tuple[float, ...] = QUANTILES,
        rounds: int = 0,
        stopped_early: bool = False,
    ) -> None:
        self.booster = booster
        self.bands = bands
        self.quantiles = quantiles
        #: boosting rounds run and whether early stopping ended them (known after fitting only)
        self.rounds = rounds
        self.stopped_early = stopped_early

    def probabilities(self, windows: NDArray) -> NDArray:
        """Class probabilities (batch, classes) of scaled windows (batch, seq_len, channels)."""
        return self.booster.predict(summary_features(windows, self.bands, self.quantiles))

    def save(self, run_dir: Path) -> dict[str, Any]:
        """Write the booster as text; the state recorded in bundle.json."""
        write_text_atomic(run_dir / MODEL_FILE, self.booster.model_to_string())
        return {"file": MODEL_FILE, "bands": [list(b) for b in self.bands], "quantiles": list(self.quantiles)}

    def summary(self) -> dict[str, Any]:
        """Training figures: boosting rounds as epochs, the kept round as best epoch, feature and node counts."""
        trees = self.booster.dump_model()["tree_info"]
        return {
            "epochs": self.rounds,
            "best_epoch": self.booster.current_iteration(),
            "stopped_early": self.stopped_early,
            "features": self.booster.num_feature(),
            "trees": len(trees),
            "parameters": sum(2 * tree["num_leaves"] - 1 for tree in trees),
        }


def fit(
    train: WindowSet,
    val: WindowSet,
    columns: list[str],
    num_classes: int,
    params: dict[str, Any],
    seed: int,
    threads: int | None,
) -> GBMModel:
    """Boost on the training windows' summary features, early-stopped on the validation windows' log-loss."""
    bands = band_edges(train.seq_len, params["bands"])
    x_train = window_features(train, lambda x: summary_features(x, bands))
    x_val = window_features(val, lambda x: summary_features(x, bands))
    booster_params = {k: v for k, v in params.items() if k not in ("early_stopping_rounds", "bands")}
    classifier = lightgbm.LGBMClassifier(
        objective="multiclass",
        num_class=num_classes,
        random_state=seed,
        n_jobs=threads,
        deterministic=True,
        force_row_wise=True,
        verbose=-1,
        **booster_params,
    )
    classifier.fit(
        x_train,
        train.labels,
        eval_X=(x_val,),
        eval_y=(val.labels,),
        feature_name=feature_names(columns, bands),
        callbacks=[lightgbm.early_stopping(params["early_stopping_rounds"], verbose=False)],
    )
    # the kept rounds through the stored text format, so that predictions equal those of the loaded bundle
    booster = lightgbm.Booster(model_str=classifier.booster_.model_to_string())
    rounds = len(classifier.evals_result_["valid_0"]["multi_logloss"])
    return GBMModel(booster, bands, rounds=rounds, stopped_early=rounds < params["n_estimators"])


def load(run_dir: Path, model: dict[str, Any]) -> GBMModel:
    """The model saved by `GBMModel.save`."""
    state = model["state"]
    booster = lightgbm.Booster(model_str=(run_dir / state["file"]).read_text())
    return GBMModel(booster, [(lo, hi) for lo, hi in state["bands"]], tuple(state["quantiles"]))
