"""`tune` on a study whose trials still run elsewhere (or whose worker died within the grace period) refuses
instead of writing a short study's best parameters; one `tune` process per study of a work directory."""

import json
import os
import re
import threading

import optuna
import pytest
from typer.testing import CliRunner

from surfclass.cli import app
from surfclass.errors import ConfigError
from surfclass.locks import exclusive
from surfclass.splits import SplitConfig
from surfclass.tuning import TuneConfig, tune
from surfclass.tuning.tuner import LR_RANGE, create_study, open_storage, tuning_dir

#: what `surfclass tune borealtc --model cnn --features set_1 --chunk-seconds 5 --trials 4` asks
CONFIG = TuneConfig.from_options(
    dataset="borealtc", model="cnn", features="set_1", split=SplitConfig(chunk_seconds=5.0), trials=4
)
ARGS = ["tune", "borealtc", "--model", "cnn", "--features", "set_1", "--chunk-seconds", "5", "--trials", "4"]
LR = optuna.distributions.FloatDistribution(*LR_RANGE, log=True)


def add_complete_trials(study: optuna.Study, count: int) -> None:
    """`count` complete trials, the last the best: lr 1e-3, 2e-3, ... with losses 1.0, 0.9, ..."""
    for k in range(count):
        study.add_trial(
            optuna.trial.create_trial(
                params={"lr": 1e-3 * (k + 1)},
                distributions={"lr": LR},
                value=1.0 - 0.1 * k,
                user_attrs={"seq_len": 8, "seq_seconds": 8 / 6.5},
            )
        )


def study_with_a_running_trial(storage: str, heartbeat: bool = True) -> optuna.trial.Trial:
    """Three complete trials and a fourth that another worker runs: it sent a heartbeat just now (or none)."""
    study = create_study(CONFIG, storage)
    add_complete_trials(study, 3)
    with pytest.warns(UserWarning, match="Heartbeat"):
        running = study.ask({"lr": LR})
    if heartbeat:
        rdb = open_storage(storage, CONFIG.heartbeat_interval, CONFIG.grace_period)
        study_id = rdb.get_study_id_from_name(CONFIG.study_name)
        rdb.record_heartbeat(rdb.get_trial_id_from_study_id_trial_number(study_id, running.number))
    return running


def test_a_rerun_within_the_grace_period_refuses_and_writes_nothing(tmp_path):
    storage = f"sqlite:///{tmp_path / 'studies.db'}"
    running = study_with_a_running_trial(storage)
    best = tuning_dir(tmp_path, CONFIG.train.dataset) / f"{CONFIG.study_name}.best.json"
    result = CliRunner().invoke(app, [*ARGS, "--storage", storage, "--workdir", str(tmp_path)])
    assert result.exit_code == 2, result.output
    (line,) = result.stderr.splitlines()
    assert re.fullmatch(
        rf"error: trial 3 of study {CONFIG.study_name} is still running in another process \(last heartbeat \d+s "
        rf"ago\); wait for it, or rerun after the grace period of 120s",
        line,
    ), line
    assert "best parameters written" not in result.stdout and not best.exists()
    # the other worker finishes its trial: the study is complete, and tune writes it
    running.set_user_attr("seq_len", 8)
    running.set_user_attr("seq_seconds", 8 / 6.5)
    create_study(CONFIG, storage).tell(running.number, 0.5)
    done = CliRunner().invoke(app, [*ARGS, "--storage", storage, "--workdir", str(tmp_path), "--json"])
    assert done.exit_code == 0, done.output
    written = json.loads(best.read_text())
    assert written["completed"] == 4 and written["best_trial"] == 3 and written["params"] == running.params


def test_the_library_refuses_too(tmp_path):
    storage = f"sqlite:///{tmp_path / 'studies.db'}"
    study_with_a_running_trial(storage)
    with pytest.raises(ConfigError, match=r"trial 3 of study .* is still running in another process"):
        tune(CONFIG, workdir=tmp_path, storage=storage)


def test_one_tune_process_per_study_of_a_work_directory(tmp_path):
    storage = f"sqlite:///{tmp_path / 'studies.db'}"
    lock = tuning_dir(tmp_path, CONFIG.train.dataset) / f".{CONFIG.study_name}.lock"
    message = (
        f"study {CONFIG.study_name} is being tuned by another process (pid {os.getpid()}); "
        f"wait for it or use another work directory"
    )
    with exclusive(lock, "another tune", "wait"):
        with pytest.raises(ConfigError, match=f"^{re.escape(message)}$"):
            tune(CONFIG, workdir=tmp_path, storage=storage)
        refused = CliRunner().invoke(app, [*ARGS, "--storage", storage, "--workdir", str(tmp_path)])
        assert refused.exit_code == 2 and refused.stderr.splitlines() == [f"error: {message}"]


def test_a_waiting_tune_continues_once_the_other_lets_go(tmp_path):
    storage = f"sqlite:///{tmp_path / 'studies.db'}"
    lock = tuning_dir(tmp_path, CONFIG.train.dataset) / f".{CONFIG.study_name}.lock"
    results = []
    with exclusive(lock, "another tune", "wait"):
        waiting = threading.Thread(target=lambda: results.append(tune(CONFIG, tmp_path, storage, wait=True)))
        waiting.start()
        waiting.join(timeout=1.0)
        assert waiting.is_alive() and not (tmp_path / "studies.db").exists()  # it waits, touching nothing
        add_complete_trials(create_study(CONFIG, storage), 4)  # meanwhile the holder completes the study
    waiting.join(timeout=60)
    (result,) = results
    assert result.completed == 4 and result.best_params == {"lr": 4e-3}  # found complete: no trial trained


def test_a_trial_without_heartbeats_is_refused_with_what_to_do(tmp_path):
    storage = f"sqlite:///{tmp_path / 'studies.db'}"
    study_with_a_running_trial(storage, heartbeat=False)  # asked by hand: no heartbeat, ever
    with pytest.raises(ConfigError, match=r"trial 3 of study .* is running without heartbeats, so it never times out"):
        tune(CONFIG, workdir=tmp_path, storage=storage)
