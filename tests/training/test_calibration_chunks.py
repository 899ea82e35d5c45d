"""Calibration chunks: a single model, an ensemble and a baseline fit their temperature and rejection
threshold on chunks set aside from training and early stopping, never on validation or test."""

from dataclasses import replace

import numpy as np
import pytest
from scipy.special import softmax

import surfclass
from surfclass.datasets.store import PreparedDataset
from surfclass.evaluation.calibration import fit_temperature
from surfclass.splits import SplitConfig
from surfclass.training import train
from surfclass.training.data import window_data
from surfclass.windows import WindowSet
from tests.datasets.borealtc_fixtures import prepared_borealtc_fixture
from tests.training.configs import TWO_EPOCH_CNN

SPLIT = SplitConfig(chunk_seconds=5.0, calibration_fraction=0.25)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return prepared_borealtc_fixture(tmp_path_factory.mktemp("calibration-chunks"))


def calibration_logits(predictor, workdir, config):
    """Logits equivalent to the bundle's on the split's calibration windows (every window, as training takes
    them): the log of its calibrated probabilities times its temperature differs from its bare logits by a
    constant per window, which no softmax sees."""
    prepared = PreparedDataset.open("borealtc", workdir)
    view = prepared.feature_view(config.features)[0]
    split = window_data(prepared, config.features, config.split, predictor.seq_len).split
    raw = view.array(predictor.feature_names)
    windows = WindowSet(raw, view.labels, split.segments("calibration"), predictor.seq_len)
    probabilities = predictor.predict_windows_proba(raw[windows.starts[:, None] + np.arange(predictor.seq_len)])
    return np.log(probabilities) * predictor.temperature, windows.labels


GBM = replace(
    TWO_EPOCH_CNN, model="gbm", features="set_6", seq_len=20, params={"num_leaves": 7, "early_stopping_rounds": 10}
)


@pytest.mark.parametrize(
    "config",
    [replace(TWO_EPOCH_CNN, split=SPLIT), replace(TWO_EPOCH_CNN, split=SPLIT, ensemble=3), replace(GBM, split=SPLIT)],
    ids=["cnn", "ensemble", "gbm"],
)
def test_the_temperature_and_threshold_come_from_the_calibration_chunks(workdir, config):
    run = train(config, workdir=workdir, progress=False)
    predictor = surfclass.load(run.path)
    logits, labels = calibration_logits(predictor, workdir, config)
    calibration = run.metrics["calibration"]
    assert calibration["fitted_on"].startswith("calibration chunks")
    assert predictor.temperature == calibration["temperature"] != 1.0  # an ensemble too gets one of its own
    assert calibration["temperature"] == pytest.approx(fit_temperature(logits, labels), rel=1e-4)
    scores = softmax(logits / calibration["temperature"], axis=1).max(axis=1)
    rejection = run.metrics["rejection"]
    assert rejection["threshold"] == pytest.approx(np.quantile(scores, 0.05), rel=1e-4)
    assert rejection["calibration"]["rejected"] == pytest.approx(0.05, abs=0.02)
    assert set(calibration) >= {"val", "test", "calibration"}
