"""Baseline runs on the synthetic BorealTC fixture: MiniRocket on the pro view (L = 8, padded to its
9 taps) and LightGBM on the imu view (two streams, L = 20)."""

from __future__ import annotations

from pathlib import Path

import pytest

from surfclass.datasets.store import prepare
from surfclass.splits import SplitConfig
from surfclass.training import RunResult, TrainConfig, train
from tests.datasets.borealtc_fixtures import write_borealtc_fixture

#: (feature set, window length, parameters) of the fixture run of each baseline
RUNS = {"minirocket": ("set_1", None, {}), "gbm": ("set_6", 20, {"num_leaves": 7, "early_stopping_rounds": 10})}


@pytest.fixture(scope="session")
def baseline_source(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_borealtc_fixture(tmp_path_factory.mktemp("baselines") / "src", runs_per_class=3, seconds=40)


@pytest.fixture(scope="session")
def baseline_work(baseline_source: Path) -> Path:
    work = baseline_source.parent / "work"
    prepare("borealtc", source=baseline_source, workdir=work, progress=False)
    return work


def fixture_config(model: str, **changes) -> TrainConfig:
    features, seq_len, params = RUNS[model]
    settings = {"split": SplitConfig(chunk_seconds=5.0), "seq_len": seq_len, "params": params}
    settings.update(train_stride=16, threads=1)
    return TrainConfig(dataset="borealtc", model=model, features=features, **{**settings, **changes})


@pytest.fixture(scope="session", params=sorted(RUNS))
def baseline_run(request: pytest.FixtureRequest, baseline_work: Path) -> RunResult:
    return train(fixture_config(request.param), workdir=baseline_work, progress=False)
