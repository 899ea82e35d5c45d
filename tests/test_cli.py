"""The command line: listing, prepare/info/split on data, benchmarks, and one-line errors."""

import json
import subprocess
import sys

import pytest
from typer.testing import CliRunner

from surfclass.cli import app
from surfclass.errors import ConfigError
from tests.datasets.borealtc_fixtures import write_borealtc_fixture

runner = CliRunner()


def run(*args, **env):
    return runner.invoke(app, list(args), env=env or None)


def test_datasets_json_lists_the_registry():
    result = run("datasets", "--json")
    assert result.exit_code == 0, result.output
    names = {d["name"]: d for d in json.loads(result.stdout)}
    assert {"borealtc", "kedzierski-4w", "kedzierski-6w"} <= set(names)
    assert names["borealtc"]["feature_sets"]["set_6"]["columns"][-1] == "az"
    assert names["kedzierski-6w"]["views"]["imu"]["rate"] == 100.0


def test_prepare_info_split_on_a_fixture(tmp_path):
    source = write_borealtc_fixture(tmp_path / "src", runs_per_class=3, seconds=40)
    work = str(tmp_path / "work")
    result = run("prepare", "borealtc", "--source", str(source), "--workdir", work, "--json")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["status"] == "prepared" and summary["runs"] == 15
    again = json.loads(run("prepare", "borealtc", "--source", str(source), "--workdir", work, "--json").stdout)
    assert again["status"] == "up-to-date"
    info = json.loads(run("info", "borealtc", "--workdir", work, "--json").stdout)
    assert info["views"]["imu"]["classes"]["snow"]["runs"] == 3
    text = run("info", "borealtc", "--workdir", work)
    assert text.exit_code == 0 and "sandy_loam" in text.stdout
    split = run("split", "borealtc", "--features", "set_6", "--chunk-seconds", "5", "--workdir", work, "--json")
    assert split.exit_code == 0, split.output
    body = json.loads(split.stdout)
    assert body["view"] == "imu" and body["config"]["chunk_seconds"] == 5.0
    total = sum(e["chunks"] for role in ("train", "val", "test") for e in body["subsets"][role].values())
    assert total == 15 * 9  # IMU rows 0 … 40.00 s (4001 rows): eight 5-s chunks and a 1-row tail per run
    bench = run("bench", "windows", "--workdir", work, "--chunk-seconds", "5", "--json")
    assert bench.exit_code == 0, bench.output
    assert json.loads(bench.stdout)[0]["train_windows"] > 0


def test_source_from_environment(tmp_path):
    write_borealtc_fixture(tmp_path / "data" / "borealtc", runs_per_class=2)
    result = run(
        "prepare", "borealtc", "--json", SURFCLASS_DATA=str(tmp_path / "data"), SURFCLASS_WORKDIR=str(tmp_path / "w")
    )
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["path"] == str(tmp_path / "w" / "prepared" / "borealtc")


def test_errors_are_one_line_without_traceback(tmp_path):
    result = run("info", "nosuch", "--workdir", str(tmp_path))
    assert result.exit_code == 2
    assert "error: unknown dataset 'nosuch'; registered: " in result.stderr and "kedzierski-6w" in result.stderr
    assert "Traceback" not in result.output
    result = run("info", "borealtc", "--workdir", str(tmp_path))
    assert result.exit_code == 2 and "is not prepared" in result.stderr
    result = run("prepare", "borealtc", "--source", str(tmp_path / "absent"), "--workdir", str(tmp_path))
    assert result.exit_code == 2 and "does not exist" in result.stderr
    source = write_borealtc_fixture(tmp_path / "src", runs_per_class=2)
    (source / "ICE" / "pro_00.csv").write_text("time,curL\n0,1\n")
    result = run("prepare", "borealtc", "--source", str(source), "--workdir", str(tmp_path / "w"))
    assert result.exit_code == 2
    assert "ICE/pro_00.csv, run 'ICE/00', column 'curR': missing column" in result.stderr


@pytest.mark.parametrize(
    ("module", "heavy"), [("surfclass.cli", ("torch", "scipy")), ("surfclass.inference", ("sklearn", "scipy"))]
)
def test_start_up_loads_no_heavy_library_it_does_not_use(module, heavy):
    """The CLI imports torch and scipy only in the commands that need them; loading a bundle needs neither
    scikit-learn nor scipy."""
    code = f"import sys, {module}; print(sorted(m for m in {heavy!r} if m in sys.modules))"
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert loaded.strip() == "[]"


def test_train_options_build_the_config_in_the_library_and_epochs_alone_is_the_most_it_trains():
    from surfclass.training import TrainConfig

    def limits(**options):
        config = TrainConfig.from_options(dataset="borealtc", model="cnn", features="set_1", **options)
        return config.epochs, config.extend_epochs

    assert limits(epochs=None, extend_epochs=None) == (150, 150)  # the paper's 150 (+150)
    assert limits(epochs=5) == (5, 0) and limits(epochs=5, extend_epochs=3) == (5, 3)
    assert limits(extend_epochs=0) == (150, 0)
    tuned = {"lr": 0.01, "seq_len": 40, "batch_size": 64, "conv_channels": 16}  # a <study>.best.json's params
    config = TrainConfig.from_options(tuned, dataset="borealtc", model="cnn", features="set_1", lr=None, seq_len=30)
    assert (config.lr, config.seq_len, config.batch_size, config.params) == (0.01, 30, 64, {"conv_channels": 16})


