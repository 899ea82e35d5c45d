"""Baseline runs: the deep runs' directory and metrics, bundles that reproduce their run, no pickle,
clear errors, and accuracy on the real BorealTC data."""

import json
import sys

import numpy as np
import pandas as pd
import pytest
from scipy.special import softmax
from sklearn.metrics import confusion_matrix
from typer.testing import CliRunner

import surfclass
from surfclass.cli import app
from surfclass.datasets.store import PreparedDataset
from surfclass.errors import ConfigError
from surfclass.inference.evaluate import evaluate_bundle
from surfclass.locks import LOCK_FILE
from surfclass.models import BASELINES, is_baseline, list_models
from surfclass.splits import SplitConfig
from surfclass.training import TrainConfig, train
from surfclass.training.data import window_data
from tests.baselines.conftest import fixture_config

#: the training figures every run's metrics.json holds (the deep runs' keys)
TRAINING_KEYS = {
    "epochs",
    "best_epoch",
    "best_val_loss",
    "extended",
    "stopped_early",
    "seconds_this_session",
    "seconds_total",
    "train_windows",
    "parameters",
}
#: the fields every bundle.json holds
META_KEYS = {
    "format",
    "model",
    "dataset",
    "classes",
    "features",
    "view",
    "seq_len",
    "scaler",
    "split",
    "data_fingerprint",
    "definition",
    "prepare_options",
    "train_config",
    "metrics",
    "surfclass_version",
    "versions",
}


def test_names_are_not_in_the_model_registry():
    assert BASELINES == ("gbm", "minirocket") and all(map(is_baseline, BASELINES))
    assert not set(BASELINES) & set(list_models()) and not is_baseline("cnn")


def test_run_directory_and_metrics_match_the_deep_runs(baseline_run):
    metrics = json.loads((baseline_run.path / "metrics.json").read_text())
    assert metrics == baseline_run.metrics
    for role in ("val", "test"):
        assert {"loss", "accuracy", "windows", "per_class", "macro", "weighted", "confusion"} <= set(metrics[role])
    assert set(metrics["training"]) >= TRAINING_KEYS and metrics["training"]["features"] > 0
    meta = json.loads((baseline_run.path / "bundle.json").read_text())
    assert set(meta) >= META_KEYS and meta["metrics"] == metrics and "state" in meta["model"]
    assert meta["seq_len"] == {"minirocket": 8, "gbm": 20}[meta["model"]["name"]]  # pro: the CNN length by default
    assert (baseline_run.path / "confusion.png").stat().st_size > 0
    rejection = metrics["rejection"]  # a baseline rejects like a deep model, with its own probabilities
    # about 5 % of its validation windows are rejected (few windows and tied probabilities here: not exactly 5 %)
    assert meta["rejection"]["threshold"] == rejection["threshold"] and 0.01 <= rejection["val"]["rejected"] <= 0.1
    again = train(TrainConfig.from_dict(meta["train_config"]), workdir=baseline_run.path.parents[2], progress=False)
    assert again.status == "complete" and again.metrics == metrics


def test_bundle_holds_no_pickle(baseline_run):
    files = {p.name for p in baseline_run.path.iterdir()}
    state = {"minirocket": {"model.safetensors"}, "gbm": {"lightgbm.txt"}}[baseline_run.path.name.split("-")[0]]
    written = {
        "bundle.json",
        "config.json",
        "metrics.json",
        "confusion.png",
        "reliability.png",
        "test_predictions.parquet",
    }
    assert files == {*written, LOCK_FILE, *state}
    for path in baseline_run.path.iterdir():
        assert not path.read_bytes().startswith(b"\x80"), f"{path.name} looks like a pickle"


