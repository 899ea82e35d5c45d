"""The training-throughput and prepare benchmarks: their rows, and the cases they refuse."""

import json

import pytest
from typer.testing import CliRunner

from surfclass.bench.train import DEFAULT_CASES
from surfclass.cli import app
from surfclass.datasets.store import PreparedDataset, prepare
from surfclass.models import create_model
from surfclass.splits import SplitConfig, get_split
from surfclass.training.data import window_data
from tests.datasets.borealtc_fixtures import write_borealtc_fixture

runner = CliRunner()


@pytest.fixture(scope="module")
def source_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("bench")
    write_borealtc_fixture(root / "sources" / "borealtc", runs_per_class=3, seconds=60)
    return root / "sources"


@pytest.fixture(scope="module")
def workdir(source_root):
    work = source_root.parent / "work"
    prepare("borealtc", source=source_root / "borealtc", workdir=work, progress=False)
    return work


def test_bench_train_times_every_model_case_and_batch_size(workdir):
    args = ["bench", "train", "--workdir", str(workdir), "--model", "rnn", "--model", "cnn", "--threads", "1"]
    result = runner.invoke(app, [*args, "--batch-size", "16", "--batch-size", "32", "--seconds", "0.2", "--json"])
    assert result.exit_code == 0, result.output
    rows = json.loads(result.stdout)
    expected = [(s, L, m, b) for s, L in DEFAULT_CASES for m in ("rnn", "cnn") for b in (16, 32)]
    assert [(r["feature_set"], r["seq_len"], r["model"], r["batch_size"]) for r in rows] == expected
    prepared = PreparedDataset.open("borealtc", workdir)
    for r in rows:
        data = window_data(prepared, r["feature_set"], SplitConfig(), r["seq_len"], roles=("train",))
        model = create_model(r["model"], len(data.features.columns), len(prepared.classes), r["seq_len"])
        assert r["view"] == data.view.name and r["threads"] == 1
        assert r["train_windows"] == len(data.windows["train"])
        assert r["parameters"] == sum(p.numel() for p in model.parameters())
        assert r["samples_per_s"] > 0
        assert r["epoch_s"] == pytest.approx(r["train_windows"] / r["samples_per_s"])
    table = runner.invoke(app, [*args, "--batch-size", "16", "--seconds", "0.1"])
    assert table.exit_code == 0 and "training throughput, 1 threads" in table.stdout


def test_bench_train_refuses_a_batch_size_the_windows_cannot_fill_twice(workdir):
    result = runner.invoke(
        app, ["bench", "train", "--workdir", str(workdir), "--model", "rnn", "--batch-size", "100000"]
    )
    assert result.exit_code == 2
    assert "borealtc set_6: " in result.stderr and "fewer than two batches of 100000" in result.stderr
    assert "Traceback" not in result.output


def test_bench_train_after_minirocket_times_every_case_again_on_numbas_chosen_layer(workdir):
    args = ["bench", "train", "--workdir", str(workdir), "--model", "cnn", "--threads", "1", "--batch-size", "16"]
    result = runner.invoke(app, [*args, "--seconds", "0.1", "--after-minirocket", "--json"])
    assert result.exit_code == 0, result.output
    rows = json.loads(result.stdout)
    assert [r["phase"] for r in rows] == ["before minirocket"] * 2 + ["after minirocket"] * 2
    before, after = rows[:2], rows[2:]
    for first, again in zip(before, after, strict=True):
        assert (first["feature_set"], first["model"]) == (again["feature_set"], again["model"])
        assert again["numba_layer"] == "workqueue" and "ratio" not in first
        assert again["ratio"] == pytest.approx(again["samples_per_s"] / first["samples_per_s"])
    table = runner.invoke(app, [*args, "--seconds", "0.05", "--after-minirocket"])
    assert table.exit_code == 0 and "before and after a MiniRocket fit" in table.stdout and "after" in table.stdout


def test_bench_prepare_times_a_fresh_prepare_and_the_unchanged_rerun(source_root):
    result = runner.invoke(app, ["bench", "prepare", "borealtc", "--source-root", str(source_root), "--json"])
    assert result.exit_code == 0, result.output
    (row,) = json.loads(result.stdout)
    assert row["dataset"] == "borealtc" and row["runs"] == 15 and row["rerun_status"] == "up-to-date"
    assert row["rows"]["imu"] == 15 * 6001 and row["prepare_s"] > 0 and row["rerun_unchanged_s"] > 0


