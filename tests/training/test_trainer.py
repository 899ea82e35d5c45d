"""Training: real-data accuracy per model, selection on validation, the epoch rules, bundles, resume, determinism."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import replace

import numpy as np
import pytest
import torch
from safetensors.torch import load_file
from typer.testing import CliRunner

import surfclass
from surfclass.cli import app
from surfclass.errors import ConfigError
from surfclass.evaluation.calibration import fit_temperature
from surfclass.inference import WEIGHTS_FILE
from surfclass.inference.evaluate import evaluate_bundle
from surfclass.splits import SplitConfig
from surfclass.training import TrainConfig, train
from surfclass.training.data import window_data
from surfclass.training.fit import FitState, extended_limit, improves, run_epoch, stops_early
from surfclass.windows import WindowSet
from tests.datasets.borealtc_fixtures import prepared_borealtc_fixture


@pytest.fixture(scope="module")
def fixture_workdir(tmp_path_factory):
    return prepared_borealtc_fixture(tmp_path_factory.mktemp("train"))


@pytest.mark.parametrize("model", ["rnn", "cnn", "transformer", "mamba"])
def test_each_model_learns_borealtc_set_1(borealtc, real_workdir, model):
    config = TrainConfig(
        dataset="borealtc",
        model=model,
        features="set_1",
        epochs=8,
        extend_epochs=0,
        lr=3e-3,
        batch_size=256,
        train_stride=2,
        threads=2,
    )
    result = train(config, workdir=real_workdir, progress=False)
    assert result.metrics["test"]["accuracy"] >= 0.8, result.metrics["test"]["accuracy"]
    history = json.loads((result.path / "bundle.json").read_text())["metrics"]["training"]
    assert history["epochs"] == 8 and history["train_windows"] > 10_000


@pytest.mark.parametrize("monitor", ["val_loss", "val_accuracy"])
def test_kept_weights_are_the_best_on_validation(fixture_workdir, monitor):
    config = TrainConfig(
        dataset="borealtc",
        model="cnn",
        features="set_1",
        epochs=8,
        extend_epochs=0,
        split=SplitConfig(chunk_seconds=5.0),
        seed=1,
        monitor=monitor,
    )
    result = train(config, workdir=fixture_workdir, progress=False)
    rows = [line.split(",") for line in (result.path / "history.csv").read_text().splitlines()[1:]]
    losses, accuracies = [float(r[2]) for r in rows], [float(r[3]) for r in rows]
    by_loss = int(np.argmin(losses))
    by_accuracy = max(range(len(rows)), key=lambda i: (accuracies[i], -losses[i]))  # a tie: the lower loss
    assert by_loss != by_accuracy  # the two monitors keep different epochs of this run
    best = by_loss if monitor == "val_loss" else by_accuracy
    training = result.metrics["training"]
    assert training["monitor"] == monitor and training["best_epoch"] == best + 1
    assert result.metrics["val"]["loss"] == pytest.approx(losses[best], rel=1e-5)
    assert result.metrics["val"]["accuracy"] == pytest.approx(accuracies[best])
    assert (
        config.run_name() != replace(config, monitor="val_loss" if monitor != "val_loss" else "val_accuracy").run_name()
    )
    for name in ("confusion.png", "curves.png", "metrics.json", "bundle.json", WEIGHTS_FILE, "history.csv"):
        assert (result.path / name).is_file(), name
    assert not list(result.path.glob("checkpoint*"))
    assert train(config, workdir=fixture_workdir, progress=False).status == "complete"


def test_improves_by_monitor():
    state = FitState(max_epochs=5, best_state={}, best_loss=0.5, best_epoch=1)
    state.history.append({"val_loss": 0.5, "val_accuracy": 0.8})
    worse_loss_better_accuracy = {"val_loss": 0.7, "val_accuracy": 0.85}
    assert not improves("val_loss", worse_loss_better_accuracy, state)
    assert improves("val_accuracy", worse_loss_better_accuracy, state)
    assert improves("val_accuracy", {"val_loss": 0.4, "val_accuracy": 0.8}, state)  # a tie: the lower loss wins
    assert not improves("val_accuracy", {"val_loss": 0.6, "val_accuracy": 0.8}, state)
    assert improves("val_loss", {"val_loss": 9.0, "val_accuracy": 0.0}, FitState(max_epochs=5))  # the first epoch
    with pytest.raises(ConfigError, match="monitor must be one of val_loss, val_accuracy, not 'accuracy'"):
        TrainConfig(dataset="d", model="cnn", features="f", monitor="accuracy")


@pytest.mark.parametrize("grad_clip", [None, 0.05, 1e6])
def test_grad_clip_bounds_the_step_by_its_norm(grad_clip):
    # one batch, plain SGD with lr 1: the step is the gradient itself, rescaled to at most grad_clip
    torch.manual_seed(0)
    model = torch.nn.Sequential(torch.nn.Flatten(), torch.nn.Linear(8 * 3, 4))
    rng = np.random.default_rng(0)
    windows = WindowSet(rng.normal(size=(8, 3)).astype(np.float32), np.array([2] * 8), np.array([[0, 8]]), seq_len=8)
    x, y = next(windows.batches(8))
    torch.nn.functional.cross_entropy(model(torch.from_numpy(x)), torch.from_numpy(y).long()).backward()
    gradient_norm = float(torch.cat([p.grad.flatten() for p in model.parameters()]).norm())
    before = torch.cat([p.detach().flatten() for p in model.parameters()])
    run_epoch(model, windows, 8, torch.device("cpu"), torch.optim.SGD(model.parameters(), lr=1.0), 0, grad_clip)
    step = float((torch.cat([p.detach().flatten() for p in model.parameters()]) - before).norm())
    assert step == pytest.approx(min(gradient_norm, grad_clip or np.inf), rel=1e-5)
    assert gradient_norm > 0.05  # the middle case clips


def test_grad_clip_names_its_runs_and_refuses_nonpositive_norms():
    config = TrainConfig(dataset="d", model="rnn", features="f")
    assert replace(config, grad_clip=None).run_name() == config.run_name()  # runs from before the option keep names
    assert replace(config, grad_clip=6.0).run_name() != config.run_name()
    with pytest.raises(ConfigError, match="grad_clip must be > 0, or unset for no clipping; got 0"):
        replace(config, grad_clip=0)


def test_label_smoothing_smooths_the_training_loss_only():
    torch.manual_seed(0)
    model = torch.nn.Sequential(torch.nn.Flatten(), torch.nn.Linear(8 * 3, 4))
    rng = np.random.default_rng(1)
    windows = WindowSet(rng.normal(size=(16, 3)).astype(np.float32), np.arange(16) % 4, np.array([[0, 16]]), seq_len=8)
    x, y = windows.gather(np.arange(len(windows)))
    logits = model(torch.from_numpy(x)).detach()
    targets = torch.from_numpy(y).long()
    plain = float(torch.nn.functional.cross_entropy(logits, targets))
    smoothed = float(torch.nn.functional.cross_entropy(logits, targets, label_smoothing=0.2))
    no_step = torch.optim.SGD(model.parameters(), lr=0.0)  # a training pass that leaves the weights
    cpu = torch.device("cpu")
    trained, _ = run_epoch(model, windows, len(windows), cpu, no_step, 0, label_smoothing=0.2)
    evaluated, _ = run_epoch(model, windows, len(windows), cpu, label_smoothing=0.2)
    assert trained == pytest.approx(smoothed, rel=1e-6) and evaluated == pytest.approx(plain, rel=1e-6)
    config = TrainConfig(dataset="d", model="cnn", features="f")
    assert (
        replace(config, label_smoothing=0.0).run_name()
        == config.run_name()
        != replace(config, label_smoothing=0.1).run_name()
    )
    with pytest.raises(ConfigError, match=r"label_smoothing must be in \[0, 1\), got 1.0"):
        replace(config, label_smoothing=1.0)
    with pytest.raises(ConfigError, match="label smoothing applies to deep models only; gbm"):
        replace(config, model="gbm", label_smoothing=0.1)


def test_epoch_rules():
    config = TrainConfig(
        dataset="d", model="cnn", features="f", epochs=10, extend_epochs=5, improving_window=3, early_stopping=4
    )
    assert extended_limit(config, 10, 10, best_epoch=8) == 15  # still improving at the end: extend once
    assert extended_limit(config, 10, 10, best_epoch=7) == 10  # converged
    assert extended_limit(config, 15, 15, best_epoch=15) == 15  # only one extension
    assert extended_limit(config, 9, 10, best_epoch=9) == 10
    assert not stops_early(config, 9, best_epoch=6) and stops_early(config, 10, best_epoch=6)
    with pytest.raises(ConfigError, match="batch_size must be >= 1"):
        TrainConfig(dataset="d", model="cnn", features="f", batch_size=0)


def test_run_name_hashes_the_resolved_parameters(monkeypatch):
    from surfclass.models import _entry

    base = TrainConfig(dataset="d", model="cnn", features="f")
    defaults = _entry("cnn").defaults  # the registry's copy of the CNN's DEFAULT_PARAMS
    # a default given explicitly is the same run; another value, or a changed default, is a new one
    assert TrainConfig(dataset="d", model="cnn", features="f", params={"mlp_dim": defaults["mlp_dim"]}).run_name() == (
        base.run_name()
    )
    assert TrainConfig(dataset="d", model="cnn", features="f", params={"mlp_dim": 7}).run_name() != base.run_name()
    assert TrainConfig(dataset="d", model="cnn", features="f", weight_decay=1e-4).run_name() == base.run_name()
    before = base.run_name()
    monkeypatch.setitem(defaults, "mlp_dim", defaults["mlp_dim"] + 1)
    assert base.run_name() != before
    with pytest.raises(ConfigError, match="baseline 'gbm' has no parameter"):
        TrainConfig(dataset="d", model="gbm", features="f", params={"depth": 3}).run_name()


def test_resampled_training_draws_new_windows_each_epoch(fixture_workdir):
    common = dict(
        dataset="borealtc",
        model="cnn",
        features="set_1",
        epochs=3,
        extend_epochs=0,
        split=SplitConfig(chunk_seconds=5.0),
        train_stride=3,
        seed=2,
    )
    assert TrainConfig(**common, resample_train=False).run_name() == TrainConfig(**common).run_name()
    fixed = train(TrainConfig(**common), workdir=fixture_workdir, progress=False)
    resampled = train(TrainConfig(**common, resample_train=True), workdir=fixture_workdir, progress=False)
    again = train(TrainConfig(**common, resample_train=True), workdir=fixture_workdir, progress=False, force=True)
    assert resampled.path != fixed.path
    # the same number of windows per epoch, other windows: another training loss from the first epoch on
    assert resampled.metrics["training"]["train_windows"] == fixed.metrics["training"]["train_windows"]
    first_loss = [
        float(r.path.joinpath("history.csv").read_text().splitlines()[1].split(",")[1]) for r in (fixed, resampled)
    ]
    assert first_loss[0] != first_loss[1]
    # validation keeps its fixed windows; the draws are seeded: the same run gives the same numbers
    assert resampled.metrics["val"]["windows"] == fixed.metrics["val"]["windows"]
    assert again.metrics["test"] == resampled.metrics["test"]


def test_bundle_round_trip_gives_identical_predictions(fixture_workdir, tmp_path):
    config = TrainConfig(
        dataset="borealtc",
        model="rnn",
        features="set_6",
        epochs=2,
        extend_epochs=0,
        split=SplitConfig(chunk_seconds=5.0),
        seq_len=20,
        train_stride=5,
    )
    result = train(config, workdir=fixture_workdir, progress=False)
    predictor = surfclass.load(result.path)
    assert predictor.classes == ["asphalt", "flooring", "ice", "sandy_loam", "snow"]
    assert predictor.seq_len == 20 and predictor.rate == 100.0 and len(predictor.feature_names) == 11
    from surfclass.datasets.store import PreparedDataset

    prepared = PreparedDataset.open("borealtc", fixture_workdir)
    data = window_data(prepared, "set_6", config.split, 20)
    x_scaled, _ = data.windows["test"].gather(np.arange(200))
    raw = data.view.array(predictor.feature_names)
    x_raw = raw[data.windows["test"].starts[:200, None] + np.arange(20)]
    temperature = result.metrics["calibration"]["temperature"]
    assert predictor.temperature == temperature != 1.0
    val = window_data(prepared, "set_6", config.split, 20, strides={"train": 5, "val": 5}).windows["val"]
    with torch.no_grad():  # fitted on the validation windows with the kept weights, not on the test ones
        val_logits = predictor.model(torch.from_numpy(val.gather(np.arange(len(val)))[0])).numpy()
        test_logits = predictor.model(torch.from_numpy(x_scaled)).numpy()
    assert temperature == pytest.approx(fit_temperature(val_logits, val.labels), rel=1e-6)
    assert temperature != pytest.approx(fit_temperature(test_logits, data.windows["test"].labels[:200]), rel=1e-3)
    assert (result.path / "reliability.png").is_file()
    with torch.no_grad():  # the bundle's probabilities are the bare model's logits divided by its temperature
        direct = torch.softmax(predictor.model(torch.from_numpy(x_scaled)) / temperature, dim=-1).numpy()
    np.testing.assert_allclose(predictor.predict_proba(x_raw), direct, atol=1e-5)
    again = surfclass.load(result.path / "bundle.json")
    np.testing.assert_array_equal(again.predict_proba(x_raw), predictor.predict_proba(x_raw))
    assert set(predictor.predict(x_raw[:3])) <= set(predictor.classes)
    evaluated = evaluate_bundle(result.path, workdir=fixture_workdir)
    assert evaluated["accuracy"] == pytest.approx(result.metrics["test"]["accuracy"], abs=1e-12)
    assert evaluated["confusion"] == result.metrics["test"]["confusion"]
    after = result.metrics["calibration"]["test"]["after"]
    for key in ("ece", "nll", "brier"):
        assert evaluated["calibration"][key] == pytest.approx(after[key], abs=1e-4), key
    printed = CliRunner().invoke(app, ["evaluate", str(result.path), "--workdir", str(fixture_workdir)])
    assert (
        printed.exit_code == 0
        and f"calibration (temperature {temperature:.3f}): ECE {after['ece']:.4f}" in printed.stdout
    )
    rejection = result.metrics["rejection"]
    assert evaluated["rejection"]["rejected"] == pytest.approx(rejection["test"]["rejected"], abs=1e-3)
    assert f"rejection (max_probability threshold {rejection['threshold']:.4g})" in printed.stdout
    assert evaluated["rejection"]["score"] == rejection["score"] == "max_probability"
    with pytest.raises(ConfigError, match=r"windows must have shape \(batch, 20, 11\)"):
        predictor.predict_proba(np.zeros((2, 19, 11)))
    meta = json.loads((result.path / "bundle.json").read_text())
    for key in (
        "model",
        "features",
        "view",
        "seq_len",
        "scaler",
        "classes",
        "split",
        "data_fingerprint",
        "definition",
        "versions",
    ):
        assert key in meta
    assert meta["split"]["protocol"] == "paper" and meta["versions"]["torch"].startswith("2.")
    too_long = shutil.copytree(result.path, tmp_path / "too-long")
    (too_long / "bundle.json").write_text(json.dumps({**meta, "seq_len": 600}))  # longer than every 5-s chunk
    with pytest.raises(ConfigError, match=r"test role of its paper-protocol split holds no window of 600 rows"):
        evaluate_bundle(too_long, workdir=fixture_workdir)


def test_same_seed_same_numbers(fixture_workdir, tmp_path):
    config = TrainConfig(
        dataset="borealtc",
        model="transformer",
        features="set_2",
        epochs=2,
        extend_epochs=0,
        split=SplitConfig(chunk_seconds=5.0),
        seed=7,
    )
    first = train(config, workdir=fixture_workdir, progress=False, force=True)
    weights = load_file(str(first.path / WEIGHTS_FILE))
    second = train(config, workdir=fixture_workdir, progress=False, force=True)
    again = load_file(str(second.path / WEIGHTS_FILE))
    assert all(torch.equal(weights[k], again[k]) for k in weights)
    assert first.metrics["test"] == second.metrics["test"]


def train_cli(workdir, *extra):
    return [
        sys.executable,
        "-m",
        "surfclass",
        "train",
        "borealtc",
        "--model",
        "cnn",
        "--features",
        "set_6",
        "--chunk-seconds",
        "5",
        "--seq-len",
        "40",
        "--epochs",
        "6",
        "--extend-epochs",
        "0",
        "--seed",
        "3",
        "--threads",
        "1",
        "--workdir",
        str(workdir),
        "--json",
        *extra,
    ]


def test_resume_after_kill_matches_an_uninterrupted_run(fixture_workdir, tmp_path):
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    complete = subprocess.run(train_cli(fixture_workdir), capture_output=True, text=True, env=env, timeout=300)
    assert complete.returncode == 0, complete.stderr
    reference = json.loads(complete.stdout)
    # the same run in a copy of the work directory, killed after its second epoch
    import shutil

    work = tmp_path / "work"
    shutil.copytree(fixture_workdir / "prepared", work / "prepared")
    process = subprocess.Popen(train_cli(work), stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    run_dir = work / "runs" / "borealtc"
    deadline = time.time() + 240
    while time.time() < deadline:
        states = list(run_dir.glob("*/checkpoint.json"))
        if states and json.loads(states[0].read_text())["epoch"] >= 2:
            break
        assert process.poll() is None, process.stderr.read().decode()
        time.sleep(0.02)
    process.send_signal(signal.SIGKILL)
    process.wait()
    epoch_at_kill = json.loads(states[0].read_text())["epoch"]
    assert 2 <= epoch_at_kill < 6
    refused = subprocess.run(train_cli(work), capture_output=True, text=True, env=env, timeout=300)
    assert refused.returncode == 2 and "pass --resume to continue" in refused.stderr
    resumed = subprocess.run(train_cli(work, "--resume"), capture_output=True, text=True, env=env, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    result = json.loads(resumed.stdout)
    assert result["status"] == "resumed"
    assert result["metrics"]["test"] == reference["metrics"]["test"]
    assert result["metrics"]["training"]["epochs"] == 6
    a = load_file(str(run_dir / os.path.basename(result["run"]) / WEIGHTS_FILE))
    b = load_file(str(fixture_workdir / "runs" / "borealtc" / os.path.basename(reference["run"]) / WEIGHTS_FILE))
    assert all(torch.equal(a[k], b[k]) for k in a)


class RecordingModel(torch.nn.Module):
    """A linear classifier that keeps every batch it is given."""

    def __init__(self) -> None:
        super().__init__()
        self.linear = torch.nn.Sequential(torch.nn.Flatten(), torch.nn.Linear(8 * 3, 4))
        self.seen: list[torch.Tensor] = []

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        self.seen.append(x.detach().clone())
        return self.linear(x)


def test_augmentation_changes_training_batches_only_and_repeats_with_the_seed():
    rng = np.random.default_rng(2)
    windows = WindowSet(rng.normal(size=(40, 3)).astype(np.float32), np.arange(40) % 4, np.array([[0, 40]]), seq_len=8)
    x, _ = windows.gather(np.arange(len(windows)))
    cpu, model = torch.device("cpu"), RecordingModel()
    no_step = torch.optim.SGD(model.parameters(), lr=0.0)
    options = {"augment_noise": 0.1, "augment_scale": 0.2}
    run_epoch(model, windows, len(windows), cpu, no_step, 7, **options)
    run_epoch(model, windows, len(windows), cpu, no_step, 7, **options)
    run_epoch(model, windows, len(windows), cpu, **options)  # validation and test: never augmented
    first, again, evaluated = model.seen
    torch.testing.assert_close(first, again, rtol=0, atol=0)  # the same seed draws the same augmentation
    torch.testing.assert_close(evaluated, torch.from_numpy(x), rtol=0, atol=0)
    order = np.random.default_rng(7).permutation(len(windows))  # the shuffled batch, before augmentation
    plain = torch.from_numpy(x[order])
    gain = first.std(dim=1) / plain.std(dim=1)  # per window and channel: the gain (noise blurs it a little)
    assert not torch.equal(first, plain) and 0.1 < float(gain.std()) < 0.35
    assert float((first - plain * gain.unsqueeze(1)).std()) == pytest.approx(0.1, rel=0.3)
    config = TrainConfig(dataset="d", model="cnn", features="f")
    assert replace(config, augment_noise=0.0).run_name() == config.run_name()
    assert replace(config, augment_noise=0.1).run_name() != replace(config, augment_scale=0.1).run_name()
    with pytest.raises(ConfigError, match=r"augment_scale must be >= 0 \(0: off\), got -0.1"):
        replace(config, augment_scale=-0.1)
    with pytest.raises(ConfigError, match="augmentation applies to deep models only; gbm"):
        replace(config, model="gbm", augment_noise=0.1)


def test_weight_averaging_keeps_a_moving_average_of_every_step_and_resumes_exactly():
    from surfclass.training.fit import Fitter

    rng = np.random.default_rng(3)
    data = rng.normal(size=(96, 3)).astype(np.float32)
    windows = WindowSet(data, np.arange(96) % 4 // 1 % 4, np.array([[0, 96]]), seq_len=8)
    config = TrainConfig(dataset="d", model="cnn", features="f", batch_size=16, ema_decay=0.8, lr=0.05)
    cpu = torch.device("cpu")

    def linear() -> torch.nn.Module:
        torch.manual_seed(0)
        return torch.nn.Sequential(torch.nn.Flatten(), torch.nn.Linear(8 * 3, 4))

    fitter = Fitter(linear(), config, cpu)
    state = FitState(max_epochs=3)
    fitter.epoch(windows, windows, state)
    # the slow reference: the same steps by hand, averaging after each (the first copies the weights)
    model = linear()
    optimizer = torch.optim.AdamW(model.parameters(), lr=0.05, weight_decay=config.resolved_weight_decay)
    average = None
    for x, y in windows.batches(16, shuffle=True, seed=config.seed * 100_003 + 1):
        optimizer.zero_grad()
        loss = torch.nn.functional.cross_entropy(model(torch.from_numpy(x)), torch.from_numpy(y), reduction="sum")
        (loss / len(y)).backward()
        optimizer.step()
        weights = {k: v.detach().clone() for k, v in model.state_dict().items()}
        average = weights if average is None else {k: 0.8 * average[k] + 0.2 * weights[k] for k in weights}
    for name, value in average.items():
        torch.testing.assert_close(fitter.evaluated.state_dict()[name], value, rtol=1e-5, atol=1e-6)
        torch.testing.assert_close(state.best_state[name], value, rtol=1e-5, atol=1e-6)  # epoch 1 is the best
        assert not torch.equal(fitter.model.state_dict()[name], value)  # the raw weights are not the average
    # a snapshot continues the average exactly
    tensors, extra = fitter.snapshot(state)
    tensors = {k: v.clone() for k, v in tensors.items()}  # as checkpoint files hold them: nothing shared
    extra = json.loads(json.dumps(extra))
    assert any(k.startswith("ema.") for k in tensors)
    resumed = Fitter(linear(), config, cpu)
    resumed_state = resumed.restore(tensors, extra)
    fitter.epoch(windows, windows, state)
    resumed.epoch(windows, windows, resumed_state)
    for name, value in fitter.evaluated.state_dict().items():
        torch.testing.assert_close(resumed.evaluated.state_dict()[name], value, rtol=0, atol=0)
    assert state.history[-1]["val_loss"] == resumed_state.history[-1]["val_loss"]
    assert replace(config, ema_decay=0.0).run_name() == replace(config, ema_decay=0.0, seed=0).run_name()
    assert replace(config, ema_decay=0.0).run_name() != config.run_name()
    with pytest.raises(ConfigError, match=r"ema_decay must be in \[0, 1\) \(0: off\), got 1.0"):
        replace(config, ema_decay=1.0)
