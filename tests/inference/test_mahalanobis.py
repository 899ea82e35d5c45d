"""Bundles that reject with the Mahalanobis score: the score against a slow reference, the threshold from held-out
windows, `unknown` exactly below it in batch, stream and ONNX, and weights files that do not match the metadata."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors.torch import load_file, save_file

import surfclass
from surfclass.errors import ConfigError
from surfclass.inference.meta import BUNDLE_FILE, WEIGHTS_FILE
from surfclass.inference.predictor import UNKNOWN
from surfclass.models.rejection import MahalanobisScore
from tests.inference.conftest import tiny_config, trained
from tests.inference.test_stream import time_ordered

pytest.importorskip("onnxruntime")


def slow_score(features: np.ndarray, means: np.ndarray, precision: np.ndarray) -> np.ndarray:
    """Minus the smallest squared Mahalanobis distance, one window and one class at a time."""
    return np.array([-min(float((f - m) @ precision @ (f - m)) for m in means) for f in features])


def stored_score(features: np.ndarray, tensors: dict, member: int = 0) -> np.ndarray:
    """`slow_score` with the statistics a weights file keeps: the whitening W and the whitened means c
    (precision W Wᵀ, means c W⁻¹)."""
    whitening, centres = (tensors[f"rejection.{member}.{n}"].double().numpy() for n in ("whitening", "centres"))
    return slow_score(features, centres @ np.linalg.inv(whitening), whitening @ whitening.T)


@pytest.fixture(scope="module")
def single(fixture_work: Path) -> Path:
    """rnn on BorealTC set_6 (imu view, two streams), L = 20, rejecting with the Mahalanobis score."""
    return trained(fixture_work, "rnn", "set_6", 20, rejection="mahalanobis")


@pytest.fixture(scope="module")
def ensemble(fixture_work: Path) -> Path:
    """A cross-fitted ensemble of two cnn members on BorealTC set_3 (pro view), L = 8."""
    return trained(fixture_work, "cnn", "set_3", 8, rejection="mahalanobis", ensemble=2)


def embedded(predictor, windows: np.ndarray) -> list[np.ndarray]:
    """Each member's penultimate activations of unscaled windows."""
    members = getattr(predictor.model, "members", [predictor.model])
    with torch.no_grad():
        x = torch.from_numpy(predictor.scale_windows(windows))
        return [m.embed(x).numpy().astype(np.float64) for m in members]


def test_the_score_equals_a_slow_reference_and_needs_every_class():
    rng = np.random.default_rng(0)
    labels = np.repeat(np.arange(3), 40)
    features = rng.standard_normal((120, 5)) + labels[:, None]
    score = MahalanobisScore.fit(features, labels, 3)
    means = np.stack([features[labels == c].mean(0) for c in range(3)])
    centred = features - means[labels]
    precision = np.linalg.inv(centred.T @ centred / 119)
    queries = rng.standard_normal((30, 5)) * 2
    np.testing.assert_allclose(
        score(torch.from_numpy(queries)).numpy(), slow_score(queries, means, precision), rtol=1e-4
    )
    with pytest.raises(ValueError, match="class 2 has no training window"):
        MahalanobisScore.fit(features[:80], labels[:80], 3)


def test_the_bundle_stores_statistics_and_a_threshold_from_validation(single):
    predictor = surfclass.load(single)
    rejection = predictor.meta["rejection"]
    assert rejection["score"] == predictor.rejection_score == "mahalanobis"
    assert predictor.threshold == rejection["threshold"] <= 0
    metrics = predictor.meta["metrics"]["rejection"]
    assert metrics["val"]["rejected"] == pytest.approx(0.05, abs=0.01)
    tensors = load_file(str(single / WEIGHTS_FILE))
    hidden = predictor.model.head.in_features
    assert tensors["rejection.0.centres"].shape == (len(predictor.classes), hidden)
    assert tensors["rejection.0.whitening"].shape == (hidden, hidden)


def test_scores_equal_the_slow_reference_and_unknown_is_exactly_below_the_threshold(single, real_run):
    predictor = surfclass.load(single)
    tensors = load_file(str(single / WEIGHTS_FILE))
    plain = predictor.predict_table(**real_run, hop=5)
    frame = predictor.features(**real_run)
    windows, _ = predictor._frame_windows(frame, 5)
    (features,) = embedded(predictor, np.ascontiguousarray(windows, dtype=np.float32))
    np.testing.assert_allclose(plain["score"], stored_score(features, tensors), rtol=1e-4)
    assert (plain["score"] <= 0).all()
    predictor.threshold = float(np.median(plain["score"]))
    table = predictor.predict_table(**real_run, hop=5, reject=True)
    below = table["score"].to_numpy() < predictor.threshold
    assert 0 < below.sum() < len(table)
    assert (table["label"][below] == UNKNOWN).all()
    assert table["label"][~below].tolist() == plain["label"][~below].tolist()
    stream = predictor.stream(hop=5, reject=True)
    outputs = [stream.push(t, row, stream=s) for t, s, row in time_ordered(real_run, predictor.inputs)]
    streamed = [o for o in outputs if o is not None][: len(table)]
    assert [o.label for o in streamed] == table["label"].tolist()
    np.testing.assert_allclose([o.score for o in streamed], table["score"], rtol=1e-5)
    with pytest.raises(ConfigError, match="rejects with the mahalanobis score"):
        predictor.labels(np.full((1, len(predictor.classes)), 0.25), reject=True)