def test_bench_train_members_times_one_by_one_against_batched(workdir):
    args = ["bench", "train", "--workdir", str(workdir), "--threads", "1", "--batch-size", "16", "--seconds", "0.1"]
    result = runner.invoke(app, [*args, "--model", "cnn,rnn", "--members", "1", "--members", "3", "--json"])
    assert result.exit_code == 0, result.output
    rows = json.loads(result.stdout)
    assert [(r["feature_set"], r["model"], r["members"]) for r in rows] == [
        (s, m, k) for s, _ in DEFAULT_CASES for m in ("cnn", "rnn") for k in (1, 3)
    ]
    for r in rows:
        assert r["separate_samples_per_s"] > 0 and r["batch_size"] == 16
        if r["model"] == "cnn":
            assert r["ratio"] == pytest.approx(r["batched_samples_per_s"] / r["separate_samples_per_s"])
        else:  # torch.func.vmap has no batching rule for the GRU
            assert r["batched_samples_per_s"] is None and "gru" in r["note"]
    table = runner.invoke(app, [*args, "--model", "cnn", "--members", "2"])
    assert table.exit_code == 0 and "ensemble members, samples/s" in table.stdout


def test_bench_windows_warms_up_and_reports_min_and_median(workdir):
    result = runner.invoke(
        app,
        [
            "bench",
            "windows",
            "--workdir",
            str(workdir),
            "--features",
            "set_1",
            "--seq-len",
            "8",
            "--chunk-seconds",
            "5",
            "--repeats",
            "2",
            "--json",
        ],
    )
    assert result.exit_code == 0, result.output
    (row,) = json.loads(result.stdout)
    prepared = PreparedDataset.open("borealtc", workdir)
    split = get_split(prepared, "pro", SplitConfig(chunk_seconds=5.0))
    assert row["train_windows"] == len(
        window_data(prepared, "set_1", split.config, 8, roles=("train",)).windows["train"]
    )
    for side in ("build", "build_and_iterate", "naive_build", "naive_build_and_iterate"):
        assert 0 < row[f"{side}_s"] <= row[f"{side}_median_s"] and row[f"{side}_peak_mb"] > 0
    assert row["repeats"] == 2
    assert row["speedup_build_and_iterate"] == pytest.approx(
        row["naive_build_and_iterate_s"] / row["build_and_iterate_s"]
    )


def test_a_phased_step_trains_exactly_as_a_plain_step(workdir):
    import torch

    from surfclass.bench.train import PHASES, endless_batches, phased_step

    def plain_step(model, optimizer, batches):  # the reference: forward, loss, backward, step
        def step():
            x, y = next(batches)
            loss = torch.nn.functional.cross_entropy(model(torch.from_numpy(x)), torch.from_numpy(y))
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            return {}, len(y)

        return step

    prepared = PreparedDataset.open("borealtc", workdir)
    data = window_data(prepared, "set_1", SplitConfig(), 8, roles=("train",))
    trained, results = [], {}
    for make_step in (plain_step, phased_step):
        torch.manual_seed(0)
        model = create_model("cnn", len(data.features.columns), len(prepared.classes), 8)
        optimizer = torch.optim.AdamW(model.parameters(), lr=1e-3)
        step = make_step(model, optimizer, endless_batches(data.windows["train"], 16))
        results[make_step] = [step() for _ in range(3)]
        trained.append(torch.cat([p.detach().flatten() for p in model.parameters()]))
    phased = results[phased_step]
    assert all(set(r) == set(PHASES) and min(r.values()) >= 0 and n == 16 for r, n in phased)
    assert torch.equal(trained[0], trained[1])


def test_bench_train_profile_times_each_phase_and_names_the_heaviest_operators(workdir):
    args = ["bench", "train", "--workdir", str(workdir), "--threads", "1", "--batch-size", "16", "--profile"]
    result = runner.invoke(app, [*args, "--model", "cnn,rnn", "--json"])
    assert result.exit_code == 0, result.output
    rows = json.loads(result.stdout)
    assert [(r["feature_set"], r["model"]) for r in rows] == [(s, m) for s, _ in DEFAULT_CASES for m in ("cnn", "rnn")]
    for r in rows:
        phases = [r[f"{p}_ms"] for p in ("batch", "forward", "backward", "optimizer")]
        assert min(phases) > 0 and r["samples_per_s"] == pytest.approx(16 / (sum(phases) / 1e3))
        shares = [o["share"] for o in r["top_operators"]]
        assert len(shares) == 5 and shares == sorted(shares, reverse=True) and 0 < sum(shares) <= 1
        assert all(o["calls"] >= 1 and o["name"] for o in r["top_operators"])
    assert any(o["name"].startswith("aten::") for r in rows for o in r["top_operators"])
    table = runner.invoke(app, [*args, "--model", "cnn"])
    assert table.exit_code == 0 and "where a training step, ms, goes (1 threads, batch 16)" in table.stdout
