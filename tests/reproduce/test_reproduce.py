"""Reproduce: every cell tuned, trained and evaluated; resumable by step records; tables like the paper's."""

import csv
import json
import shutil
import subprocess
from dataclasses import replace
from pathlib import Path

import optuna
import pytest
from typer.testing import CliRunner

from surfclass.cli import app
from surfclass.errors import ConfigError, DataError
from surfclass.reproduce import BUDGETS, Budget, ReproduceConfig, Reproduction, get_budget, reproduce, write_report
from surfclass.reproduce.provenance import computed_at, git_commit, machine
from surfclass.reproduce.reference import reference_for
from surfclass.reproduce.report import accuracy_text, computed_at_text, goals, step_seconds, summarise_cell
from surfclass.reproduce.runner import CellTuning, cell_train_config, read_record
from surfclass.training.config import TrainConfig
from surfclass.training.trainer import run_directory, train
from tests.datasets.borealtc_fixtures import prepared_borealtc_fixture

TINY = Budget("tiny", 2, 3, 2, 3, 3, 0, 3, 3, 1.0)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return prepared_borealtc_fixture(tmp_path_factory.mktemp("reproduce"), runs_per_class=7, seconds=10)


def finished_config() -> ReproduceConfig:
    return ReproduceConfig(
        dataset="borealtc",
        budget=TINY,
        protocols=("paper", "runs"),
        seeds=2,
        models=("cnn", "rnn"),
        feature_sets=("set_1", "set_4"),
        chunk_seconds=4.0,
        threads=1,
    )


@pytest.fixture(scope="module")
def finished(workdir):
    steps = []
    reproduction = reproduce(finished_config(), workdir, on_step=lambda label, record: steps.append(label))
    return reproduction, steps


def paper_cnn_set_1(reproduction: Reproduction) -> dict:
    """The record of the paper-protocol CNN cell of set_1."""
    (record,) = [
        r
        for r in reproduction.cell_records()
        if (r["protocol"], r["model"], r["features"]) == ("paper", "cnn", "set_1")
    ]
    return record


def test_budget_strides_are_in_seconds_of_data():
    fast = get_budget("fast")
    assert fast.stride(100.0) == 40 and fast.stride(6.5) == 2
    assert BUDGETS["paper"].stride(100.0) == 1
    assert (BUDGETS["paper"].params_trials, BUDGETS["paper"].params_epochs, BUDGETS["paper"].epochs) == (80, 20, 150)
    with pytest.raises(
        ConfigError,
        match="unknown budget 'huge'; expected one of paper, fast, smoke, recipe or a YAML/JSON budget file",
    ):
        get_budget("huge")


def test_budget_keys_stay_and_a_resampling_budget_passes_it_on(workdir):
    # the keys name the stored records: an option added later must not move them
    keys = {name: budget.key for name, budget in BUDGETS.items()}
    assert keys == {
        "paper": "paper-0a68c38c",
        "fast": "fast-8c2951b6",
        "smoke": "smoke-c968540f",
        "recipe": "recipe-bf66e1e7",
    }
    recipe = BUDGETS["recipe"]  # the fast schedule with the knobs measured to help
    assert replace(recipe, name="fast", monitor="val_loss", ensemble=1, ema_decay=0.0) == BUDGETS["fast"]
    assert (recipe.ensemble, recipe.monitor, recipe.ema_decay) == (4, "val_accuracy", 0.99)
    resampling = replace(TINY, resample_train=True)
    assert resampling.key != TINY.key
    config = replace(finished_config(), budget=resampling, protocols=("paper",), seeds=1, models=("cnn", "gbm"))
    reproduction = reproduce(replace(config, feature_sets=("set_1",)), workdir)
    record, baseline = reproduction.cell_records()
    assert record["tuning"]["study"].endswith(f"-params-chunk4s-resampled-{resampling.key}")
    bundle = json.loads((workdir / record["runs"][0]["run"] / "bundle.json").read_text())
    assert bundle["train_config"]["resample_train"] is True
    assert bundle["metrics"]["training"]["train_windows"] > 0
    # the baselines never resample: their cells are shared with the budget that does not
    folder = workdir / "reproduce" / "borealtc"
    assert (
        reproduction.cell_path("paper", "cnn", "set_1")
        == folder / resampling.key / "paper-chunk4s/cells/cnn-set_1.json"
    )
    assert reproduction.cell_path("paper", "gbm", "set_1") == folder / TINY.key / "paper-chunk4s/cells/gbm-set_1.json"
    plain = Reproduction(replace(config, budget=TINY, models=("gbm",), feature_sets=("set_1",)), workdir)
    assert plain.pending() == 0 and plain.cell_records() == [baseline]


def test_a_monitoring_budget_shares_the_tuning_and_trains_anew(finished, workdir, tmp_path):
    reproduction, _ = finished
    monitoring = replace(TINY, monitor="val_accuracy")
    assert monitoring.key != TINY.key and monitoring.for_tuning() == TINY
    config = replace(
        finished_config(), budget=monitoring, protocols=("paper",), models=("cnn",), feature_sets=("set_1",)
    )
    again = Reproduction(config, workdir)
    assert again.pending() == 1  # the window length is found; only the cell is computed
    (record,) = reproduce(config, workdir).cell_records()
    plain = paper_cnn_set_1(reproduction)
    assert record["tuning"]["study"] == plain["tuning"]["study"] and record["params"] == plain["params"]
    for run in record["runs"]:
        metrics = json.loads((workdir / run["run"] / "bundle.json").read_text())["metrics"]
        assert metrics["training"]["monitor"] == "val_accuracy"
        assert run["run"] not in {r["run"] for r in plain["runs"]}
    assert {(r["model"], r["view"]) for r in again.stage1_records()} == {("cnn", "pro")}  # the table's own only
    header = write_report(again, tmp_path)["md"].read_text()
    assert "early stop 3 on the validation accuracy (the weights of its best epoch)" in header
    imported = Reproduction(config, fresh_workdir(workdir, tmp_path))
    assert imported.import_table(write_report(reproduction, tmp_path / "plain")["json"]) == (8, 0)  # stage 1 only
    assert imported.pending() == 1


