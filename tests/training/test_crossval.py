"""Cross-validation: every window tested once, folds pooled into one result, the CLI, and a spec dataset end to end."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from surfclass.cli import app
from surfclass.datasets.store import PreparedDataset
from surfclass.errors import ConfigError
from surfclass.evaluation.calibration import calibration_figures
from surfclass.evaluation.chunks import read_predictions
from surfclass.splits import SplitConfig, get_split
from surfclass.training import TrainConfig
from surfclass.training.crossval import CROSSVAL_FILE, cross_validate
from surfclass.training.data import window_data
from tests.datasets.borealtc_fixtures import prepared_borealtc_fixture

REPO = Path(__file__).resolve().parents[2]
runner = CliRunner()


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return prepared_borealtc_fixture(tmp_path_factory.mktemp("crossval"))


@pytest.mark.parametrize("protocol", ["kfold", "runs-kfold"])
def test_every_window_is_tested_once_and_the_folds_pool(workdir, protocol):
    # three runs per class: a runs-kfold fold keeps two for training and validation, so validation takes half
    split = SplitConfig(protocol=protocol, chunk_seconds=5.0, folds=3, val_fraction=0.2 if protocol == "kfold" else 0.5)
    config = TrainConfig(
        dataset="borealtc", model="cnn", features="set_1", split=split, epochs=2, extend_epochs=0, threads=1
    )
    result = cross_validate(config, workdir=workdir, progress=False)
    prepared = PreparedDataset.open("borealtc", workdir)
    starts = np.concatenate([read_predictions(path)["start"].to_numpy() for path in result.folds])
    seq_len = json.loads((result.folds[0] / "bundle.json").read_text())["seq_len"]
    every = window_data(prepared, "set_1", split, seq_len, roles=("test",)).windows["test"]  # fold 0's windows …
    view = prepared.view("pro")
    all_chunks = get_split(prepared, "pro", split).chunks
    lengths = all_chunks["stop"] - all_chunks["start"]
    expected = int(np.maximum(lengths - seq_len + 1, 0).sum())
    assert len(starts) == len(set(starts)) == expected  # … and all folds together: every window of every chunk once
    assert set(every.starts) <= set(starts)
    pooled = result.result["pooled"]
    assert pooled["windows"] == expected and len(result.result["per_fold"]) == 3
    assert sum(f["test_windows"] for f in result.result["per_fold"]) == expected
    tests = [json.loads((path / "metrics.json").read_text())["test"] for path in result.folds]
    assert pooled["confusion"] == np.sum([t["confusion"] for t in tests], axis=0).tolist()
    for test in tests:  # every run reports its own interval over its test chunks and its votes
        assert test["intervals"]["accuracy"][0] <= test["accuracy"] <= test["intervals"]["accuracy"][1]
        assert test["voting"]["chunk"]["chunks"] < pooled["voting"]["chunk"]["chunks"]
    low, high = pooled["intervals"]["accuracy"]
    assert low <= pooled["accuracy"] <= high
    assert set(pooled["voting"]["span"]) == {"1s", "2s", "5s"}
    assert pooled["voting"]["chunk"]["chunks"] == int((lengths >= seq_len).sum())
    # the pooled calibration figures are those of the folds' calibrated test probabilities, all together
    frames = pd.concat([read_predictions(path) for path in result.folds])
    figures = calibration_figures(frames.filter(like="p_").to_numpy(), frames["label"].to_numpy())
    assert pooled["calibration"] == pytest.approx(figures)
    if protocol == "runs-kfold":  # no run in two subsets of any fold
        for fold in split.test_fold_configs():
            chunks = get_split(prepared, "pro", fold).chunks
            assert chunks.groupby("run")["subset"].nunique().max() == 1
    assert (result.path / CROSSVAL_FILE).is_file() and (result.path / "confusion.png").stat().st_size > 0
    assert len(view.run_ids) == 15
    again = cross_validate(config, workdir=workdir, progress=False)  # finished folds are reused
    assert again.result == result.result


def test_cross_validation_needs_a_kfold_protocol(workdir):
    with pytest.raises(ConfigError, match="cross-validation needs the kfold or runs-kfold protocol, not 'paper'"):
        cross_validate(TrainConfig(dataset="borealtc", model="cnn", features="set_1"), workdir=workdir)


def test_example_robot_cross_validates_end_to_end(tmp_path):
    subprocess.run(
        [
            sys.executable,
            str(REPO / "examples" / "make_example_logs.py"),
            str(tmp_path / "logs"),
            "--runs",
            "4",
            "--seconds",
            "40",
        ],
        check=True,
        capture_output=True,
    )
    spec = tmp_path / "my_robot.yaml"
    spec.write_text((REPO / "examples" / "my_robot.yaml").read_text())
    work = str(tmp_path / "work")
    prepared = runner.invoke(app, ["prepare", "--spec", str(spec), "--workdir", work])
    assert prepared.exit_code == 0, prepared.output
    args = ["train", "my-robot", "--model", "cnn", "--features", "energy_imu", "--protocol", "kfold", "--folds", "3"]
    result = runner.invoke(app, [*args, "--chunk-seconds", "5", "--epochs", "2", "--threads", "1", "--workdir", work])
    assert result.exit_code == 0, result.output
    assert "pooled test accuracy" in result.stdout and "chunk votes: majority" in result.stdout
    refused = runner.invoke(app, [*args[:6], "--protocol", "paper", "--folds", "3", "--workdir", work])
    assert refused.exit_code == 2 and "folds and fold apply to the kfold and runs-kfold protocols" in refused.stderr


def test_a_fold_run_without_test_predictions_is_named(workdir):
    split = SplitConfig(protocol="kfold", chunk_seconds=5.0, folds=2)
    config = TrainConfig(
        dataset="borealtc", model="cnn", features="set_1", split=split, epochs=1, extend_epochs=0, threads=1
    )
    first = cross_validate(config, workdir=workdir, progress=False)
    (first.folds[1] / "test_predictions.parquet").unlink()  # as a run of an older surfclass
    with pytest.raises(ConfigError, match=r"has no test_predictions.parquet \(trained by an older surfclass\)"):
        cross_validate(config, workdir=workdir, progress=False)
