"""Tuning: trials on the proxy split, per-epoch reports, resume, both stages, several workers on one study,
trials of dead workers."""

import json
import re
import threading
import time
from datetime import datetime, timedelta
from pathlib import Path

import optuna
import pytest
from typer.testing import CliRunner

from surfclass.cli import app
from surfclass.datasets.store import PreparedDataset
from surfclass.errors import ConfigError
from surfclass.locks import exclusive
from surfclass.progress import STDERR
from surfclass.splits import SplitConfig
from surfclass.tuning import TuneConfig, finished_trial_seconds, tune
from surfclass.tuning.tuner import (
    FINISHED,
    LR_RANGE,
    SurplusTrial,
    create_study,
    default_storage,
    objective_factory,
    open_storage,
    run_worker,
    seq_len_range,
)

SPLIT = SplitConfig(chunk_seconds=5.0)


def trials_of(config, storage):
    return create_study(config, storage).get_trials(deepcopy=False)


def test_params_stage_reports_every_epoch_and_resumes(workdir):
    options = {"dataset": "borealtc", "model": "cnn", "features": "set_1", "split": SPLIT, "trials": 4, "epochs": 4}
    config = TuneConfig.from_options(**options)
    result = tune(config, workdir=workdir)
    storage = default_storage(config, workdir)
    trials = trials_of(config, storage)
    assert len(trials) == 4 and result.completed + result.pruned == 4
    for trial in trials:
        assert LR_RANGE[0] <= trial.params["lr"] <= LR_RANGE[1]
        assert trial.user_attrs["seq_len"] == 8  # the dataset default for cnn on pro
        if trial.state == optuna.trial.TrialState.COMPLETE:
            assert sorted(trial.intermediate_values) == [1, 2, 3, 4]
            assert trial.value == pytest.approx(min(trial.intermediate_values.values()))
    best = json.loads(result.best_path.read_text())
    assert best["params"] == result.best_params and best["study"] == "borealtc-cnn-set_1-paper-params-chunk5s"
    first = [(t.number, t.params) for t in trials]
    resumed = tune(TuneConfig.from_options(**{**options, "trials": 6}), workdir=workdir)
    trials = trials_of(config, storage)
    assert resumed.completed + resumed.pruned == 6
    assert [(t.number, t.params) for t in trials[:4]] == first
    # the continued search draws new points, not the first run's again (its sampler has a seed of its own)
    assert not [t.number for t in trials[4:] if t.params in [params for _, params in first]]


def test_a_study_refuses_another_search_under_its_name(tmp_path):
    storage = f"sqlite:///{tmp_path / 'studies.db'}"
    options = {"dataset": "borealtc", "model": "cnn", "features": "set_1", "split": SPLIT, "trials": 4, "epochs": 4}
    config = TuneConfig.from_options(**options)
    study = create_study(config, storage)
    assert study.user_attrs["surfclass_identity"]["epochs"] == 4
    assert create_study(TuneConfig.from_options(**{**options, "trials": 9}), storage).study_name == config.study_name
    with pytest.raises(ConfigError) as error:
        create_study(TuneConfig.from_options(**{**options, "epochs": 5, "train_stride": 2, "seed": 3}), storage)
    assert (
        f"study {config.study_name} in {storage} was created with epochs 4 (asked: 5), train_stride 1 (asked: 2)"
        in (str(error.value))
    )
    legacy = optuna.create_study(study_name="borealtc-cnn-set_2-paper-params-chunk5s", storage=storage)
    assert not legacy.user_attrs  # a study from before identities were recorded takes the first one asked
    adopted = create_study(TuneConfig.from_options(**{**options, "features": "set_2"}), storage)
    assert adopted.user_attrs["surfclass_identity"]["features"] == "set_2"
    # another split is another study: its tag is in the name
    assert TuneConfig.from_options(dataset="d", model="cnn", features="f").study_name == "d-cnn-f-paper-params"
    assert TuneConfig.from_options(dataset="d", model="cnn", features="f", split=SplitConfig(seed=7)).study_name == (
        "d-cnn-f-paper-params-seed7"
    )
    # clipped gradients are another search: in the name and the identity, which stays as it was without them
    clipped = TuneConfig.from_options(dataset="d", model="cnn", features="f", grad_clip=6.0)
    assert clipped.study_name == "d-cnn-f-paper-params-clip6" and clipped.identity()["grad_clip"] == 6.0
    assert "grad_clip" not in config.identity()
    with pytest.raises(ConfigError, match="grad_clip must be > 0, or unset for no clipping; got 0"):
        TuneConfig.from_options(dataset="d", model="cnn", features="f", grad_clip=0)