def test_a_budget_that_changes_only_the_final_trainings_shares_the_tuning_of_the_budget_it_names(
    finished, workdir, tmp_path
):
    reproduction, _ = finished
    fields = {**TINY.to_dict(), "name": "tiny_resampled", "tuning_from": "tiny", "resample_final": True}
    path = budget_file(tmp_path, json.dumps(fields), "tiny_resampled.json")
    resampling = get_budget(str(path))
    assert resampling.key.startswith("tiny_resampled-") and resampling.key != TINY.key
    assert resampling.for_tuning() == TINY and resampling.for_baselines() == TINY
    cnn = TrainConfig(dataset="borealtc", model="cnn", features="set_1")
    gbm = TrainConfig(dataset="borealtc", model="gbm", features="set_1")
    assert cell_train_config(resampling, cnn, 6.5) == replace(cell_train_config(TINY, cnn, 6.5), resample_train=True)
    assert cell_train_config(resampling, gbm, 6.5) == cell_train_config(TINY, gbm, 6.5)
    config = replace(
        finished_config(), budget=resampling, protocols=("paper",), models=("cnn",), feature_sets=("set_1",)
    )
    assert Reproduction(config, workdir).pending() == 1  # window length and study are the tiny budget's
    (record,) = reproduce(config, workdir).cell_records()
    plain = paper_cnn_set_1(reproduction)
    assert record["tuning"]["study"] == plain["tuning"]["study"] and record["params"] == plain["params"]
    for run in record["runs"]:
        assert json.loads((workdir / run["run"] / "bundle.json").read_text())["train_config"]["resample_train"]
    header = write_report(Reproduction(config, workdir), tmp_path)["md"].read_text()
    assert "Budget `tiny_resampled` (the studies and window lengths of `tiny`): stage 1" in header
    assert "the deep models' final trainings draw them from a fresh random phase per segment at each epoch" in header


def test_a_budget_sharing_a_built_in_budgets_tuning_may_train_on_a_schedule_of_its_own():
    longer = replace(
        BUDGETS["recipe"], name="recipe_long", tuning_from="fast", resample_final=True, epochs=48, early_stopping=10
    )
    assert longer.for_tuning() == BUDGETS["fast"] and longer.for_baselines() == BUDGETS["fast"]
    cnn = TrainConfig(dataset="kedzierski-4w", model="cnn", features="set_1")
    trained = cell_train_config(longer, cnn, 100.0)
    assert (trained.epochs, trained.extend_epochs, trained.early_stopping, trained.ensemble) == (48, 24, 10, 4)
    assert trained.resample_train and trained.train_stride == 40
    # a budget file's name says nothing of its numbers: there the schedules must be equal to share
    assert replace(longer, tuning_from="tiny").for_tuning() == replace(
        BUDGETS["fast"], name="tiny", epochs=48, early_stopping=10
    )


def test_a_clipping_budget_tunes_and_trains_with_clipped_gradients_and_shares_the_baselines(workdir, tmp_path):
    clipping = replace(TINY, grad_clip=0.5)
    assert clipping.key != TINY.key and replace(clipping, grad_clip=None).key == TINY.key
    assert clipping.for_tuning() == clipping and clipping.for_baselines() == TINY
    config = replace(finished_config(), budget=clipping, protocols=("paper",), models=("cnn", "gbm"), seeds=1)
    reproduction = reproduce(replace(config, feature_sets=("set_1",)), workdir)
    record, baseline = reproduction.cell_records()
    assert record["tuning"]["study"].endswith(f"-params-chunk4s-clip0.5-{clipping.key}")
    bundle = json.loads((workdir / record["runs"][0]["run"] / "bundle.json").read_text())
    assert bundle["train_config"]["grad_clip"] == 0.5
    baseline_bundle = json.loads((workdir / baseline["runs"][0]["run"] / "bundle.json").read_text())
    assert baseline_bundle["train_config"]["grad_clip"] is None
    assert reproduction.cell_path("paper", "gbm", "set_1").parts[-4] == TINY.key
    header = write_report(reproduction, tmp_path)["md"].read_text()
    assert "batch 256, gradients clipped to an L2 norm of 0.5;" in header


def test_a_warm_starting_budget_starts_each_set_from_the_best_points_of_the_sets_before_it(workdir):
    warm = replace(TINY, warm_start=True)
    assert warm.key != TINY.key and replace(warm, warm_start=False).key == TINY.key
    assert warm.for_tuning() == TINY and warm.for_baselines() == TINY
    config = replace(finished_config(), budget=warm, protocols=("paper",), models=("cnn",), seeds=1)
    reproduction = reproduce(replace(config, feature_sets=("set_1", "set_2", "set_3")), workdir)
    set_1, set_2, set_3 = reproduction.cell_records()
    assert set_1["tuning"]["study"].endswith(f"-params-chunk4s-{TINY.key}")  # the first set of its view: cold
    assert set_2["tuning"]["study"].endswith(f"-params-chunk4s-warm1-{TINY.key}")
    assert set_3["tuning"]["study"].endswith(f"-params-chunk4s-warm2-{TINY.key}")
    storage = set_3["tuning"]["storage"]
    first_trials = optuna.load_study(study_name=set_3["tuning"]["study"], storage=storage).trials[:2]
    assert [t.params for t in first_trials] == [{**r["params"], "lr": r["lr"]} for r in (set_1, set_2)]


def test_another_split_keeps_its_own_records(finished, workdir):
    reproduction, _ = finished
    other = Reproduction(replace(finished_config(), chunk_seconds=5.0), workdir)
    assert reproduction.pending() == 0 and other.pending() == 16  # 8 stage-1 studies and 8 cells, none shared
    assert other.cell_path("paper", "cnn", "set_1").parent.parent.name == "paper-chunk5s"
    assert other.cell_path("runs", "cnn", "set_1").parent.parent.name == "runs-chunk5s"
    seeded = Reproduction(replace(finished_config(), chunk_seconds=10.0, split_seed=7), workdir)
    assert seeded.stage1_path("paper", "cnn", "imu").parent.parent.name == "paper-seed7"
    assert (
        Reproduction(replace(finished_config(), chunk_seconds=10.0), workdir)
        .storage("paper")
        .endswith(f"{TINY.key}/paper/studies.db")
    )


def budget_file(folder, text, name="budget.yaml"):
    path = folder / name
    path.write_text(text)
    return path


