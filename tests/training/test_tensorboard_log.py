"""`--log tensorboard`: every fit writes its history.csv rows as TensorBoard scalars beside it; off by default,
not part of the run's identity, resumable, and a missing package or an unknown value is one clear line."""

import csv
import sys
from dataclasses import replace

import pytest
from typer.testing import CliRunner

from surfclass.cli import app
from surfclass.errors import ConfigError
from surfclass.splits import SplitConfig
from surfclass.training import TrainConfig, train
from surfclass.training.crossval import cross_validate
from surfclass.training.trainer import TENSORBOARD_DIR, epoch_log, member_dir, run_directory
from tests.datasets.borealtc_fixtures import prepared_borealtc_fixture
from tests.training.configs import TWO_EPOCH_CNN

EventAccumulator = pytest.importorskip(
    "tensorboard.backend.event_processing.event_accumulator", reason="the tensorboard extra is not installed"
).EventAccumulator

CONFIG = TWO_EPOCH_CNN
LOGGED = replace(CONFIG, seed=1, log="tensorboard")
MISSING = "--log tensorboard needs the tensorboard package: pip install 'surfclass[tensorboard]'"
runner = CliRunner()


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return prepared_borealtc_fixture(tmp_path_factory.mktemp("tensorboard"))


def history(fit_dir):
    with (fit_dir / "history.csv").open(newline="") as file:
        return list(csv.DictReader(file))


def assert_log_matches_history(fit_dir):
    """The fit's TensorBoard scalars are its history.csv: one tag per column, one value per epoch, equal."""
    rows = history(fit_dir)
    events = EventAccumulator(str(fit_dir / TENSORBOARD_DIR))
    events.Reload()
    columns = [c for c in rows[0] if c != "epoch"]
    assert sorted(events.Tags()["scalars"]) == sorted(columns)
    for column in columns:
        scalars = events.Scalars(column)
        assert [s.step for s in scalars] == [int(r["epoch"]) for r in rows], column
        assert [s.value for s in scalars] == pytest.approx([float(r[column]) for r in rows], rel=1e-6), column


def test_a_logged_run_writes_its_history_as_scalars(workdir):
    result = train(LOGGED, workdir=workdir, progress=False)
    assert len(history(result.path)) == 2
    assert list((result.path / TENSORBOARD_DIR).glob("events.out.tfevents.*"))
    assert sorted(c for c in history(result.path)[0]) == [
        "epoch",
        "lr",
        "seconds",
        "train_loss",
        "val_accuracy",
        "val_loss",
    ]
    assert_log_matches_history(result.path)


def test_the_default_writes_no_log_and_logging_is_the_same_run(workdir):
    plain = train(CONFIG, workdir=workdir, progress=False)
    assert plain.status == "trained" and (plain.path / "history.csv").is_file()
    assert not (plain.path / TENSORBOARD_DIR).exists()
    logged = train(replace(CONFIG, log="tensorboard"), workdir=workdir, progress=False)
    assert logged.path == plain.path and logged.status == "complete"  # found finished: the same run


def test_log_is_not_part_of_the_run_identity():
    logged = replace(CONFIG, log="tensorboard")
    assert logged.run_name() == CONFIG.run_name()
    assert run_directory(logged, "w") == run_directory(CONFIG, "w")
    assert "log" not in CONFIG.to_dict()  # left out at its default: config.json and bundles of older runs unchanged
    assert logged.to_dict()["log"] == "tensorboard"
    assert TrainConfig.from_dict(logged.to_dict()) == logged and TrainConfig.from_dict(CONFIG.to_dict()) == CONFIG
    ensemble = replace(CONFIG, ensemble=3)
    assert replace(ensemble, log="tensorboard").run_name() == ensemble.run_name()


def test_a_resumed_run_appends_to_its_log(workdir):
    config = replace(LOGGED, seed=2, epochs=3)

    def interrupt(record):
        if record["epoch"] == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        train(config, workdir=workdir, progress=False, on_epoch=interrupt)
    resumed = train(config, workdir=workdir, progress=False, resume=True)
    assert resumed.status == "resumed" and len(history(resumed.path)) == 3
    assert len(list((resumed.path / TENSORBOARD_DIR).glob("events.out.tfevents.*"))) == 2  # one per session
    assert_log_matches_history(resumed.path)  # epochs 1 … 3, each once
    forced = train(config, workdir=workdir, progress=False, force=True)
    assert len(list((forced.path / TENSORBOARD_DIR).glob("events.out.tfevents.*"))) == 1  # a new fit, a new log
    assert_log_matches_history(forced.path)


def test_every_member_and_fold_has_its_log(workdir):
    ensemble = train(replace(LOGGED, ensemble=2, epochs=1), workdir=workdir, progress=False)
    for fold in range(2):
        assert_log_matches_history(member_dir(ensemble.path, fold))
    split = SplitConfig(protocol="kfold", chunk_seconds=5.0, folds=2)
    crossval = cross_validate(replace(LOGGED, split=split, epochs=1), workdir=workdir, progress=False)
    assert len(crossval.folds) == 2
    for fold_dir in crossval.folds:
        assert_log_matches_history(fold_dir)


def test_an_unknown_log_is_one_line():
    with pytest.raises(ConfigError) as error:
        replace(CONFIG, log="wandb")
    assert str(error.value) == "log must be tensorboard (or unset for none), got 'wandb'"
    with pytest.raises(ConfigError) as error:
        replace(CONFIG, model="gbm", log="tensorboard")
    assert str(error.value) == "--log logs the epochs of deep models only; gbm is a classical baseline"
    result = runner.invoke(app, ["train", "borealtc", "--model", "cnn", "--features", "set_1", "--log", "wandb"])
    assert result.exit_code == 2, result.output
    assert result.stderr.splitlines() == ["error: log must be tensorboard (or unset for none), got 'wandb'"]


def test_a_missing_tensorboard_is_one_line(monkeypatch, tmp_path, workdir):
    monkeypatch.setitem(sys.modules, "tensorboard", None)  # `import tensorboard` now raises ImportError
    with pytest.raises(ConfigError) as error:
        epoch_log(LOGGED, tmp_path, fresh=True)
    assert str(error.value) == MISSING
    assert epoch_log(CONFIG, tmp_path, fresh=True) is None  # without --log, nothing needs the package
    args = ["train", "borealtc", "--model", "cnn", "--features", "set_1", "--chunk-seconds", "5", "--epochs", "1"]
    result = runner.invoke(app, [*args, "--seed", "3", "--log", "tensorboard", "--workdir", str(workdir)])
    assert result.exit_code == 2, result.output
    assert result.stderr.splitlines() == [f"error: {MISSING}"]