def test_seq_len_stage_searches_around_the_default(workdir):
    config = TuneConfig.from_options(
        dataset="borealtc", model="rnn", features="set_1", stage="seq_len", split=SPLIT, trials=3, epochs=3
    )
    result = tune(config, workdir=workdir)
    low, high = seq_len_range(PreparedDataset.open("borealtc", workdir), "pro", "rnn")
    assert (low, high) == (4, 14)  # default 7 rows at 6.5 Hz ≈ 1.1 s: 0.6 … 2.2 s
    assert set(result.best_params) == {"seq_len"} and low <= result.best_params["seq_len"] <= high
    assert json.loads(result.best_path.read_text())["seq_seconds"] == pytest.approx(result.best_params["seq_len"] / 6.5)


def test_two_workers_share_one_journal_study(workdir, tmp_path):
    storage = f"journal:{tmp_path / 'study.log'}"
    config = TuneConfig.from_options(
        dataset="borealtc", model="cnn", features="set_2", split=SPLIT, trials=4, epochs=3, threads=1
    )
    result = tune(config, workdir=workdir, storage=storage, jobs=2)
    trials = trials_of(config, storage)
    finished = [t for t in trials if t.state.is_finished()]
    assert len(finished) >= 4 and result.completed + result.pruned == len(finished)
    assert len({t.number for t in trials}) == len(trials)  # no duplicates
    assert len({json.dumps(t.params, sort_keys=True) for t in trials}) == len(trials)


@pytest.mark.parametrize("backend", ["sqlite", "postgresql"])
def test_a_dead_workers_trial_fails_and_runs_again(backend, workdir, tmp_path, request):
    storage = f"sqlite:///{tmp_path / 'study.db'}" if backend == "sqlite" else request.getfixturevalue("postgres_url")
    config = TuneConfig.from_options(
        dataset="borealtc",
        model="cnn",
        features="set_1",
        split=SPLIT,
        trials=3,
        epochs=3,
        tag="dead-worker",
        heartbeat_interval=1,
        grace_period=2,
    )
    # a worker that started a trial, sent a heartbeat and died: its trial stays RUNNING
    study = create_study(config, storage)
    with pytest.warns(UserWarning, match="Heartbeat"):
        dead = study.ask({"lr": optuna.distributions.FloatDistribution(*LR_RANGE, log=True)})
    rdb = open_storage(storage, config.heartbeat_interval, config.grace_period)
    rdb.record_heartbeat(
        rdb.get_trial_id_from_study_id_trial_number(rdb.get_study_id_from_name(config.study_name), dead.number)
    )
    time.sleep(config.grace_period + 1.5)  # SQLite's clock has whole seconds

    result = tune(config, workdir=workdir, storage=storage)
    trials = trials_of(config, storage)
    assert trials[dead.number].state == optuna.trial.TrialState.FAIL
    (retried,) = [t for t in trials if t.system_attrs.get("failed_trial") == dead.number]
    assert retried.state in FINISHED and retried.params["lr"] == dead.params["lr"]
    assert len([t for t in trials if t.state in FINISHED]) == 3 == result.completed + result.pruned
    assert len(trials) == 4


def test_running_trials_of_live_workers_count_towards_the_budget(workdir, tmp_path):
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    config = TuneConfig.from_options(
        dataset="borealtc", model="cnn", features="set_1", split=SPLIT, trials=2, tag="budget"
    )
    study = create_study(config, storage)
    study.add_trial(optuna.create_trial(value=1.0))
    with pytest.warns(UserWarning, match="Heartbeat"):
        study.ask()  # another worker's trial, still running: it takes the last place
    with pytest.warns(UserWarning, match="Heartbeat"):
        late = study.ask()  # a trial another worker started at the same moment
    with pytest.raises(SurplusTrial, match="the study holds 2 trials before trial 2"):
        objective_factory(config, workdir, storage)(late)
    run_worker(config, storage, workdir)
    assert len(trials_of(config, storage)) == 3  # no trial started