def test_a_budget_file_starts_from_a_named_budget_or_gives_every_field(tmp_path):
    path = budget_file(tmp_path, "name: long\nbase: fast\nepochs: 150\nearly_stopping: 20\nresample_train: true\n")
    budget = get_budget(str(path))
    assert budget == replace(BUDGETS["fast"], name="long", epochs=150, early_stopping=20, resample_train=True)
    assert budget.key.startswith("long-") and budget.key != replace(budget, epochs=100).key
    whole = budget_file(tmp_path, json.dumps({**BUDGETS["smoke"].to_dict(), "name": "mine"}), "mine.json")
    assert get_budget(str(whole)) == replace(BUDGETS["smoke"], name="mine")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("name: x\nbase: fast\nepoch: 3\n", "unknown budget field(s) epoch; valid: base, name, seq_len_trials"),
        ("base: fast\n", "'name' must be letters, digits or _ (it names the budget's records), not None"),
        ("name: fast\nbase: fast\n", "'fast' is a built-in budget; give this budget its own name"),
        ("name: x\nbase: huge\n", "base 'huge' is not a named budget (paper, fast, smoke, recipe)"),
        ("name: x\nepochs: 3\n", "missing budget field(s) seq_len_trials, seq_len_epochs, params_trials"),
        ("name: x\nbase: fast\nepochs: 2.5\n", "epochs must be a whole number, not 2.5"),
        ("name: x\nbase: fast\nparams_trials: 0\n", "params_trials must be > 0"),
        ("name: x\nbase: fast\nstride_seconds: -1\n", "stride_seconds must be ≥ 0"),
        ("name: x\nbase: fast\nresample_train: 1\n", "resample_train must be true or false, not 1"),
        ("name: x\nbase: fast\nmonitor: accuracy\n", "monitor must be one of val_loss, val_accuracy, not 'accuracy'"),
        ("name: x\nbase: fast\ngrad_clip: high\n", "grad_clip must be a number or null, not 'high'"),
        ("name: x\nbase: fast\ngrad_clip: -1\n", "grad_clip must be > 0, or unset for no clipping; got -1"),
        ("name: x\nbase: fast\nema_decay: 1.5\n", "ema_decay must be in [0, 1) (0: off), got 1.5"),
        ("name: x\nbase: fast\nema_decay: high\n", "ema_decay must be a number, not 'high'"),
        ("name: x\nbase: fast\nstride_seconds: wide\n", "stride_seconds must be a number of seconds, not 'wide'"),
        ("name: x\nbase: fast\ntuning_from: 5\n", "tuning_from must name a budget (letters, digits or _), not 5"),
        ("- 1\n", "a budget file holds a mapping of budget fields to values"),
        ("name: [\n", "cannot read budget file"),
    ],
)
def test_a_bad_budget_file_is_named_with_its_problem(tmp_path, text, message):
    path = budget_file(tmp_path, text)
    with pytest.raises(ConfigError) as error:
        get_budget(str(path))
    assert str(path) in str(error.value) and message in str(error.value)


def test_the_committed_budget_files_are_the_budgets_of_the_tables_beside_them():
    results = Path(__file__).parents[2] / "results" / "budgets"
    files = sorted(results.glob("*/budget.yaml"))
    assert files, f"no budget files under {results}"
    for path in files:
        key = get_budget(str(path)).key
        tables = sorted(path.parent.glob("*/table.json"))
        assert tables, f"{path}: no table beside it"
        for table in tables:
            assert Budget(**json.loads(table.read_text())["budget"]).key == key, table