def test_bundle_reproduces_the_runs_test_predictions(baseline_run, baseline_work):
    predictor = surfclass.load(baseline_run.path)
    meta = predictor.meta
    prepared = PreparedDataset.open("borealtc", baseline_work)
    data = window_data(prepared, meta["features"]["name"], SplitConfig(**meta["split"]["config"]), predictor.seq_len)
    test = data.windows["test"]
    raw = data.view.array(predictor.feature_names)[test.starts[:, None] + np.arange(predictor.seq_len)]
    probabilities = predictor.predict_windows_proba(raw)
    direct = np.concatenate([predictor.model.probabilities(x) for x, _ in test.batches(4096)])
    temperature = meta["model"]["temperature"]  # fitted on validation windows, the logits being log-probabilities
    assert temperature == baseline_run.metrics["calibration"]["temperature"] and temperature != 1.0
    by_hand = softmax(np.log(np.clip(direct, 1e-12, None)) / temperature, axis=1)
    np.testing.assert_allclose(probabilities, by_hand, rtol=1e-5, atol=1e-7)  # raw windows through the scaler
    np.testing.assert_array_equal(probabilities.argmax(axis=1), direct.argmax(axis=1))  # calibration keeps labels
    stored = pd.read_parquet(baseline_run.path / "test_predictions.parquet")
    columns = [f"p_{c}" for c in predictor.classes]
    np.testing.assert_allclose(stored[columns].to_numpy(), probabilities, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(probabilities.sum(axis=1), 1.0, rtol=1e-6)
    labels = predictor.predict_windows(raw)
    codes = np.searchsorted(predictor.classes, labels)
    confusion = confusion_matrix(test.labels, codes, labels=range(len(predictor.classes)))
    assert confusion.tolist() == baseline_run.metrics["test"]["confusion"]
    again = surfclass.load(baseline_run.path / "bundle.json")
    np.testing.assert_array_equal(again.predict_windows_proba(raw[:100]), probabilities[:100])


def test_evaluate_reproduces_the_stored_test_metrics(baseline_run, baseline_work):
    evaluated = evaluate_bundle(baseline_run.path, workdir=baseline_work)
    stored = baseline_run.metrics["test"]
    assert evaluated["accuracy"] == stored["accuracy"] and evaluated["confusion"] == stored["confusion"]
    assert evaluated["per_class"] == stored["per_class"]


def test_frames_and_streams_work_unchanged(baseline_run, baseline_source):
    predictor = surfclass.load(baseline_run.path)
    motors = pd.read_csv(baseline_source / "SNOW" / "pro_00.csv")
    streams = {"motors": motors}
    if len(predictor.inputs.sources) > 1:
        streams["imu"] = pd.read_csv(baseline_source / "SNOW" / "imu_00.csv").iloc[:600]
        streams["motors"] = motors.iloc[:40]
    table = predictor.predict_table(**streams, hop=3)
    assert len(table) > 10 and set(table["label"]) <= set(predictor.classes)
    stream = predictor.stream(hop=3)
    events = sorted(
        (
            (t, rank, name, row)
            for rank, name in enumerate(sorted(streams, reverse=True))  # motors before imu at equal times
            for t, row in zip(streams[name]["time"], streams[name].drop(columns="time").to_numpy(), strict=True)
        ),
        key=lambda event: event[:2],
    )
    outputs = [stream.push(t, row, stream=name if len(streams) > 1 else None) for t, _, name, row in events]
    streamed = [o for o in outputs if o is not None][: len(table)]
    assert [o.label for o in streamed] == table["label"].tolist()
    np.testing.assert_allclose(np.stack([o.probabilities for o in streamed]), table.filter(like="p_"), atol=1e-6)


def test_unknown_parameters_are_refused(baseline_work):
    message = r"baseline 'gbm' has no parameter\(s\) 'hidden_dim'; valid ones: n_estimators"
    with pytest.raises(ConfigError, match=message):
        train(fixture_config("gbm", params={"hidden_dim": 8}), workdir=baseline_work, progress=False)


@pytest.mark.parametrize(("model", "package"), [("minirocket", "aeon"), ("gbm", "lightgbm")])
def test_missing_extra_is_one_clear_line(baseline_work, baseline_run, monkeypatch, model, package):
    monkeypatch.setitem(sys.modules, package, None)  # import now fails as if it were not installed
    message = f'the {model} baseline needs the {package} package: pip install "surfclass[baselines]"'
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
        train(fixture_config(model, seed=99), workdir=baseline_work, progress=False)
    args = ["train", "borealtc", "--model", model, "--features", "set_1", "--seed", "98"]
    result = CliRunner().invoke(app, [*args, "--workdir", str(baseline_work)])
    assert result.exit_code == 2 and result.output.strip() == f"error: {message}"
    if baseline_run.path.name.startswith(model):
        with pytest.raises(ConfigError, match="surfclass\\[baselines\\]"):
            surfclass.load(baseline_run.path)


def test_cli_trains_a_baseline_and_lists_baselines_as_valid_models(baseline_work):
    args = ["train", "borealtc", "--features", "set_1", "--chunk-seconds", "5", "--train-stride", "16"]
    args += ["--threads", "1", "--workdir", str(baseline_work)]
    result = CliRunner().invoke(app, [*args, "--model", "gbm", "--json"])
    assert result.exit_code == 0, result.output
    assert 0 <= json.loads(result.stdout)["metrics"]["test"]["accuracy"] <= 1
    wrong = CliRunner().invoke(app, [*args, "--model", "forest"])
    assert wrong.exit_code == 2 and "valid models: cnn, mamba, rnn, transformer, gbm, minirocket" in wrong.output


@pytest.mark.parametrize(("model", "stride"), [("gbm", 4), ("minirocket", 12)])
def test_baselines_learn_borealtc_set_1(borealtc, real_workdir, model, stride):
    config = TrainConfig(dataset="borealtc", model=model, features="set_1", train_stride=stride, threads=1)
    result = train(config, workdir=real_workdir, progress=False)
    assert result.metrics["test"]["accuracy"] >= 0.8, result.metrics["test"]["accuracy"]
    assert result.metrics["training"]["train_windows"] > 2000 and result.metrics["test"]["windows"] > 8000


def test_export_and_latency_benchmark_refuse_a_baseline_bundle(baseline_run):
    from surfclass.bench.latency import bench_latency
    from surfclass.inference.onnx import export_onnx

    model = json.loads((baseline_run.path / "bundle.json").read_text())["model"]["name"]
    message = f"{model} is a classical baseline: ONNX export and the latency benchmark are for the PyTorch models"
    with pytest.raises(ConfigError, match=message):
        export_onnx(baseline_run.path)
    with pytest.raises(ConfigError, match=message):
        bench_latency(baseline_run.path, repeats=1, pushes=1)