def test_tuning_time_counts_complete_and_pruned_trials_only():
    study = optuna.create_study()
    start = datetime(2026, 1, 1)
    states = {"COMPLETE": 30, "PRUNED": 12, "FAIL": 7200}  # a dead worker's trial failed two hours later
    for state, seconds in states.items():
        trial = optuna.trial.create_trial(
            state=optuna.trial.TrialState[state], value=1.0 if state == "COMPLETE" else None
        )
        trial.datetime_start, trial.datetime_complete = start, start + timedelta(seconds=seconds)
        study.add_trial(trial)
    assert finished_trial_seconds(study) == 42.0


def test_bad_stage():
    with pytest.raises(ConfigError, match="unknown stage 'length'"):
        TuneConfig.from_options(dataset="d", model="cnn", features="f", stage="length")


def test_grace_period_must_outlast_the_heartbeat():
    with pytest.raises(ConfigError, match=r"grace_period \(30 s\) must be longer than heartbeat_interval \(30 s\)"):
        TuneConfig.from_options(dataset="d", model="cnn", features="f", heartbeat_interval=30, grace_period=30)


def test_train_reads_a_tuning_result(workdir, tmp_path):
    from typer.testing import CliRunner

    from surfclass.cli import app

    config = TuneConfig.from_options(dataset="borealtc", model="cnn", features="set_1", split=SPLIT, trials=2, epochs=3)
    result = tune(config, workdir=workdir, storage=f"sqlite:///{tmp_path / 'studies.db'}")
    args = [
        "train",
        "borealtc",
        "--model",
        "cnn",
        "--features",
        "set_1",
        "--chunk-seconds",
        "5",
        "--epochs",
        "1",
        "--extend-epochs",
        "0",
        "--params",
        str(result.best_path),
        "--workdir",
        str(workdir),
        "--json",
    ]
    out = CliRunner().invoke(app, args)
    assert out.exit_code == 0, out.output
    bundle = json.loads((Path(json.loads(out.stdout)["run"]) / "bundle.json").read_text())
    tuned = {k: v for k, v in result.best_params.items() if k != "lr"}
    assert {k: bundle["model"]["params"][k] for k in tuned} == tuned
    assert bundle["train_config"]["lr"] == result.best_params["lr"] and bundle["seq_len"] == 8


def sampled_lrs(config, storage, trials=9):
    """The learning rates a study offers its first `trials` trials (a cheap objective: no training)."""
    from surfclass.models import sample_params, search_space

    study = create_study(config, storage)

    def objective(trial):
        sample_params(search_space(config.train.model), trial)
        return trial.suggest_float("lr", *LR_RANGE, log=True)

    study.optimize(objective, n_trials=trials)
    return [t.params["lr"] for t in study.get_trials(deepcopy=False)]


def test_a_sobol_design_gives_each_study_its_own_space_filling_start(tmp_path):
    import math

    storage = f"sqlite:///{tmp_path / 'studies.db'}"
    configs = {
        (design, features): TuneConfig.from_options(
            dataset="borealtc", model="cnn", features=features, split=SPLIT, design=design
        )
        for design in ("random", "sobol")
        for features in ("set_1", "set_2")
    }
    lrs = {key: sampled_lrs(config, storage) for key, config in configs.items()}
    # the random design offers every study of a model the same points; the Sobol design does not
    assert lrs[("random", "set_1")] == lrs[("random", "set_2")]
    assert lrs[("sobol", "set_1")][1:] != lrs[("sobol", "set_2")][1:]
    for features in ("set_1", "set_2"):
        units = [
            math.log(lr / LR_RANGE[0]) / math.log(LR_RANGE[1] / LR_RANGE[0]) for lr in lrs[("sobol", features)][1:]
        ]
        assert sorted(int(u * 8) for u in units) == list(range(8))  # trials 1–8: one in each eighth of the range
    assert configs[("sobol", "set_1")].study_name.endswith("-sobol")
    assert (
        configs[("sobol", "set_1")].identity()["design"] == "sobol"
        and "design" not in configs[("random", "set_1")].identity()
    )
    with pytest.raises(ConfigError, match="unknown design 'grid'; expected one of random, sobol"):
        TuneConfig.from_options(dataset="borealtc", model="cnn", features="set_1", design="grid")