def test_a_budget_file_with_the_numbers_of_a_budget_finds_its_records(finished, workdir, tmp_path):
    path = budget_file(tmp_path, json.dumps(TINY.to_dict()), "tiny.json")
    args = ["reproduce", "borealtc", "--budget", str(path), "--protocol", "paper,runs", "--models", "cnn,rnn"]
    args += ["--sets", "set_1,set_4", "--chunk-seconds", "4", "--seeds", "2", "--report-only"]
    result = CliRunner().invoke(app, [*args, "--workdir", str(workdir), "--results", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert f"0 step(s) not computed under the {TINY.key} budget" in result.output
    assert "Budget `tiny`: stage 1 (window length) 2 trials × 3 epochs" in (tmp_path / "borealtc/table.md").read_text()
    missing = CliRunner().invoke(app, ["reproduce", "borealtc", "--budget", "huge.yaml", "--workdir", str(workdir)])
    assert missing.exit_code == 2 and "cannot read budget file huge.yaml" in missing.output


def test_every_step_runs_once_in_order(finished):
    reproduction, steps = finished
    # per protocol: stage 1 for 2 models x 2 views, then 2 sets x 2 models
    assert len(steps) == 2 * (4 + 4)
    assert steps[:4] == [
        "paper cnn window length on set_2",
        "paper rnn window length on set_2",
        "paper cnn window length on set_6",
        "paper rnn window length on set_6",
    ]
    assert steps[4:8] == ["paper set_1 cnn", "paper set_1 rnn", "paper set_4 cnn", "paper set_4 rnn"]
    assert steps[8].startswith("runs ")
    assert reproduction.pending() == 0


def test_stage_1_runs_on_the_same_set_of_each_view_whatever_sets_are_asked_for(workdir):
    whole = Reproduction(replace(finished_config(), feature_sets=None), workdir).plan
    for sets in (("set_4",), ("set_1", "set_5"), ("set_3", "set_6")):
        plan = Reproduction(replace(finished_config(), feature_sets=sets), workdir).plan
        assert plan.representative == {
            view: whole.representative[view] for view in dict.fromkeys(plan.views[s] for s in sets)
        }
    assert whole.representative == {"pro": "set_2", "imu": "set_6"}  # the paper's, from its reference table


def test_cells_use_the_tuned_window_and_parameters(finished, workdir):
    reproduction, _ = finished
    records = reproduction.cell_records()
    assert len(records) == 8
    for record in records:
        stage1 = json.loads(reproduction.stage1_path(record["protocol"], record["model"], record["view"]).read_text())
        assert record["seq_len"] == stage1["seq_len"]
        default = reproduction.prepared.definition.default_seq_len(record["view"], record["model"])
        assert round(default / 2) <= record["seq_len"] <= 2 * default
        assert [r["seed"] for r in record["runs"]] == [0, 1]
        assert 1e-4 <= record["lr"] <= 1e-2
        assert record["tuning"]["completed"] + record["tuning"]["pruned"] == TINY.params_trials
        for run in record["runs"]:
            bundle = json.loads((workdir / run["run"] / "bundle.json").read_text())
            assert bundle["seq_len"] == record["seq_len"]
            assert bundle["train_config"]["lr"] == record["lr"]
            assert bundle["train_config"]["seed"] == run["seed"]
            assert bundle["train_config"]["train_stride"] == TINY.stride(bundle["view"]["rate"])
            assert bundle["split"]["protocol"] == record["protocol"]
            assert bundle["metrics"]["test"]["accuracy"] == run["test_accuracy"]
            for key, value in record["params"].items():
                assert bundle["model"]["params"][key] == value


def test_a_second_run_computes_nothing_and_a_lost_record_only_its_step(finished, workdir):
    reproduction, _ = finished
    config = reproduction.config
    again = []
    reproduce(config, workdir, on_step=lambda label, record: again.append(label))
    assert again == []
    lost = reproduction.cell_path("runs", "rnn", "set_4")
    before = json.loads(lost.read_text())
    lost.unlink()
    reproduce(config, workdir, on_step=lambda label, record: again.append(label))
    assert again == ["runs set_4 rnn"]
    after = json.loads(lost.read_text())
    # the trained bundles and the finished study are found again, so the numbers are identical
    assert [r["test_accuracy"] for r in after["runs"]] == [r["test_accuracy"] for r in before["runs"]]
    assert after["params"] == before["params"] and after["lr"] == before["lr"]


def test_a_cell_of_fewer_seeds_trains_the_missing_seeds_and_one_of_more_reports_those_asked_for(
    finished, workdir, tmp_path
):
    copy = tmp_path / "copy"
    shutil.copytree(workdir, copy)
    one_cell = replace(finished_config(), protocols=("paper",), models=("cnn",), feature_sets=("set_1",))
    before = paper_cnn_set_1(Reproduction(one_cell, copy))
    more = Reproduction(replace(one_cell, seeds=3), copy)
    assert more.pending() == 1 and more.cell_records() == []  # 2 seeds of 3: not done, not reported
    steps = []
    reproduce(more.config, copy, on_step=lambda label, record: steps.append(label))
    assert steps == ["paper set_1 cnn"]
    after = paper_cnn_set_1(more)
    # the two finished trainings are found (the same numbers), the third seed is trained
    assert [r["seed"] for r in after["runs"]] == [0, 1, 2]
    assert after["runs"][:2] == [{**r, "seconds": after["runs"][i]["seconds"]} for i, r in enumerate(before["runs"])]
    fewer = Reproduction(replace(one_cell, seeds=1), copy)
    assert fewer.pending() == 0 and paper_cnn_set_1(fewer)["runs"] == after["runs"][:1]


def test_report_tables_agree_with_the_records(finished, tmp_path):
    reproduction, _ = finished
    paths = write_report(reproduction, tmp_path)
    rows = list(csv.DictReader(paths["csv"].open()))
    assert len(rows) == 8
    records = {(r["protocol"], r["features"], r["model"]): r for r in reproduction.cell_records()}
    for row in rows:
        record = records[(row["protocol"], row["features"], row["model"])]
        accuracies = [r["test_accuracy"] for r in record["runs"]]
        assert float(row["accuracy_mean"]) == pytest.approx(sum(accuracies) / 2)
        assert int(row["seeds"]) == 2
        paper = reference_for("borealtc").value(row["features"], row["model"])
        assert row["paper_accuracy"] == (str(paper) if row["protocol"] == "paper" else "")
    table = paths["md"].read_text()
    assert "# borealtc — Table IV of the paper" in table
    assert "## paper protocol" in table and "## runs protocol" in table
    assert "Budget `tiny`" in table and "2 training seed(s)" in table
    assert reproduction.prepared.fingerprint[:16] in table
    line = next(x for x in table.splitlines() if x.startswith("| set_1 |"))
    cnn = records[("paper", "set_1", "cnn")]
    mean = sum(r["test_accuracy"] for r in cnn["runs"]) / 2
    assert f"{mean:.4f}" in line and "(0.9191)" in line  # ours, then the paper's CNN value
    meta = json.loads(paths["json"].read_text())
    assert meta["protocols"] == ["paper", "runs"] and meta["seeds"] == 2
    assert meta["seconds_total"] == pytest.approx(
        sum(step_seconds(r) for r in meta["stage1"]) + sum(r["time_seconds"] for r in meta["cells"])
    )
    for name in ("confusion-paper-set_1", "confusion-runs-set_4", "vs_paper"):
        assert paths[name].stat().st_size > 1000
    here = {"commit": git_commit(), "machine": machine()}
    assert all(r["commit"] == here["commit"] and r["machine"] == here["machine"] for r in meta["records"])
    assert meta["computed_at"] == [{**here, "steps": 16}]  # 8 cells and 8 stage-1 studies
    assert f"- Steps computed at: commit `{here['commit']}` on {here['machine']} (16)." in table


def test_steps_keep_the_commit_their_process_started_with(workdir, tmp_path, monkeypatch):
    config = replace(finished_config(), protocols=("paper",), seeds=1, models=("gbm",), feature_sets=("set_1",))
    reproduction = Reproduction(config, fresh_workdir(workdir, tmp_path))
    started_with = reproduction.provenance
    monkeypatch.setattr("surfclass.reproduce.runner.stamp", lambda: {"commit": "moved-on", "machine": "m"})
    (record,) = reproduction.run()
    assert (record["commit"], record["machine"]) == (started_with["commit"], started_with["machine"])


def test_a_source_tree_outside_git_takes_its_commit_from_the_environment(monkeypatch):
    def no_checkout(command, **kwargs):
        raise subprocess.CalledProcessError(128, command, stderr="fatal: not a git repository")

    monkeypatch.setattr("surfclass.reproduce.provenance.subprocess.run", no_checkout)
    monkeypatch.delenv("SURFCLASS_COMMIT", raising=False)
    assert git_commit() == "unknown"
    monkeypatch.setenv("SURFCLASS_COMMIT", " 860396cfbd\n")
    assert git_commit() == "860396cfbd+export"


def test_steps_without_a_recorded_commit_are_counted_apart():
    old = [cell("set_1", "cnn", [0.9]), cell("set_2", "cnn", [0.8])]
    new = [{**cell("set_3", "cnn", [0.7]), "commit": "abc", "machine": "m"}]
    entries = computed_at([*new, *old])
    assert entries == [{"commit": None, "machine": None, "steps": 2}, {"commit": "abc", "machine": "m", "steps": 1}]
    assert computed_at_text(entries) == (
        "not recorded (2, computed before step records kept their commit); commit `abc` on m (1)"
    )
    assert computed_at_text([]) == "no steps yet"


def cell(features, model, accuracies, protocol="paper"):
    runs = [{"test_accuracy": a, "val_accuracy": a, "test_macro_f1": a} for a in accuracies]
    record = {"protocol": protocol, "features": features, "model": model, "runs": runs, "tuning": None}
    return {**record, "seq_len": 8, "seq_seconds": 1.2, "lr": 1e-3, "seconds": 10.0, "wall_seconds": 11.0}


def test_a_resumed_step_counts_its_trial_and_epoch_times():
    assert step_seconds(cell("set_1", "cnn", [0.9])) == 11.0  # one session: its wall time
    assert step_seconds({**cell("set_1", "cnn", [0.9]), "seconds": 250.0}) == 250.0  # resumed after a kill
    stage1 = {"tuning": {"seconds": 40.0}, "wall_seconds": 12.0}
    assert step_seconds(stage1) == 40.0
    row = summarise_cell({**cell("set_1", "cnn", [0.9]), "seconds": 250.0}, 0.9, 0.95)
    assert (row["time_seconds"], row["wall_seconds"]) == (250.0, 11.0)


def test_bold_marks_cells_above_the_authors_best_and_std_spans_seeds():
    reference = reference_for("borealtc")
    above = summarise_cell(cell("set_6", "cnn", [0.95, 0.97]), 0.9678, reference.authors_best)
    below = summarise_cell(cell("set_6", "rnn", [0.93]), 0.9564, reference.authors_best)
    assert above["accuracy_mean"] == pytest.approx(0.96) and above["accuracy_std"] == pytest.approx(0.0141421, 1e-5)
    assert accuracy_text(above) == "**0.9600 ± 0.0141**"
    assert accuracy_text(below) == "0.9300"
    assert accuracy_text(above, bold_allowed=False) == "0.9600 ± 0.0141"


def test_goals_compare_best_per_set_and_model_means(finished):
    reproduction, _ = finished
    rows = [
        summarise_cell(cell("set_1", "cnn", [0.95]), 0.9191, 0.9396),
        summarise_cell(cell("set_1", "rnn", [0.90]), 0.9236, 0.9396),
        summarise_cell(cell("set_4", "cnn", [0.90]), 0.9587, 0.9396),
        summarise_cell(cell("set_4", "rnn", [0.97]), 0.9435, 0.9396),
    ]
    result = goals(reproduction, rows)
    assert result["best_per_set"] == {
        "set_1": {"ours": 0.95, "paper": 0.9236},
        "set_4": {"ours": 0.97, "paper": 0.9587},
    }
    assert result["sets_at_or_above_paper"] == 2
    assert result["model_means"]["cnn"] == pytest.approx({"ours": 0.925, "paper": (0.9191 + 0.9587) / 2})
    assert result["models_at_or_above_paper"] == 1  # rnn 0.935 >= 0.93355; cnn 0.925 < 0.9389


def test_bad_names_are_clear_errors(workdir):
    with pytest.raises(ConfigError, match="unknown model"):
        Reproduction(ReproduceConfig("borealtc", TINY, models=("lstm",)), workdir)
    with pytest.raises(ConfigError, match="set_9"):
        Reproduction(ReproduceConfig("borealtc", TINY, feature_sets=("set_9",)), workdir)
    with pytest.raises(ConfigError, match="unknown protocol"):
        ReproduceConfig("borealtc", TINY, protocols=("kfolds",))
    with pytest.raises(ConfigError, match="folds must be at least 2"):
        ReproduceConfig("borealtc", TINY, protocols=("kfold",), folds=1)
    with pytest.raises(ConfigError, match="seeds must be >= 1"):
        ReproduceConfig("borealtc", TINY, seeds=0)
    with pytest.raises(ConfigError, match="workers must be >= 1"):
        ReproduceConfig("borealtc", TINY, workers=0)


@pytest.fixture(scope="module")
def parallel(workdir, tmp_path_factory):
    """The CNN cells of `finished` (paper protocol, seed 0) computed again by two worker processes: one per view."""
    copy = tmp_path_factory.mktemp("parallel") / "work"
    shutil.copytree(workdir / "prepared", copy / "prepared")
    config = replace(finished_config(), protocols=("paper",), models=("cnn",), seeds=1, workers=2)
    steps = []
    return reproduce(config, copy, on_step=lambda label, record: steps.append(label)), steps


def test_workers_compute_each_step_once_with_the_same_numbers(finished, parallel):
    reproduction, steps = parallel
    sequential, sequential_steps = finished
    assert sorted(steps) == sorted(s for s in sequential_steps if s.startswith("paper ") and "cnn" in s)
    assert reproduction.pending() == 0
    # one chain per process, one thread each: the same studies and bit-identical trainings
    expected = {(r["model"], r["features"]): r for r in sequential.cell_records() if r["protocol"] == "paper"}
    for record in reproduction.cell_records():
        reference = expected[(record["model"], record["features"])]
        assert record["params"] == reference["params"] and record["lr"] == reference["lr"]
        assert record["runs"][0]["test_accuracy"] == reference["runs"][0]["test_accuracy"]


def test_workers_start_deep_models_on_the_fastest_view_first_and_the_slowest_model_first(workdir):
    models = ("gbm", "cnn", "rnn", "transformer", "mamba")
    reproduction = Reproduction(replace(finished_config(), models=models), workdir)
    chains = sorted(dict.fromkeys(chain for _, chain, _, _ in reproduction.steps()), key=reproduction.chain_priority)
    slowest_first = ("transformer", "mamba", "rnn", "cnn")
    assert [tuple(chain) for chain in chains] == [
        *[(protocol, model, "imu") for model in slowest_first for protocol in ("paper", "runs")],
        *[(protocol, model, "pro") for model in slowest_first for protocol in ("paper", "runs")],
        ("paper", "gbm", "imu"),
        ("runs", "gbm", "imu"),
        ("paper", "gbm", "pro"),
        ("runs", "gbm", "pro"),
    ]


def test_a_broken_step_record_is_named(tmp_path):
    record = tmp_path / "cnn-set_1.json"
    record.write_text('{"runs": [')  # cut short
    with pytest.raises(DataError, match=r"cnn-set_1.json: not a JSON step record \(.*\); delete it"):
        read_record(record, "runs")
    record.write_text('{"model": "cnn"}')
    with pytest.raises(DataError, match=r"cnn-set_1\.json: the step record lacks runs, seeds; delete it"):
        read_record(record, "runs", "seeds")
    assert read_record(record, "model") == {"model": "cnn"}


def test_a_failing_chain_leaves_the_other_chains_finished(parallel, tmp_path):
    reproduction, _ = parallel
    copy = tmp_path / "work"
    shutil.copytree(reproduction.folder.parents[2], copy)  # studies and runs are found again: only cells rerun
    again = Reproduction(reproduction.config, copy)
    for record in again.folder.glob("paper-chunk4s/cells/*.json"):
        record.unlink()
    again.stage1_path("paper", "cnn", "imu").write_text("{}")  # a stage-1 record without its window length
    with pytest.raises(
        DataError, match=r"paper-chunk4s/seq_len/cnn-imu.json: the step record lacks seq_len; delete it"
    ):
        again.run()
    done = {(r["model"], r["features"]) for r in again.cell_records()}
    assert done == {("cnn", "set_1")}


def test_run_directories_follow_the_training_config(finished, workdir):
    reproduction, _ = finished
    record = reproduction.cell_records()[0]
    bundle = json.loads((workdir / record["runs"][0]["run"] / "bundle.json").read_text())
    config = TrainConfig.from_dict(bundle["train_config"])
    assert run_directory(config, workdir) == workdir / record["runs"][0]["run"]


def test_report_only_writes_the_table_of_what_is_finished(workdir, tmp_path):
    args = ["reproduce", "borealtc", "--budget", "smoke", "--sets", "set_1", "--report-only"]
    folders = ["--workdir", str(workdir), "--results", str(tmp_path)]
    result = CliRunner().invoke(app, [*args, *folders])
    assert result.exit_code == 0, result.output
    assert "borealtc: 8 step(s) not computed under the smoke-c968540f budget are left out" in result.stdout
    table = (tmp_path / "borealtc" / "table.md").read_text()
    assert "Budget `smoke`" in table and "## paper protocol" not in table and "Time: 0.0 min" in table
    assert json.loads((tmp_path / "borealtc" / "table.json").read_text())["cells"] == []
    resampled = CliRunner().invoke(app, [*args, "--resample-train", *folders])
    assert resampled.exit_code == 0, resampled.output
    key = replace(get_budget("smoke"), resample_train=True).key
    assert key != "smoke-c968540f" and f"8 step(s) not computed under the {key} budget" in resampled.stdout
    assert "a fresh random phase per segment at each epoch" in (tmp_path / "borealtc" / "table.md").read_text()


def finished_table(finished, tmp_path):
    """The `table.json` of the finished reproduction, as data."""
    reproduction, _ = finished
    return json.loads(write_report(reproduction, tmp_path / "first")["json"].read_text())


def write_table(table, path):
    path.write_text(json.dumps(table))
    return path


def fresh_workdir(workdir, tmp_path):
    """A work directory holding only the prepared dataset of `workdir`."""
    fresh = tmp_path / "fresh"
    shutil.copytree(workdir / "prepared", fresh / "prepared")
    return fresh


def test_a_table_json_continues_the_reproduction_in_an_empty_workdir(finished, workdir, tmp_path):
    reproduction, _ = finished
    first = write_report(reproduction, tmp_path / "first")
    fresh = fresh_workdir(workdir, tmp_path)
    again = Reproduction(finished_config(), fresh)
    assert again.pending() == reproduction.pending() + 16  # 8 stage-1 studies and 8 cells
    assert again.import_table(first["json"]) == (16, 0)
    assert again.pending() == 0 and again.import_table(first["json"]) == (0, 16)
    steps = []
    reproduce(finished_config(), fresh, on_step=lambda label, record: steps.append(label))
    assert steps == [] and not (fresh / "runs").exists()  # nothing computed
    second = write_report(again, tmp_path / "second")
    assert second["md"].read_text() == first["md"].read_text()
    assert json.loads(second["json"].read_text())["cells"] == json.loads(first["json"].read_text())["cells"]
    for name in ("confusion-paper-set_1", "confusion-runs-set_4"):  # drawn from the records' matrices
        assert second[name].stat().st_size > 1000


def test_a_table_without_confusion_matrices_still_gives_its_table(finished, workdir, tmp_path):
    table = finished_table(finished, tmp_path)
    for record in table["records"]:
        for run in record["runs"]:
            del run["test_confusion"]
    old = write_table(table, tmp_path / "old.json")
    again = Reproduction(finished_config(), fresh_workdir(workdir, tmp_path))
    assert again.import_table(old) == (16, 0)
    paths = write_report(again, tmp_path / "second")
    assert not any(name.startswith("confusion-") for name in paths)  # their runs are not in this work directory
    assert json.loads(paths["json"].read_text())["cells"] == table["cells"]


def test_a_resampling_reproduction_takes_only_the_baseline_cells_of_a_plain_table(finished, workdir, tmp_path):
    table = finished_table(finished, tmp_path)
    table["records"].append({**table["records"][0], "model": "gbm", "tuning": None})
    plain = write_table(table, tmp_path / "plain.json")
    config = replace(finished_config(), budget=replace(TINY, resample_train=True), models=("cnn", "gbm"))
    again = Reproduction(config, fresh_workdir(workdir, tmp_path))
    assert again.import_table(plain) == (1, 0)
    record = table["records"][-1]
    path = again.cell_path(record["protocol"], "gbm", record["features"])
    assert path.parent.parent.parent.name == TINY.key and read_record(path, "runs") == record


def test_a_table_of_other_seeds_gives_its_window_lengths_only(finished, workdir, tmp_path):
    reproduction, _ = finished
    first = write_report(reproduction, tmp_path / "first")
    again = Reproduction(replace(finished_config(), seeds=3), fresh_workdir(workdir, tmp_path))
    assert again.import_table(first["json"]) == (8, 0)  # the 8 stage-1 studies; the 8 cells hold 2 seeds
    assert again.pending() == 8
    for record in json.loads(first["json"].read_text())["stage1"]:
        path = again.stage1_path(record["protocol"], record["model"], record["view"])
        assert read_record(path, "seq_len") == record


@pytest.mark.parametrize(
    "change, error, message",
    [
        ({"data_fingerprint": "0" * 64}, DataError, r"old\.json: computed on other data \(fingerprint 000000000000,"),
        (
            {"budget": {**TINY.to_dict(), "epochs": 9}},
            ConfigError,
            r"computed under the tiny-\w{8} budget; this .* tiny-",
        ),
        (
            {"split_seed": 7},
            ConfigError,
            r"has split seed, chunk and gap seconds, folds \(7, 4\.0, 0\.0, 5\); this .* \(69, 4\.0, 0\.0, 5\)",
        ),
        (
            {"gap_seconds": 1.0},
            ConfigError,
            r"has split seed, chunk and gap seconds, folds \(69, 4\.0, 1\.0, 5\); this .* \(69, 4\.0, 0\.0, 5\)",
        ),
        ({"dataset": "kedzierski-4w"}, ConfigError, r"old\.json is a table of 'kedzierski-4w', not of 'borealtc'"),
        ({"budget": {"name": "tiny", "width": 3}}, DataError, r"the table's budget is not a budget"),
        ({"records": [{"model": "cnn"}] * 2}, DataError, r"old\.json: a step record of the table lacks 'protocol'"),
        ({"stage1": ["set_6"]}, DataError, r"old\.json: a step record of the table is not a JSON object"),
        (
            {"records": None, "stage1": None, "seeds": None},
            DataError,
            r"not a reproduction table\.json: it lacks seeds, records, stage1$",
        ),
    ],
)
def test_a_table_of_another_reproduction_is_refused(finished, workdir, tmp_path, change, error, message):
    table = finished_table(finished, tmp_path)
    table.update(change)
    for key in [k for k, v in change.items() if v is None]:
        del table[key]
    old = write_table(table, tmp_path / "old.json")
    again = Reproduction(finished_config(), fresh_workdir(workdir, tmp_path))
    with pytest.raises(error, match=message):
        again.import_table(old)
    assert again.pending() == 16  # nothing written


def test_the_cli_names_a_table_it_refuses(finished, workdir, tmp_path):
    reproduction, _ = finished
    first = write_report(reproduction, tmp_path / "first")
    fresh = fresh_workdir(workdir, tmp_path)
    args = ["reproduce", "borealtc", "--budget", "smoke", "--chunk-seconds", "4", "--seeds", "2", "--report-only"]
    result = CliRunner().invoke(app, [*args, "--from-table", str(first["json"]), "--workdir", str(fresh)])
    assert result.exit_code == 2, result.output
    assert "computed under the tiny-" in result.output and "this reproduction uses smoke-c968540f" in result.output
    assert not (fresh / "reproduce").exists()


def test_an_ensemble_budget_shares_tuning_and_baselines_and_trains_cross_fitted_ensembles(finished, workdir, tmp_path):
    reproduction, _ = finished
    ensembling = replace(TINY, ensemble=2)
    assert ensembling.key != TINY.key and replace(ensembling, ensemble=1).key == TINY.key
    assert ensembling.for_tuning() == TINY and ensembling.for_baselines() == TINY
    config = replace(
        finished_config(), budget=ensembling, protocols=("paper",), models=("cnn", "gbm"), feature_sets=("set_1",)
    )
    reproduce(replace(config, budget=TINY, models=("gbm",)), workdir)  # the baseline cell it should share
    assert Reproduction(config, workdir).pending() == 1  # tuning and the baseline cell are shared; the cnn cell is new
    record, baseline = reproduce(config, workdir).cell_records()
    plain = paper_cnn_set_1(reproduction)
    assert record["params"] == plain["params"] and baseline["model"] == "gbm"
    for run in record["runs"]:
        meta = json.loads((workdir / run["run"] / "bundle.json").read_text())
        assert meta["model"]["ensemble"]["members"] == 2 and len(meta["metrics"]["training"]["members"]) == 2
    header = write_report(Reproduction(config, workdir), tmp_path)["md"].read_text()
    assert "each deep model a cross-fitted ensemble of 2 members" in header


def test_a_transfer_budget_screens_the_other_sets_points_and_completes_the_best(workdir, tmp_path):
    sobol = replace(TINY, tuning_design="sobol")  # studies of one model that start from different points
    transferring = replace(sobol, ensemble=2, transfer=True)
    assert transferring.for_tuning() == sobol and transferring.for_baselines() == TINY
    config = replace(
        finished_config(), budget=transferring, protocols=("paper",), models=("cnn",), feature_sets=("set_1",), seeds=1
    )
    reproduction = reproduce(config, workdir)
    (record,) = reproduction.cell_records()
    screening = record["screening"]
    # its own point first, then the distinct best points of the other sets of its view (pro: set_2, set_3)
    assert screening[0]["from"] == "set_1" and {c["from"] for c in screening} <= {"set_1", "set_2", "set_3"}
    assert len({json.dumps([c["params"], c["lr"]], sort_keys=True) for c in screening}) == len(screening) >= 2
    (chosen,) = [c for c in screening if c["chosen"]]
    assert chosen["val_accuracy"] == max(c["val_accuracy"] for c in screening)
    assert (record["params"], record["lr"]) == (chosen["params"], chosen["lr"])
    # each candidate's paired difference to the own point, with a standard error over validation chunks
    assert (screening[0]["difference"], screening[0]["standard_error"]) == (0.0, 0.0)
    for candidate in screening[1:]:
        assert candidate["difference"] == pytest.approx(candidate["val_accuracy"] - screening[0]["val_accuracy"])
        assert candidate["standard_error"] > 0 or candidate["difference"] == 0
    # the screened accuracy, predicted again, is member 0's at its kept epoch
    members = json.loads((workdir / record["runs"][0]["run"] / "bundle.json").read_text())["metrics"]["training"]
    assert chosen["val_accuracy"] == pytest.approx(members["members"][0]["best_val_accuracy"], abs=1e-12)
    for candidate in screening:  # each screened by member 0 of its ensemble on the final schedule
        tuned = CellTuning(record["seq_len"], candidate["params"], candidate["lr"], None)
        run_dir = run_directory(reproduction.fold_config("paper", "cnn", "set_1", None, tuned, 0), workdir)
        assert (run_dir / "bundle.json").is_file() == candidate["chosen"]
        assert (run_dir / "member-1").is_dir() == candidate["chosen"]
    # the chosen ensemble, continued from its screened member, equals the one trained at once
    tuned = CellTuning(record["seq_len"], record["params"], record["lr"], None)
    chosen_config = reproduction.fold_config("paper", "cnn", "set_1", None, tuned, 0)
    at_once = train(chosen_config, fresh_workdir(workdir, tmp_path), progress=False)
    continued = json.loads((workdir / record["runs"][0]["run"] / "bundle.json").read_text())["metrics"]
    for role in ("val", "test"):
        assert continued[role]["loss"] == pytest.approx(at_once.metrics[role]["loss"], rel=1e-6)
        assert continued[role]["accuracy"] == at_once.metrics[role]["accuracy"]
    text = write_report(reproduction, tmp_path / "report")["md"].read_text()
    assert "screens its own tuned point and the best points of its view's other sets" in text
    paired = "" if chosen is screening[0] else f" ({chosen['difference']:+.4f} ± {chosen['standard_error']:.4f})"
    assert f"**{chosen['from']} {chosen['val_accuracy']:.4f}{paired}**" in text
    # screened again under a margin, the finished ensemble's member 0 predicts what its screen did
    strict = replace(config, budget=replace(transferring, transfer_margin=1e6))
    (kept,) = reproduce(strict, workdir).cell_records()
    for again, first in zip(kept["screening"], screening, strict=True):
        assert (again["val_accuracy"], again["difference"]) == (first["val_accuracy"], first["difference"])
        assert again["standard_error"] == pytest.approx(first["standard_error"], rel=1e-12)
    assert [c["chosen"] for c in kept["screening"]] == [True] + [False] * (len(screening) - 1)


def test_a_transfer_budget_without_ensembles_screens_whole_models_and_keeps_the_chosen_run(workdir):
    sobol = replace(TINY, tuning_design="sobol")
    config = replace(
        finished_config(),
        budget=replace(sobol, transfer=True),
        protocols=("paper",),
        models=("cnn",),
        feature_sets=("set_1",),
        seeds=1,
    )
    reproduction = reproduce(config, workdir)
    (record,) = reproduction.cell_records()
    (chosen,) = [c for c in record["screening"] if c["chosen"]]
    # one model per candidate, trained whole: the chosen one is the cell's run, its validation accuracy the same
    assert record["runs"][0]["val_accuracy"] == chosen["val_accuracy"]
    for candidate in record["screening"]:
        tuned = CellTuning(record["seq_len"], candidate["params"], candidate["lr"], None)
        assert (
            run_directory(reproduction.fold_config("paper", "cnn", "set_1", None, tuned, 0), workdir) / "bundle.json"
        ).is_file()
    # a margin no difference exceeds keeps the own point; the screened runs are found, not trained again
    strict = replace(config, budget=replace(config.budget, transfer_margin=1e6))
    (kept,) = reproduce(strict, workdir).cell_records()
    assert [c["chosen"] for c in kept["screening"]] == [True] + [False] * (len(kept["screening"]) - 1)
    assert [c["val_accuracy"] for c in kept["screening"]] == [c["val_accuracy"] for c in record["screening"]]
    assert (kept["params"], kept["lr"]) == (kept["screening"][0]["params"], kept["screening"][0]["lr"])
    assert kept["runs"][0]["val_accuracy"] == kept["screening"][0]["val_accuracy"]
    with pytest.raises(ConfigError, match="transfer_margin must be a number of standard errors >= 0, not -1"):
        replace(config.budget, transfer_margin=-1)


def test_ci_tables_show_each_cells_interval_over_test_chunks(finished, tmp_path):
    reproduction, _ = finished
    cnn = next(
        r
        for r in reproduction.cell_records()
        if (r["protocol"], r["features"], r["model"]) == ("paper", "set_1", "cnn")
    )
    intervals = [run["test_interval"] for run in cnn["runs"]]
    low, high = (sum(bounds) / len(bounds) for bounds in zip(*intervals, strict=True))
    for run in cnn["runs"]:
        assert run["test_interval"][0] <= run["test_accuracy"] <= run["test_interval"][1]
    with_ci = write_report(reproduction, tmp_path / "ci", ci=True)["md"].read_text()
    line = next(x for x in with_ci.splitlines() if x.startswith("| set_1 |"))
    assert f"[{low:.3f}–{high:.3f}]" in line
    plain = write_report(reproduction, tmp_path / "plain")["md"].read_text()
    assert "–0." not in next(x for x in plain.splitlines() if x.startswith("| set_1 |"))


def test_a_sobol_budget_names_its_studies_and_shares_the_baselines():
    sobol = replace(TINY, tuning_design="sobol")
    assert sobol.key != TINY.key and replace(sobol, tuning_design="random").key == TINY.key
    assert sobol.for_tuning() == sobol and sobol.for_baselines() == TINY
    with pytest.raises(ConfigError, match="tuning_design must be random or sobol, not 'lhs'"):
        replace(TINY, tuning_design="lhs")


def test_a_kfold_reproduction_tunes_every_fold_on_its_own_part_and_pools_their_tests(workdir, tmp_path):
    config = replace(
        finished_config(), protocols=("kfold",), folds=3, seeds=1, models=("cnn", "gbm"), feature_sets=("set_1",)
    )
    reproduction = reproduce(config, workdir)
    stage1 = [r for r in reproduction.stage1_records() if r["protocol"] == "kfold"]
    assert sorted(r["fold"] for r in stage1) == [0, 1, 2]
    studies = {reproduction.stage1_path("kfold", "cnn", "pro", fold) for fold in range(3)}
    assert len({path.parent.parent for path in studies}) == 3  # each fold's tuning apart
    for model in ("cnn", "gbm"):
        record = next(r for r in reproduction.cell_records() if (r["model"], r["protocol"]) == (model, "kfold"))
        assert record["protocol"] == "kfold" and [f["fold"] for f in record["folds"]] == [0, 1, 2]
        (run,) = record["runs"]
        folds = run["folds"]
        assert [f["run"] for f in folds] == sorted({f["run"] for f in folds}, key=[f["run"] for f in folds].index)
        assert run["test_windows"] == sum(f["test_windows"] for f in folds) == sum(map(sum, run["test_confusion"]))
        pooled_correct = sum(f["test_accuracy"] * f["test_windows"] for f in folds)
        assert run["test_accuracy"] == pytest.approx(pooled_correct / run["test_windows"])
        assert run["test_interval"][0] <= run["test_accuracy"] <= run["test_interval"][1]
        if model == "cnn":  # each fold trains with the window length its own stage 1 chose
            by_fold = {r["fold"]: r["seq_len"] for r in stage1 if r["model"] == "cnn"}
            assert [f["seq_len"] for f in folds] == [by_fold[k] for k in range(3)]
            assert len(record["tuning"]["folds"]) == 3
    table = write_report(reproduction, tmp_path / "kfold")["md"].read_text()
    assert "## kfold protocol" in table and "3-fold cross-validation over 4-s chunks" in table
    assert "| kfold fold 2 | cnn |" in table
    assert reproduce(config, workdir).pending() == 0


def test_a_weight_averaging_budget_reaches_the_deep_cells_final_trainings_only():
    from surfclass.reproduce.report import averaging_text

    averaging = replace(TINY, ema_decay=0.99)
    assert averaging.key != TINY.key and replace(averaging, ema_decay=0.0).key == TINY.key
    assert averaging.for_tuning() == TINY and averaging.for_baselines() == TINY
    cnn = TrainConfig(dataset="borealtc", model="cnn", features="set_1")
    gbm = TrainConfig(dataset="borealtc", model="gbm", features="set_1")
    assert cell_train_config(averaging, cnn, 6.5).ema_decay == 0.99
    assert cell_train_config(averaging, gbm, 6.5).ema_decay == 0.0
    assert averaging_text(0.99) == "; weights averaged (EMA, decay 0.99 per step)" and averaging_text(0.0) == ""
    with pytest.raises(ConfigError, match=r"ema_decay must be in \[0, 1\) \(0: off\), got 1.0"):
        replace(TINY, ema_decay=1.0)
