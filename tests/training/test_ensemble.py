"""Cross-fitted ensembles: members equal separately fitted models on their folds, early stopping per member,
out-of-fold validation, averaged probabilities, bundles, ONNX and resume after an interruption."""

import importlib.util
import json
from dataclasses import replace

import numpy as np
import pytest
import torch
from safetensors.torch import load_file
from scipy.special import softmax

import surfclass
from surfclass.datasets.store import PreparedDataset
from surfclass.errors import ConfigError
from surfclass.evaluation.metrics import classification_metrics
from surfclass.inference import WEIGHTS_FILE
from surfclass.models import create_model
from surfclass.models.ensemble import Ensemble
from surfclass.splits import SplitConfig
from surfclass.training import TrainConfig, train
from surfclass.training.data import scaled_data, window_data
from surfclass.training.fit import FitState, Fitter, fit
from tests.datasets.borealtc_fixtures import prepared_borealtc_fixture

K = 3
CONFIG = TrainConfig(
    dataset="borealtc",
    model="cnn",
    features="set_6",
    split=SplitConfig(chunk_seconds=5.0),
    seq_len=20,
    epochs=12,
    extend_epochs=0,
    early_stopping=2,
    lr=1e-2,
    train_stride=4,
    seed=2,
    ensemble=K,
    threads=1,
)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return prepared_borealtc_fixture(tmp_path_factory.mktemp("ensemble"))


@pytest.fixture(scope="module")
def run(workdir):
    return train(CONFIG, workdir=workdir, progress=False)


def member_windows(prepared, fold):
    """Member `fold`'s windows, built step by step: the scaler of all non-test rows, the fold's split."""
    scaled = scaled_data(prepared, "set_6", CONFIG.split, fit_role=("train", "val"))
    member = CONFIG.member(fold)
    strides = {"train": 4, "val": 4}
    return member, window_data(prepared, "set_6", member.split, 20, strides=strides, scaled=scaled)


def test_members_equal_models_fitted_separately_on_their_folds(run, workdir):
    prepared = PreparedDataset.open("borealtc", workdir)
    weights = load_file(str(run.path / WEIGHTS_FILE))
    members = run.metrics["training"]["members"]
    assert [m["fold"] for m in members] == [0, 1, 2] and [m["seed"] for m in members] == [6, 7, 8]
    for fold in range(K):
        member, data = member_windows(prepared, fold)
        torch.manual_seed(member.seed)
        model = create_model("cnn", 11, 5, 20)
        state = fit(
            Fitter(model, member, torch.device("cpu")), data.windows["train"], data.windows["val"], FitState(12)
        )
        model.load_state_dict(state.best_state)
        for name, value in model.state_dict().items():
            torch.testing.assert_close(weights[f"members.{fold}.{name}"], value, rtol=0, atol=0)
        assert members[fold]["epochs"] == state.epoch and members[fold]["best_epoch"] == state.best_epoch
        # a member that stopped early stayed stopped: it ended exactly `early_stopping` epochs after its best
        assert state.epoch == 12 or state.epoch == state.best_epoch + 2
        assert members[fold]["train_windows"] == len(data.windows["train"])
    assert len({m["epochs"] for m in members}) > 1  # members stop on their own folds, at their own epochs


def test_members_never_see_test_and_validation_is_out_of_fold(run, workdir):
    prepared = PreparedDataset.open("borealtc", workdir)
    plain = window_data(prepared, "set_6", CONFIG.split, 20, strides={"train": 4, "val": 4})
    test_starts = set(plain.windows["test"].starts)
    val_starts, labels, predicted, logits = [], [], [], []
    for fold in range(K):
        _, data = member_windows(prepared, fold)
        train_starts = set(data.windows["train"].starts)
        assert not train_starts & test_starts and not set(data.windows["val"].starts) & test_starts
        assert not train_starts & set(data.windows["val"].starts)
        val_starts.extend(data.windows["val"].starts)
        predictor = surfclass.load(run.path)
        model = predictor.model.members[fold]
        x, y = data.windows["val"].gather(np.arange(len(data.windows["val"])))
        with torch.no_grad():
            logits.append(model(torch.from_numpy(x)).numpy())
        predicted.append(logits[-1].argmax(axis=1))
        labels.append(y)
    assert len(val_starts) == len(set(val_starts))  # every validation window is predicted by one member only
    expected = classification_metrics(np.concatenate(labels), np.concatenate(predicted), prepared.classes)
    assert run.metrics["val"]["accuracy"] == pytest.approx(expected["accuracy"], abs=1e-12)
    assert run.metrics["val"]["confusion"] == expected["confusion"]
    # an ensemble keeps temperature 1 (its members' out-of-fold temperature would over-soften their average);
    # its rejection threshold comes from the same out-of-fold windows, never from test
    calibration = run.metrics["calibration"]
    assert calibration["temperature"] == 1.0 and calibration["fitted_on"].startswith("none (an ensemble")
    scores = softmax(np.concatenate(logits), axis=1).max(axis=1)
    assert run.metrics["rejection"]["threshold"] == pytest.approx(np.quantile(scores, 0.05), rel=1e-5)


