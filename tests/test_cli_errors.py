"""Every error of a command ends as one line and an exit code; --verbose or SURFCLASS_DEBUG=1 adds the traceback."""

import json
import os
import subprocess
import sys

import pytest
from typer.testing import CliRunner

import surfclass.cli
from surfclass.cli import app, main
from surfclass.errors import ConfigError

runner = CliRunner()
HINT = "run with --verbose or SURFCLASS_DEBUG=1 for the traceback"


def raising(exc: BaseException):
    def raise_it(*args, **kwargs):
        raise exc

    return raise_it


@pytest.fixture
def broken_registry(monkeypatch):
    """`surfclass datasets` fails inside the library with a KeyError, as a bug would."""
    monkeypatch.setattr(surfclass.cli, "list_datasets", raising(KeyError("borealtc")))


def test_an_unexpected_exception_is_one_line_and_exit_code_1(broken_registry, monkeypatch):
    monkeypatch.delenv("SURFCLASS_DEBUG", raising=False)
    result = runner.invoke(app, ["datasets"])
    assert result.exit_code == 1, result.output
    assert result.stderr.splitlines() == ["error: KeyError: 'borealtc'", HINT]
    assert "Traceback" not in result.output


@pytest.mark.parametrize(("args", "env"), [(["--verbose", "datasets"], {}), (["datasets"], {"SURFCLASS_DEBUG": "1"})])
def test_verbose_or_debug_prints_the_traceback(broken_registry, args, env):
    result = runner.invoke(app, args, env=env)
    assert result.exit_code == 1
    assert "Traceback (most recent call last)" in result.stderr and "in datasets_command" in result.stderr
    assert result.stderr.splitlines()[-1] == "error: KeyError: 'borealtc'"


def test_debug_0_is_off(broken_registry):
    result = runner.invoke(app, ["datasets"], env={"SURFCLASS_DEBUG": "0"})
    assert result.exit_code == 1 and "Traceback" not in result.stderr and HINT in result.stderr


def test_library_errors_keep_exit_code_2_without_a_hint(monkeypatch):
    monkeypatch.setattr(surfclass.cli, "list_datasets", raising(ConfigError("no registry here")))
    result = runner.invoke(app, ["datasets"], env={"SURFCLASS_DEBUG": ""})
    assert result.exit_code == 2 and result.stderr.splitlines() == ["error: no registry here"]
    verbose = runner.invoke(app, ["--verbose", "datasets"])
    assert verbose.exit_code == 2 and "Traceback" in verbose.stderr


def test_an_interrupt_is_one_line_and_exit_code_130(monkeypatch):
    monkeypatch.setattr(surfclass.cli, "list_datasets", raising(KeyboardInterrupt()))
    result = runner.invoke(app, ["datasets"], env={"SURFCLASS_DEBUG": ""})
    assert result.exit_code == 130 and result.stderr.splitlines() == ["interrupted"]


def test_an_exception_without_a_message_names_its_type(monkeypatch):
    monkeypatch.setattr(surfclass.cli, "list_datasets", raising(RuntimeError()))
    result = runner.invoke(app, ["datasets"], env={"SURFCLASS_DEBUG": ""})
    assert result.exit_code == 1 and result.stderr.splitlines()[0] == "error: RuntimeError"


def test_usage_errors_stay_typers():
    result = runner.invoke(app, ["train", "borealtc"])
    assert result.exit_code == 2 and "Missing option" in result.output and "error: " not in result.stderr


def test_the_entry_point_reports_what_escapes_the_commands(monkeypatch, capsys):
    """`main` reports an exception that no command caught (e.g. one of a command without `reports_errors`)."""
    monkeypatch.delenv("SURFCLASS_DEBUG", raising=False)
    monkeypatch.setattr(surfclass.cli, "app", raising(OSError(28, "No space left on device")))
    with pytest.raises(SystemExit) as exited:
        main()
    assert exited.value.code == 1
    assert capsys.readouterr().err.splitlines() == ["error: OSError: [Errno 28] No space left on device", HINT]


def test_a_real_process_exits_1_on_a_bug():
    """The entry point in a process of its own: a KeyError deep in the library is one line on stderr."""
    code = (
        "import sys, surfclass.cli as cli\n"
        "def boom(): raise KeyError('views')\n"
        "cli.list_datasets = boom\n"
        "sys.argv = ['surfclass', 'datasets']\n"
        "cli.main()\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "SURFCLASS_DEBUG"}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 1, done.stderr
    assert done.stderr.splitlines() == ["error: KeyError: 'views'", HINT]


def test_json_commands_report_errors_as_json_too(tmp_path):
    result = CliRunner().invoke(app, ["info", "borealtc", "--workdir", str(tmp_path), "--json"])
    assert result.exit_code == 2
    body = json.loads(result.stdout)
    assert body["exit_code"] == 2 and body["error"].startswith("dataset 'borealtc' is not prepared in")
    assert result.stderr.startswith("error: dataset 'borealtc' is not prepared")