def test_train_ensemble_prints_out_of_fold_validation(tmp_path):
    source = write_borealtc_fixture(tmp_path / "src", runs_per_class=3, seconds=40)
    work = str(tmp_path / "work")
    assert run("prepare", "borealtc", "--source", str(source), "--workdir", work).exit_code == 0
    args = ["train", "borealtc", "--model", "cnn", "--features", "set_1", "--chunk-seconds", "5", "--workdir", work]
    result = run(*args, "--ensemble", "2", "--epochs", "2", "--threads", "1", "--json")
    assert result.exit_code == 0, result.output
    training = json.loads(result.stdout)["metrics"]["training"]
    assert training["ensemble"] == 2 and [m["epochs"] for m in training["members"]] == [2, 2]
    text = run(*args, "--ensemble", "2", "--epochs", "2", "--threads", "1")
    assert text.exit_code == 0 and "(out of fold, 2 members)" in text.stdout and "(complete)" in text.stdout
    refused = run(*args, "--model", "gbm", "--ensemble", "3")
    assert refused.exit_code == 2 and "--ensemble trains deep models only" in refused.stderr


def test_split_reports_chunks_too_short_for_the_window(tmp_path):
    source = write_borealtc_fixture(tmp_path / "src", runs_per_class=3, seconds=40)
    work = str(tmp_path / "work")
    assert run("prepare", "borealtc", "--source", str(source), "--workdir", work).exit_code == 0
    args = ["split", "borealtc", "--view", "pro", "--chunk-seconds", "5", "--workdir", work]
    result = run(*args, "--seq-len", "20", "--json")
    assert result.exit_code == 0, result.output
    subsets = json.loads(result.stdout)["subsets"]
    assert {"chunks", "rows", "windows", "short"} == set(subsets["train"]["ice"])
    text = run(*args, "--seq-len", "20")
    assert "hold no window of 20 rows" in text.stdout
    folds = json.loads(run(*args, "--protocol", "kfold", "--folds", "3", "--fold", "2", "--json").stdout)
    assert folds["config"]["folds"] == 3 and folds["config"]["fold"] == 2


def test_list_options_take_repeats_and_comma_lists_alike():
    from surfclass.cli import int_list, split_list

    assert split_list(["set_1,set_2", "set_4", " set_5 , "]) == ("set_1", "set_2", "set_4", "set_5")
    assert split_list(None) is None and split_list([","]) is None
    assert int_list("--members", ["1,3", "8"]) == (1, 3, 8)
    with pytest.raises(ConfigError, match=r"--members takes integers >= 1 \(repeated or comma-separated\), got '0'"):
        int_list("--members", ["2,0"])
    bad = CliRunner().invoke(app, ["bench", "train", "--batch-size", "16,big"])
    assert bad.exit_code == 2 and "--batch-size takes integers >= 1" in bad.stderr


def test_help_lists_the_choices_the_library_accepts():
    from surfclass import cli
    from surfclass.models import ALIASES, list_models
    from surfclass.reproduce.budgets import BUDGETS
    from surfclass.splits import PROTOCOLS
    from surfclass.training.config import MONITORS
    from surfclass.tuning.tuner import DESIGNS, STAGES

    def listed(metavar: str) -> set[str]:
        return set(metavar.strip("{}").split("|"))

    deep = {ALIASES.get(n, n) for n in listed(cli.DEEP_CHOICES)}
    assert deep == set(list_models())
    assert listed(cli.MONITOR_CHOICES) == set(MONITORS)
    assert listed(cli.STAGE_CHOICES) == set(STAGES)
    assert listed(cli.DESIGN_CHOICES) == set(DESIGNS)
    assert listed(cli.BUDGET_CHOICES) == {*BUDGETS, "FILE"}
    wide = {"COLUMNS": "200"}
    train = run("train", "--help", **wide).output
    assert "{gru|cnn|transformer|mamba|gbm|minirocket}" in train and "{paper|runs|kfold|runs-kfold}" in train
    assert "{val_loss|val_accuracy}" in train and "{auto|cpu|cuda}" in train
    assert "[default: 150]" in train  # escaped, not eaten as markup
    assert "{seq_len|params}" in run("tune", "--help", **wide).output
    assert "{" + "|".join(PROTOCOLS) + "}" in run("reproduce", "--help", **wide).output


def test_cli_defaults_are_the_librarys_defaults():
    import dataclasses

    import typer

    from surfclass.splits import SplitConfig
    from surfclass.training.config import TrainConfig
    from surfclass.tuning.tuner import TRIAL_EPOCHS, TuneConfig

    def defaults(cls):
        return {f.name: f.default for f in dataclasses.fields(cls) if f.default is not dataclasses.MISSING}

    split = {**defaults(SplitConfig), "split_seed": SplitConfig().seed}
    library = {
        "train": {**split, **defaults(TrainConfig)},  # --seed seeds the training, --split-seed the split
        "tune": {**split, **defaults(TrainConfig), **defaults(TuneConfig), "epochs": TRIAL_EPOCHS},
        "split": {**defaults(SplitConfig)},
    }
    commands = typer.main.get_command(app).commands
    compared = 0
    for name, known in library.items():
        for param in commands[name].params:
            if param.name in known and param.default is not None and param.name != "as_json":
                assert param.default == known[param.name], (name, param.name)
                compared += 1
    assert compared >= 20
