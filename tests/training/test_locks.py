"""One process at a time trains a run: a second `train` of the same run refuses at once, naming the first."""

import json
import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import replace

import pytest
from typer.testing import CliRunner

from surfclass.cli import app
from surfclass.errors import ConfigError
from surfclass.locks import LOCK_FILE, exclusive, holder
from surfclass.training import train
from surfclass.training.trainer import run_directory
from tests.datasets.borealtc_fixtures import prepared_borealtc_fixture
from tests.training.configs import TWO_EPOCH_CNN

CONFIG = TWO_EPOCH_CNN
#: the same run from the command line, on another thread count
TRAIN_ARGS = ["train", "borealtc", "--model", "cnn", "--features", "set_1", "--chunk-seconds", "5", "--epochs", "2"]
#: trains CONFIG in the work directory argv[1], holding its first epoch until the file argv[2] exists
TRAINER = f"""
import pathlib, sys, time
from surfclass.training import train
from {__name__} import CONFIG

def wait(record):
    while not pathlib.Path(sys.argv[2]).exists():
        time.sleep(0.05)

print(train(CONFIG, workdir=sys.argv[1], progress=False, on_epoch=wait).metrics["test"]["accuracy"])
"""
#: holds the lock file argv[1] until killed
HOLDER = """
import pathlib, sys, time
from surfclass.locks import exclusive

with exclusive(pathlib.Path(sys.argv[1]), "run x is being trained", "wait"):
    time.sleep(600)
"""


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    return prepared_borealtc_fixture(tmp_path_factory.mktemp("locks"))


def wait_for_holder(path, process) -> None:
    """Until `process` holds the lock file `path` (it writes its pid there once it holds it)."""
    deadline = time.monotonic() + 120
    while holder(path) != process.pid:
        assert process.poll() is None, process.communicate()[1]
        assert time.monotonic() < deadline, "the other process never took the lock"
        time.sleep(0.05)


def test_a_lock_refuses_a_second_holder_and_is_free_after_the_first(tmp_path):
    path = tmp_path / "run" / LOCK_FILE
    with exclusive(path, "run x is being trained", "wait for it"):
        assert holder(path) == os.getpid()
        busy = rf"^run x is being trained by another process \(pid {os.getpid()}\); wait for it$"
        with pytest.raises(ConfigError, match=busy), exclusive(path, "run x is being trained", "wait for it"):
            pass
    with exclusive(path, "run x is being trained", "wait for it"):
        pass


def test_a_killed_holder_leaves_no_lock_behind(tmp_path):
    path = tmp_path / LOCK_FILE
    process = subprocess.Popen([sys.executable, "-c", HOLDER, str(path)], stderr=subprocess.PIPE, text=True)
    try:
        wait_for_holder(path, process)
        with pytest.raises(ConfigError, match=rf"\(pid {process.pid}\)"), exclusive(path, "run x is being trained", ""):
            pass
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait()
    with exclusive(path, "run x is being trained", ""):  # the kernel dropped the dead process's lock
        assert holder(path) == os.getpid()


def test_a_second_train_of_a_run_being_trained_refuses_at_once(work, tmp_path):
    go = tmp_path / "go"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([os.getcwd(), os.environ.get("PYTHONPATH", "")])}
    first = subprocess.Popen(
        [sys.executable, "-c", TRAINER, str(work), str(go)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    run_dir = run_directory(CONFIG, work)
    try:
        wait_for_holder(run_dir / LOCK_FILE, first)
        message = (
            f"run {run_dir} is being trained by another process (pid {first.pid}); "
            f"wait for it or use another work directory"
        )
        with pytest.raises(ConfigError, match=f"^{re.escape(message)}$"):
            train(replace(CONFIG, threads=2), workdir=work, progress=False)
        started = time.monotonic()
        refused = CliRunner().invoke(app, [*TRAIN_ARGS, "--threads", "2", "--workdir", str(work)])
        assert refused.exit_code == 2, refused.output
        assert refused.stderr.splitlines() == [f"error: {message}"]
        assert time.monotonic() - started < 30  # at once: it trained nothing
        assert not (run_dir / "bundle.json").exists()
    finally:
        go.touch()
        out, err = first.communicate(timeout=600)
    assert first.returncode == 0, err
    stored = json.loads((run_dir / "bundle.json").read_text())["metrics"]["test"]["accuracy"]
    assert float(out.strip().splitlines()[-1]) == stored
    again = CliRunner().invoke(app, [*TRAIN_ARGS, "--threads", "2", "--workdir", str(work), "--json"])
    assert again.exit_code == 0 and json.loads(again.stdout)["status"] == "complete"
    assert json.loads(again.stdout)["metrics"]["test"]["accuracy"] == stored
