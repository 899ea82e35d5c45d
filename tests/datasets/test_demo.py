"""The demo dataset: simulated when no source is given, its views and features, the loader's checks, a CNN learns it."""

import numpy as np
import pandas as pd
import pytest

from surfclass.datasets import get_dataset
from surfclass.datasets.simulator import ROBOT, SURFACES, write_demo_logs
from surfclass.datasets.sources.borealtc import derive_energy_features
from surfclass.datasets.store import PreparedDataset, dataset_info, prepare
from surfclass.errors import DataError
from surfclass.paths import DATA_ENV
from surfclass.splits import SplitConfig, get_split
from surfclass.training import TrainConfig, train
from surfclass.windows import WindowSet


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    """A work directory where `prepare("demo")` ran without a source."""
    path = tmp_path_factory.mktemp("demo")
    with pytest.MonkeyPatch.context() as patch:
        patch.delenv(DATA_ENV, raising=False)
        assert prepare("demo", workdir=path, progress=False).status == "prepared"
    return path


@pytest.fixture(scope="module")
def demo(workdir) -> PreparedDataset:
    return PreparedDataset.open("demo", workdir)


def test_prepare_without_source_simulates_the_logs_into_the_workdir(workdir, demo, monkeypatch):
    source = workdir / "sources" / "demo"
    assert demo.manifest["source"] == str(source)
    assert sorted(p.name for p in source.iterdir()) == sorted(SURFACES)
    assert (source / "snow" / "imu_05.csv").is_file()
    monkeypatch.delenv(DATA_ENV, raising=False)
    again = prepare("demo", workdir=workdir, progress=False)
    assert again.status == "up-to-date"  # simulated again, byte for byte


def test_runs_classes_and_views(demo):
    info = dataset_info(demo)
    assert info["classes"] == ["asphalt", "carpet", "grass", "gravel", "snow"]
    assert info["runs"] == 30
    assert info["views"]["motors"]["rate"] == 20.0 and info["views"]["imu"]["rate"] == 100.0
    for view, rows in (("motors", 901), ("imu", 4501)):
        assert info["views"][view]["runs"] == 30
        assert info["views"][view]["rows"] == 30 * rows
        assert {c["runs"] for c in info["views"][view]["classes"].values()} == {6}
    assert info["missing_files"] == []
    assert demo.manifest["options"] == {"imu_alignment": "hold"}


def test_feature_sets_and_default_window_lengths(demo):
    definition = demo.definition
    for spec in definition.feature_sets.values():
        data = demo.view(spec.view).array(spec.columns)
        assert np.isfinite(data).all() and data.shape[1] == len(spec.columns)
    assert definition.feature_set("energy").columns == ("curL", "curR", "velL", "velR", "Ke1")
    assert definition.feature_set("energy_imu").view == "imu"
    for model in ("cnn", "rnn", "transformer", "mamba"):
        assert definition.default_seq_len("motors", model) == 20
        assert definition.default_seq_len("imu", model) == 100


def test_energy_set_has_ten_to_twenty_thousand_training_windows(demo):
    view, spec = demo.feature_view("energy")
    split = get_split(demo, view.name, SplitConfig())
    windows = WindowSet(view.array(spec.columns), view.labels, split.segments("train"), seq_len=20)
    assert 10_000 <= len(windows) <= 20_000


def test_constants_are_the_simulated_robot():
    constants = get_dataset("demo").constants
    assert constants["wheel_radius"].value == ROBOT.wheel_radius
    assert constants["gear_ratio"].value == ROBOT.gear_ratio
    assert constants["armature_resistance"].value == ROBOT.armature_resistance
    assert constants["back_emf_constant"].value == ROBOT.torque_constant
    assert constants["no_load_current"].value == ROBOT.no_load_current
    assert constants["effective_track"].value == pytest.approx(ROBOT.effective_track)
    assert all(c.source.startswith("surfclass demo simulator") for c in constants.values())


def test_motor_view_derives_the_energy_features(workdir, demo):
    raw = pd.read_csv(workdir / "sources" / "demo" / "grass" / "motors_02.csv")
    view = demo.view("motors")
    run = next(r["id"] for r in demo.manifest["runs"] if r["name"] == "grass/02")
    rows = view.frame[view.run == run]
    expected = derive_energy_features(raw, demo.definition)
    for column in ("Ke1", "movedir", "powerL", "powerR"):
        np.testing.assert_allclose(rows[column], expected[column], rtol=1e-5, atol=1e-5)


def test_imu_view_holds_the_last_motor_sample_causally(demo):
    imu, motors = demo.view("imu"), demo.view("motors")
    for run in imu.run_ids[::7]:
        imu_rows = imu.frame[imu.run == run]
        motor_rows = motors.frame[motors.run == run]
        index = np.searchsorted(motor_rows["time"].to_numpy(), imu_rows["time"].to_numpy(), side="right") - 1
        for column in ("curL", "velR", "Ke1"):
            np.testing.assert_array_equal(imu_rows[column].to_numpy(), motor_rows[column].to_numpy()[index])


def test_a_given_or_configured_source_is_read_not_simulated(tmp_path, monkeypatch):
    source = tmp_path / "data" / "demo"
    write_demo_logs(source, seed=3, runs_per_surface=2, seconds=25.0)
    monkeypatch.delenv(DATA_ENV, raising=False)
    given = prepare("demo", source=source, workdir=tmp_path / "a", progress=False)
    monkeypatch.setenv(DATA_ENV, str(tmp_path / "data"))
    configured = prepare("demo", workdir=tmp_path / "b", progress=False)
    assert len(given.manifest["runs"]) == len(configured.manifest["runs"]) == 10
    assert given.manifest["inputs"] == configured.manifest["inputs"]
    assert not (tmp_path / "a" / "sources").exists() and not (tmp_path / "b" / "sources").exists()


def test_loader_refuses_unknown_surfaces_and_unpaired_files(tmp_path):
    source = tmp_path / "demo"
    write_demo_logs(source, runs_per_surface=2, seconds=12.0)
    (source / "gravel" / "imu_01.csv").unlink()
    with pytest.raises(DataError, match=r"motors_01\.csv has no matching imu_01\.csv"):
        prepare("demo", source=source, workdir=tmp_path / "work", progress=False)
    (source / "gravel" / "motors_01.csv").unlink()
    (source / "sand").mkdir()
    with pytest.raises(DataError, match="unknown surface folder 'sand'"):
        prepare("demo", source=source, workdir=tmp_path / "work", progress=False)


def test_a_briefly_trained_cnn_tells_the_surfaces_apart(workdir):
    config = TrainConfig(dataset="demo", model="cnn", features="energy", epochs=6, extend_epochs=0, lr=3e-3, threads=1)
    result = train(config, workdir=workdir, progress=False)
    assert result.metrics["test"]["accuracy"] >= 0.7, result.metrics["test"]["accuracy"]
