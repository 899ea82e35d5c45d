"""Bundles for the inference tests: tiny models trained for one epoch on the synthetic BorealTC fixture,
untrained ones on any prepared dataset, and one real BorealTC run as raw CSV frames."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch

from surfclass.datasets.store import PreparedDataset, prepare
from surfclass.inference import Predictor, save_bundle
from surfclass.models import create_model, default_params
from surfclass.splits import SplitConfig
from surfclass.training import TrainConfig, train
from tests.datasets.borealtc_fixtures import write_borealtc_fixture

#: the real BorealTC run the streaming and parity tests replay
REAL_RUN = "ASPHALT/00"


@pytest.fixture(scope="package", autouse=True)
def one_thread():
    """PyTorch on one thread in these tests (restored after them)."""
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


@pytest.fixture(scope="session")
def fixture_work(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("inference")
    source = write_borealtc_fixture(root / "src", runs_per_class=3, seconds=40)
    prepare("borealtc", source=source, workdir=root / "work", progress=False)
    return root / "work"


def tiny_config(model: str, features: str, seq_len: int, **options) -> TrainConfig:
    """One epoch on every 20th window of the synthetic BorealTC fixture (5-s chunks), one thread."""
    return TrainConfig(
        dataset="borealtc",
        model=model,
        features=features,
        split=SplitConfig(chunk_seconds=5.0),
        seq_len=seq_len,
        epochs=1,
        extend_epochs=0,
        train_stride=20,
        threads=1,
        **options,
    )


def trained(work: Path, model: str, features: str, seq_len: int, **options) -> Path:
    return train(tiny_config(model, features, seq_len, **options), workdir=work, progress=False).path


@pytest.fixture(scope="session")
def imu_bundle(fixture_work: Path) -> Path:
    """rnn on BorealTC set_6 (imu view: IMU at 100 Hz + motors at 6.5 Hz held), L = 20."""
    return trained(fixture_work, "rnn", "set_6", 20)


@pytest.fixture(scope="session")
def pro_bundle(fixture_work: Path) -> Path:
    """cnn on BorealTC set_3 (pro view: movedir and Ke1 derived from the motors), L = 8."""
    return trained(fixture_work, "cnn", "set_3", 8)


def untrained_meta(prepared: PreparedDataset, feature_set: str, model: str, seq_len: int) -> dict:
    """Bundle metadata for a randomly initialised model on one feature set of a prepared dataset."""
    view, features = prepared.feature_view(feature_set)
    values = view.array(features.columns).astype(np.float64)
    return {
        "model": {"name": model, "params": default_params(model)},
        "dataset": prepared.name,
        "classes": prepared.classes,
        "features": {"name": feature_set, "columns": list(features.columns)},
        "view": {"name": view.name, "rate": view.rate},
        "seq_len": seq_len,
        "scaler": {"columns": list(features.columns), "mean": values.mean(0).tolist(), "scale": values.std(0).tolist()},
        "definition": prepared.manifest["definition"],
        "prepare_options": prepared.manifest["options"],
    }


def untrained_predictor(prepared: PreparedDataset, feature_set: str, model: str = "cnn", seq_len: int = 8):
    meta = untrained_meta(prepared, feature_set, model, seq_len)
    torch.manual_seed(0)
    network = create_model(
        model, len(meta["features"]["columns"]), len(meta["classes"]), seq_len, **meta["model"]["params"]
    )
    return Predictor(network, meta)


def untrained_bundle(prepared: PreparedDataset, feature_set: str, model: str, seq_len: int, folder: Path) -> Path:
    """A bundle directory holding a randomly initialised model (for export and parity tests)."""
    predictor = untrained_predictor(prepared, feature_set, model, seq_len)
    folder.mkdir(parents=True, exist_ok=True)
    save_bundle(folder, predictor.model, predictor.meta)
    return folder


def run_rows(prepared: PreparedDataset, view_name: str, run: str) -> tuple[int, int]:
    """[start, stop) rows of a named run in a view."""
    view = prepared.view(view_name)
    for run_id, (start, stop) in zip(view.run_ids, view.run_bounds, strict=True):
        if prepared.run_name(int(run_id)) == run:
            return int(start), int(stop)
    raise KeyError(run)


@pytest.fixture(scope="session")
def real_run(borealtc: PreparedDataset, data_root: Path) -> dict[str, pd.DataFrame]:
    """The raw CSV frames of one real BorealTC run: {"imu": ..., "motors": ...}."""
    folder = data_root / "borealtc" / REAL_RUN.split("/")[0]
    index = REAL_RUN.split("/")[1]
    return {"imu": pd.read_csv(folder / f"imu_{index}.csv"), "motors": pd.read_csv(folder / f"pro_{index}.csv")}
