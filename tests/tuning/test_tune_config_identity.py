"""A study's name and identity are its key in an Optuna storage and in committed tables: however `TuneConfig`
is built, they stay these literal values (captured before `TuneConfig` came to hold a `TrainConfig`)."""

import pytest

from surfclass.errors import ConfigError
from surfclass.splits import SplitConfig
from surfclass.training.config import TrainConfig
from surfclass.tuning import TuneConfig

BASE = {"dataset": "borealtc", "model": "cnn", "features": "set_1"}
PAPER = {
    "protocol": "paper",
    "chunk_seconds": 10.0,
    "test_fraction": 0.2,
    "val_fraction": 0.2,
    "proxy_fraction": 0.4,
    "proxy_val_fraction": 0.2,
    "gap_seconds": 0.0,
    "seed": 69,
}
IDENTITY = {
    "dataset": "borealtc",
    "model": "cnn",
    "features": "set_1",
    "stage": "params",
    "split": PAPER,
    "seq_len": None,
    "epochs": 20,
    "batch_size": 256,
    "train_stride": 1,
    "resample_train": False,
}

#: case: (options beside BASE, study name, identity as IDENTITY updated by these keys, in this key order)
CASES = {
    "default": ({}, "borealtc-cnn-set_1-paper-params", {}),
    "stage_seq_len": ({"stage": "seq_len"}, "borealtc-cnn-set_1-paper-seq_len", {"stage": "seq_len"}),
    "protocol_runs": (
        {"split": SplitConfig(protocol="runs")},
        "borealtc-cnn-set_1-runs-params",
        {"split": {**PAPER, "protocol": "runs"}},
    ),
    "kfold_fold_2": (
        {"split": SplitConfig(protocol="kfold", fold=2)},
        "borealtc-cnn-set_1-kfold-params-test2of5",
        {"split": {**PAPER, "protocol": "kfold", "folds": 5, "fold": 2}},
    ),
    "resample_train": (
        {"resample_train": True},
        "borealtc-cnn-set_1-paper-params-resampled",
        {"resample_train": True},
    ),
    "grad_clip": ({"grad_clip": 1.0}, "borealtc-cnn-set_1-paper-params-clip1", {"grad_clip": 1.0}),
    "design_sobol": ({"design": "sobol"}, "borealtc-cnn-set_1-paper-params-sobol", {"design": "sobol"}),
    "tag": ({"tag": "budget-a1b2c3"}, "borealtc-cnn-set_1-paper-params-budget-a1b2c3", {}),
    "seq_len": ({"seq_len": 40}, "borealtc-cnn-set_1-paper-params", {"seq_len": 40}),
    "train_stride": ({"train_stride": 40}, "borealtc-cnn-set_1-paper-params", {"train_stride": 40}),
    "batch_size": ({"batch_size": 128}, "borealtc-cnn-set_1-paper-params", {"batch_size": 128}),
    "gru_alias": ({"model": "gru"}, "borealtc-rnn-set_1-paper-params", {"model": "rnn"}),
    "split_seed_chunks": (
        {"split": SplitConfig(seed=7, chunk_seconds=5.0, gap_seconds=1.0)},
        "borealtc-cnn-set_1-paper-params-chunk5s-seed7-949d0c02",
        {"split": {**PAPER, "chunk_seconds": 5.0, "gap_seconds": 1.0, "seed": 7}},
    ),
    "budget_mix": (
        {
            "stage": "seq_len",
            "trials": 12,
            "epochs": 6,
            "seed": 3,
            "threads": 2,
            "split": SplitConfig(protocol="runs-kfold", folds=3, fold=1),
            "resample_train": True,
            "grad_clip": 0.5,
            "design": "sobol",
            "tag": "t",
            "heartbeat_interval": 10,
            "grace_period": 40,
        },
        "borealtc-cnn-set_1-runs-kfold-seq_len-test1of3-827709ef-resampled-clip0.5-sobol-t",
        {
            "stage": "seq_len",
            "split": {**PAPER, "protocol": "runs-kfold", "folds": 3, "fold": 1},
            "epochs": 6,
            "resample_train": True,
            "design": "sobol",
            "grad_clip": 0.5,
        },
    ),
}


def build(**options) -> TuneConfig:
    return TuneConfig.from_options(**{**BASE, **options})


@pytest.mark.parametrize("case", CASES)
def test_study_name_and_identity_stay_as_they_were(case):
    options, name, changed = CASES[case]
    config = build(**options)
    assert config.study_name == name
    assert list(config.identity().items()) == list({**IDENTITY, **changed}.items())  # the key order too


def test_a_study_holds_how_each_trial_trains():
    config = build(stage="seq_len", epochs=6, seed=3, threads=2, trials=12, tag="t")
    assert config == TuneConfig(
        TrainConfig(**BASE, epochs=6, extend_epochs=0, early_stopping=6, seed=3, threads=2),
        stage="seq_len",
        trials=12,
        tag="t",
    )
    assert build().train == TrainConfig(**BASE, epochs=20, extend_epochs=0, early_stopping=20)  # the trial budget
    assert config.to_dict()["train"] == config.train.to_dict() and config.to_dict()["trials"] == 12


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"trials": 0}, "trials must be >= 1, got 0"),
        ({"epochs": 0}, "epochs must be >= 1, got 0"),
        ({"batch_size": 0}, "batch_size must be >= 1, got 0"),
        ({"train_stride": 0}, "train_stride must be >= 1, got 0"),
        ({"stage": "length"}, "unknown stage 'length'; expected one of seq_len, params"),
        ({"design": "grid"}, "unknown design 'grid'; expected one of random, sobol"),
        (
            {"heartbeat_interval": 30, "grace_period": 30},
            "grace_period (30 s) must be longer than heartbeat_interval (30 s), or live trials count as dead",
        ),
        (
            {"extend_epochs": 5},
            "a trial trains its 20 epochs without extension or early stopping; got extend_epochs 5 and "
            "early_stopping 20 (give 0 and >= epochs)",
        ),
        (
            {"lr": 0.01, "label_smoothing": 0.1},
            "a study trains with the default lr, label_smoothing, not lr 0.01, label_smoothing 0.1",
        ),
    ],
)
def test_a_bad_study_is_one_config_error(options, message):
    with pytest.raises(ConfigError) as error:
        build(**options)
    assert str(error.value) == message