def test_progress_prints_a_line_per_finished_trial(workdir, capsys):
    config = TuneConfig.from_options(
        dataset="borealtc", model="cnn", features="set_2", split=SPLIT, trials=3, epochs=3, seed=5
    )
    tune(config, workdir=workdir, progress=True)
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("trial ")]
    assert len(lines) == 3 and lines[-1].endswith("(3/3 finished; best " + lines[-1].split("best ")[1])
    pattern = r"trial \d+ (complete, proxy_val loss [\d.]+|pruned at epoch \d+) \(\d/3 finished.*\)"
    assert all(re.fullmatch(pattern, line) for line in lines)
    tune(config, workdir=workdir, progress=True)
    assert "trial" not in capsys.readouterr().err  # a finished study trains nothing and prints nothing


def test_quiet_leaves_only_the_result(workdir, monkeypatch, tmp_path):
    monkeypatch.setattr(STDERR, "quiet", False)  # restored after the test: --quiet sets it for the process
    args = ["tune", "borealtc", "--model", "cnn", "--features", "set_3", "--chunk-seconds", "5", "--trials", "2"]
    args += ["--epochs", "2", "--workdir", str(workdir)]
    quiet = CliRunner().invoke(app, ["--quiet", *args, "--storage", f"sqlite:///{tmp_path / 'quiet.db'}"])
    assert quiet.exit_code == 0, quiet.output
    assert quiet.stderr == "" and "best parameters written" in quiet.stdout
    loud = CliRunner().invoke(app, [*args, "--storage", f"sqlite:///{tmp_path / 'loud.db'}"])  # a new study
    assert loud.exit_code == 0 and re.search(r"^trial 1 .*\(2/2 finished", loud.stderr, re.MULTILINE), loud.stderr


QUICK_SET_1 = {"dataset": "borealtc", "model": "cnn", "features": "set_1", "split": SPLIT, "trials": 2, "epochs": 4}


def test_a_warm_started_study_tries_its_points_first_and_only_when_new(workdir):
    best = tune(TuneConfig.from_options(**QUICK_SET_1), workdir=workdir)
    points = (best.best_params, {**best.best_params, "lr": 1e-3})
    options = {"dataset": "borealtc", "model": "cnn", "features": "set_2", "split": SPLIT, "epochs": 3}
    config = TuneConfig.from_options(**options, trials=3, warm_start=points)
    assert config.study_name == "borealtc-cnn-set_2-paper-params-chunk5s-warm2"
    assert config.identity()["warm_start"] == list(points)
    assert "warm_start" not in TuneConfig.from_options(**options).identity()
    tune(config, workdir=workdir)
    trials = trials_of(config, default_storage(config, workdir))
    assert [t.params for t in trials[:2]] == list(points) and trials[2].params not in points
    tune(TuneConfig.from_options(**options, trials=4, warm_start=points), workdir=workdir)  # continued: no re-enqueue
    assert len(trials_of(config, default_storage(config, workdir))) == 4


def test_tune_cli_reads_warm_start_points_from_a_tuning_result(workdir):
    first = tune(TuneConfig.from_options(**QUICK_SET_1), workdir=workdir)
    args = ["tune", "borealtc", "--model", "cnn", "--features", "set_3", "--chunk-seconds", "5", "--trials", "1"]
    result = CliRunner().invoke(
        app, [*args, "--epochs", "3", "--warm-start", str(first.best_path), "--workdir", str(workdir), "--json"]
    )
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["study"].endswith("-chunk5s-warm1") and summary["best_params"] == first.best_params


def test_processes_opening_one_new_sqlite_file_take_turns(tmp_path):
    """Two reproductions starting at once on one work directory must not both create the storage's tables."""
    database = tmp_path / "studies.db"
    opened = []
    with exclusive(Path(f"{database}.lock")):  # another process is creating the tables
        opener = threading.Thread(target=lambda: opened.append(open_storage(f"sqlite:///{database}", 60, 120)))
        opener.start()
        opener.join(timeout=1.0)
        assert opener.is_alive() and not database.exists()  # it waits, writing nothing
    opener.join(timeout=60)
    assert not opener.is_alive() and database.is_file()
    assert opened[0].get_all_studies() == []