def test_bundle_averages_the_members_probabilities(run, workdir):
    prepared = PreparedDataset.open("borealtc", workdir)
    predictor = surfclass.load(run.path)
    assert isinstance(predictor.model, Ensemble) and len(predictor.model.members) == K
    meta = json.loads((run.path / "bundle.json").read_text())
    assert meta["model"]["ensemble"]["members"] == K
    assert [m["fold"] for m in meta["model"]["ensemble"]["member_val"]] == [0, 1, 2]
    assert meta["train_config"]["ensemble"] == K and run.path.name.startswith("cnnx3-set_6-paper-s2-")
    data = window_data(prepared, "set_6", CONFIG.split, 20)
    raw = data.view.array(predictor.feature_names)
    test = data.windows["test"]
    x_raw = raw[test.starts[:, None] + np.arange(20)]
    probabilities = predictor.predict_proba(x_raw)
    scaled = (x_raw - predictor.mean) / predictor.scale
    with torch.no_grad():  # the slow reference: each member's softmax, their mean, then the temperature
        each = [torch.softmax(m(torch.from_numpy(scaled)), dim=-1).numpy() for m in predictor.model.members]
    assert meta["model"]["temperature"] == 1.0
    np.testing.assert_allclose(probabilities, np.mean(each, axis=0), atol=1e-6)
    accuracy = (probabilities.argmax(axis=1) == test.labels).mean()
    assert run.metrics["test"]["accuracy"] == pytest.approx(accuracy, abs=1e-12)
    assert run.metrics["test"]["windows"] == len(test)
    again = train(CONFIG, workdir=workdir, progress=False)
    assert again.status == "complete" and again.metrics == run.metrics


@pytest.mark.skipif(importlib.util.find_spec("onnxruntime") is None, reason="needs the onnx extra")
def test_onnx_of_an_ensemble_matches_pytorch(run):
    from surfclass.inference.onnx import check_export, export_onnx, load_onnx

    check = check_export(surfclass.load(run.path), load_onnx(export_onnx(run.path), threads=1))
    assert check["max_abs_logits"] <= 1e-4 and check["max_abs_probabilities"] <= 1e-4, check


def test_resume_after_an_interruption_gives_the_same_ensemble(run, workdir, tmp_path):
    import shutil

    work = tmp_path / "work"
    shutil.copytree(workdir / "prepared", work / "prepared")
    epochs = []

    def interrupt(record):
        epochs.append(record["epoch"])
        if len(epochs) == run.metrics["training"]["members"][0]["epochs"] + 2:  # member 1, epoch 2
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        train(CONFIG, workdir=work, progress=False, on_epoch=interrupt)
    with pytest.raises(ConfigError, match=r"holds an unfinished run \(epoch \d+\); pass --resume"):
        train(CONFIG, workdir=work, progress=False)
    resumed = train(CONFIG, workdir=work, progress=False, resume=True)
    assert resumed.status == "resumed" and resumed.metrics["test"] == run.metrics["test"]
    a, b = load_file(str(resumed.path / WEIGHTS_FILE)), load_file(str(run.path / WEIGHTS_FILE))
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    assert not list(resumed.path.glob("member-*/checkpoint*"))  # finished: member checkpoints are gone


def test_ensembles_are_refused_where_they_do_not_apply():
    with pytest.raises(ConfigError, match="ensemble must be >= 1"):
        replace(CONFIG, ensemble=0)
    with pytest.raises(ConfigError, match="--ensemble trains deep models only; gbm is a classical baseline"):
        replace(CONFIG, model="gbm")
    with pytest.raises(ConfigError, match="an ensemble makes its own validation folds"):
        replace(CONFIG, split=SplitConfig(val_folds=3))
    assert "ensemble" not in replace(CONFIG, ensemble=1).to_dict()
    with pytest.raises(ValueError, match="at least two members"):
        Ensemble([create_model("cnn", 4, 2, 8)])