def test_an_ensemble_averages_its_members_scores(ensemble):
    predictor = surfclass.load(ensemble)
    assert predictor.meta["model"]["ensemble"]["members"] == 2 and predictor.rejection_score == "mahalanobis"
    tensors = load_file(str(ensemble / WEIGHTS_FILE))
    windows = np.random.default_rng(1).standard_normal((64, 8, len(predictor.feature_names))).astype(np.float32)
    windows = windows * predictor.scale + predictor.mean
    members = embedded(predictor, windows)
    slow = np.mean(
        [stored_score(f, tensors, k) for k, f in enumerate(members)],
        axis=0,
    )
    probabilities, scores = predictor.predict_windows_scored(windows)
    np.testing.assert_allclose(scores, slow, rtol=1e-4)
    np.testing.assert_allclose(probabilities, predictor.predict_windows_proba(windows), atol=1e-6)


@pytest.mark.parametrize("bundle", ["single", "ensemble"])
def test_onnx_returns_the_same_scores_and_labels(bundle, request, tmp_path):
    from surfclass.inference.onnx import OnnxPredictor, check_export, export_onnx

    run_dir = request.getfixturevalue(bundle)
    predictor = surfclass.load(run_dir)
    exported = OnnxPredictor(export_onnx(run_dir, tmp_path / "model.onnx"))
    assert exported.rejection_score == "mahalanobis"
    check = check_export(predictor, exported)
    assert check["max_abs_probabilities"] <= 1e-4 and check["max_rel_scores"] <= 1e-4, check
    windows = np.ascontiguousarray(np.random.default_rng(2).standard_normal((32, predictor.seq_len, 1)))
    windows = (windows * predictor.scale + predictor.mean).astype(np.float32)
    for runtime in (predictor, exported):
        runtime.threshold = float(np.median(predictor.predict_windows_scored(windows)[1]))
    assert (
        exported.predict_windows(windows, reject=True).tolist()
        == predictor.predict_windows(windows, reject=True).tolist()
    )


def copy_bundle(run_dir: Path, to: Path) -> Path:
    to.mkdir()
    for name in (BUNDLE_FILE, WEIGHTS_FILE):
        (to / name).write_bytes((run_dir / name).read_bytes())
    return to


def test_weights_that_do_not_match_the_rejection_are_refused(single, pro_bundle, tmp_path):
    lacking = copy_bundle(single, tmp_path / "lacking")
    tensors = load_file(str(lacking / WEIGHTS_FILE))
    save_file({k: v for k, v in tensors.items() if not k.startswith("rejection.")}, str(lacking / WEIGHTS_FILE))
    with pytest.raises(ConfigError, match=r"no tensor 'rejection\.0\.whitening'"):
        surfclass.load(lacking)
    plain = copy_bundle(pro_bundle, tmp_path / "plain")
    tensors = load_file(str(plain / WEIGHTS_FILE))
    save_file({**tensors, "rejection.0.centres": torch.zeros(2, 2)}, str(plain / WEIGHTS_FILE))
    with pytest.raises(ConfigError, match=r"unexpected tensor 'rejection\.0\.centres'"):
        surfclass.load(plain)
    positive = copy_bundle(single, tmp_path / "positive")
    meta = json.loads((positive / BUNDLE_FILE).read_text())
    meta["rejection"]["threshold"] = 3.0
    (positive / BUNDLE_FILE).write_text(json.dumps(meta))
    with pytest.raises(ConfigError, match="score 'mahalanobis' and a `threshold` <= 0"):
        surfclass.load(positive)


def test_the_option_is_checked_and_names_its_own_runs():
    base = tiny_config("cnn", "set_3", 8, rejection="mahalanobis")
    assert base.run_name() != replace(base, rejection="max_probability").run_name()
    with pytest.raises(ConfigError, match="rejection must be one of max_probability, mahalanobis, not 'energy'"):
        replace(base, rejection="energy")
    with pytest.raises(ConfigError, match="needs a deep model's penultimate layer; gbm is a classical baseline"):
        replace(base, model="gbm")


def test_predict_takes_a_threshold_of_the_bundle_s_score(single, real_run, tmp_path):
    from typer.testing import CliRunner

    from surfclass.cli import app

    imu, motors = tmp_path / "imu.csv", tmp_path / "motors.csv"
    real_run["imu"].to_csv(imu, index=False)
    real_run["motors"].to_csv(motors, index=False)
    args = ["predict", str(single), "--input", str(imu), "--motors", str(motors), "--hop", "50", "--reject"]
    wrong = CliRunner().invoke(app, [*args, "--threshold", "0.5"])
    assert wrong.exit_code == 2 and "--threshold 0.5 needs --reject and a mahalanobis score <= 0" in wrong.stderr
    out = tmp_path / "predictions.csv"
    done = CliRunner().invoke(app, [*args, "--threshold", "-1e9", "--out", str(out)])
    assert done.exit_code == 0, done.stderr
    assert UNKNOWN not in out.read_text()
