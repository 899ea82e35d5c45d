"""Robot specs: prepare any robot's logs from YAML, end to end through splits and windows; every error path."""

import copy
import importlib.util
import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from surfclass.datasets import get_dataset
from surfclass.datasets.spec.schema import load_spec
from surfclass.datasets.store import PreparedDataset, dataset_info, prepare
from surfclass.errors import ConfigError, DataError
from surfclass.splits import SplitConfig, get_split, make_split
from surfclass.windows import WindowSet
from tests.datasets.borealtc_fixtures import write_borealtc_fixture
from tests.datasets.spec_fixtures import CONSTANTS, SURFACES, robot_spec, write_robot_logs, write_spec

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def robot(tmp_path_factory: pytest.TempPathFactory) -> tuple[PreparedDataset, Path]:
    """The folder layout prepared once: the prepared dataset and the source folder."""
    root = tmp_path_factory.mktemp("robot")
    source = write_robot_logs(root / "logs")
    spec = write_spec(root / "my_robot.yaml", {**robot_spec(), "source": "logs"})
    prepare(spec=spec, workdir=root / "work", progress=False)
    return PreparedDataset.open("fixture-robot", root / "work"), source


def prepare_spec(tmp_path: Path, spec: dict, source: Path | None = None):
    return prepare(
        spec=write_spec(tmp_path / "my_robot.yaml", spec), source=source, workdir=tmp_path / "w", progress=False
    )


def motors_of_first_run(source: Path) -> pd.DataFrame:
    return pd.read_csv(source / "carpet" / "2024-05-01_0" / "motors.csv")


def test_end_to_end_prepare_split_windows(robot):
    prepared, _ = robot
    assert prepared.classes == list(SURFACES)
    assert prepared.manifest["views"]["motors"]["rate"] == 20.0
    assert prepared.manifest["views"]["imu"]["rate"] == 50.0  # inferred from the median step
    assert [r["name"] for r in prepared.manifest["runs"][:2]] == ["carpet/2024-05-01_0", "carpet/2024-05-02_1"]
    assert len(prepared.manifest["runs"]) == 9 and len(prepared.manifest["inputs"]) == 18
    # the definition comes back from the manifest: the spec dataset is not registered
    definition = prepared.definition
    assert definition.loader == "spec" and definition.constant("track") == 0.4
    assert definition.constants["wheel_radius"].unit == "m" and definition.constants["wheel_radius"].source == "fixture"
    assert definition.loader_options["rates"]["imu"]["from"] == "inferred from carpet/2024-05-01_0/imu.csv"
    view, features = prepared.feature_view("energy_imu")
    split = get_split(prepared, view.name, SplitConfig(chunk_seconds=2.0))
    assert make_split(prepared, view.name, SplitConfig(chunk_seconds=2.0)).chunks.equals(split.chunks)
    data = view.array(features.columns)
    windows = WindowSet(data, view.labels, split.segments("train"), seq_len=25)
    x, y = next(windows.batches(16, shuffle=True, seed=0))
    assert x.shape == (16, 25, 9) and x.dtype == np.float32 and set(y) <= {0, 1, 2}
    info = dataset_info(prepared)
    assert info["views"]["imu"]["runs"] == 9 and set(info["feature_sets"]) == {"energy", "power", "energy_imu"}


def test_a_spec_dataset_trains_and_evaluates_unchanged(robot):
    prepared, _ = robot
    from surfclass.inference.evaluate import evaluate_bundle
    from surfclass.training import TrainConfig, train

    workdir = prepared.path.parent.parent
    config = TrainConfig(
        dataset="fixture-robot",
        model="cnn",
        features="energy_imu",
        epochs=2,
        extend_epochs=0,
        split=SplitConfig(chunk_seconds=2.0),
        seq_len=25,
    )
    result = train(config, workdir=workdir, progress=False)
    assert result.metrics["test"]["windows"] > 0
    assert evaluate_bundle(result.path, workdir=workdir)["accuracy"] == result.metrics["test"]["accuracy"]


def test_derived_features_equal_hand_computation(robot):
    prepared, source = robot
    raw = motors_of_first_run(source)
    c = {name: entry["value"] for name, entry in CONSTANTS.items()}
    shaft = raw[["v_left", "v_right"]].to_numpy() / c["wheel_radius"] * c["gear_ratio"]
    current = raw[["I_left", "I_right"]].to_numpy()
    voltage = current * c["armature_resistance"] * np.sign(shaft) + c["back_emf_constant"] * shaft
    power = np.abs(voltage) * current
    moving = np.abs(voltage).sum(axis=1) > 0
    ke1 = np.where(moving, power.sum(axis=1) / np.where(moving, np.abs(voltage).sum(axis=1), 1), current.mean(axis=1))
    pmech = raw[["tau_left", "tau_right"]].to_numpy() * raw[["w_left", "w_right"]].to_numpy()
    view = prepared.view("motors")
    start, stop = view.run_bounds[0]
    got = view.frame.iloc[start:stop]
    np.testing.assert_allclose(got["time"], (raw["t_ms"] - raw["t_ms"][0]) / 1000 + 0.3, rtol=0, atol=1e-6)
    np.testing.assert_allclose(got["Ke1"], ke1 / c["no_load_current"], rtol=1e-6)
    np.testing.assert_allclose(got[["powerL", "powerR"]], power, rtol=1e-6)
    np.testing.assert_allclose(got[["pmechL", "pmechR"]], pmech, rtol=1e-6)
    np.testing.assert_allclose(got["pmech_mean"], pmech.mean(axis=1), rtol=1e-6)
    np.testing.assert_allclose(got["movedir"], (raw["v_right"] - raw["v_left"]) / c["track"], rtol=1e-6, atol=1e-7)
    assert not moving[:5].any() and np.allclose(got["Ke1"][:5], current[:5].mean(axis=1) / c["no_load_current"])


def test_hold_alignment_is_causal(robot):
    prepared, _ = robot
    imu, motors = prepared.view("imu"), prepared.view("motors")
    for run in imu.run_ids:
        imu_rows = imu.frame[imu.run == run]
        motor_rows = motors.frame[motors.run == run]
        motor_time, imu_time = motor_rows["time"].to_numpy(), imu_rows["time"].to_numpy()
        index = np.searchsorted(motor_time, imu_time, side="right") - 1
        assert (index >= 0).all()  # no IMU row before the first motor sample
        assert imu_time.max() <= motor_time.max() + 1 / 20 + 1e-9
        for column in ["curL", "velR", "Ke1", "pmech_mean"]:
            np.testing.assert_array_equal(imu_rows[column].to_numpy(), motor_rows[column].to_numpy()[index])
    # the IMU starts 0.3 s before the motors: those rows are dropped, time counts from the earliest sample
    assert 0.3 <= imu.frame["time"].iloc[0] < 0.3 + 1 / 50


def test_hold_takes_a_sample_at_its_own_instant(robot):
    """Motor (ms) and IMU (µs) stamps of the same instant stay equal: hold takes that motor sample."""
    prepared, source = robot
    folder = source / "carpet" / "2024-05-01_0"
    motor_ns = pd.read_csv(folder / "motors.csv")["t_ms"].to_numpy() * 10**6
    imu_ns = pd.read_csv(folder / "imu.csv")["stamp_us"].to_numpy() * 10**3
    imu, motors = prepared.view("imu"), prepared.view("motors")
    imu_rows, motor_rows = imu.frame[imu.run == 0], motors.frame[motors.run == 0]
    kept_imu_ns = imu_ns[imu_ns >= motor_ns[0]][: len(imu_rows)]  # IMU rows before the first motor sample are dropped
    ties = np.flatnonzero(np.isin(kept_imu_ns, motor_ns))
    assert len(ties) > 50
    motor_of = np.searchsorted(motor_ns, kept_imu_ns[ties])
    np.testing.assert_array_equal(imu_rows["curL"].to_numpy()[ties], motor_rows["curL"].to_numpy()[motor_of])


def test_uniform_view_interpolates_linearly(tmp_path):
    source = write_robot_logs(tmp_path / "logs", runs=2, seconds=6.0)
    spec = robot_spec(source=source)
    spec["views"]["grid"] = {"clock": "uniform", "rate": 25, "align": {"motors": "linear", "imu": "hold"}}
    spec["feature_sets"]["grid"] = {"view": "grid", "columns": ["curL", "ax", "Ke1"]}
    prepared = PreparedDataset(prepare_spec(tmp_path, spec).path)
    grid, motors = prepared.view("grid"), prepared.view("motors")
    assert grid.rate == 25.0
    rows = grid.frame[grid.run == 0]
    np.testing.assert_allclose(np.diff(rows["time"]), 1 / 25, atol=1e-9)
    assert rows["time"].iloc[0] == pytest.approx(0.3)  # the grid starts where both streams have data
    raw = motors.frame[motors.run == 0]
    expected = np.interp(rows["time"], raw["time"], raw["curL"])
    np.testing.assert_allclose(rows["curL"], expected, rtol=1e-6)
    assert rows["time"].iloc[-1] <= raw["time"].iloc[-1] + 1e-9  # interpolation does not extrapolate


def test_a_spec_of_the_borealtc_layout_prepares_exactly_like_the_builtin_loader(tmp_path):
    source = write_borealtc_fixture(tmp_path / "src", runs_per_class=2, seconds=12)
    (source / "ICE" / "imu_01.csv").unlink()
    borealtc = get_dataset("borealtc")
    spec = {
        "name": "borealtc-by-spec",
        "exclude": ["MIXED"],
        "streams": {
            "pro": {"file": "*/pro_*.csv", "rate": 6.5, "columns": ["curL", "curR", "velL", "velR"]},
            "imu": {"file": "*/imu_*.csv", "optional": True, "columns": ["wx", "wy", "wz", "ax", "ay", "az"]},
        },
        "label": {"from": "folder"},
        "views": {"pro": {"clock": "pro"}, "imu": {"clock": "imu", "align": {"pro": "hold"}}},
        "constants": {k: vars(c) for k, c in borealtc.constants.items()},
        "derived": [
            {"name": "Ke1", "kind": "ke1", "currents": ["curL", "curR"], "speeds": ["velL", "velR"]},
            {
                "name": "movedir",
                "kind": "yaw_rate",
                "left": "velL",
                "right": "velR",
                "constants": {"track": "effective_track"},
            },
            {
                "name": ["powerL", "powerR"],
                "kind": "electrical_power",
                "currents": ["curL", "curR"],
                "speeds": ["velL", "velR"],
            },
        ],
        "feature_sets": {
            name: {"view": f.view, "columns": list(f.columns)} for name, f in borealtc.feature_sets.items()
        },
    }
    ours = prepare_spec(tmp_path, spec, source=source)
    builtin = prepare("borealtc", source=source, workdir=tmp_path / "builtin", progress=False)
    assert ours.manifest["missing_files"] == builtin.manifest["missing_files"]
    assert [r["name"] for r in ours.manifest["runs"]] == [r["name"] for r in builtin.manifest["runs"]]
    for view in ("pro", "imu"):
        a = pd.read_parquet(ours.path / f"view-{view}.parquet")
        b = pd.read_parquet(builtin.path / f"view-{view}.parquet")
        pd.testing.assert_frame_equal(a, b)


def test_mapping_file_label(tmp_path):
    source = write_robot_logs(tmp_path / "logs", layout="mapping", runs=2, seconds=6.0)
    result = prepare_spec(tmp_path, robot_spec("mapping", source))
    labels = {r["name"]: r["label"] for r in result.manifest["runs"]}
    assert labels["run_00"] == "carpet" and labels["run_05"] == "wood" and len(labels) == 6
    assert "labels.csv" in result.manifest["inputs"]
    mapping = pd.read_csv(source / "labels.csv")
    mapping.iloc[:5].to_csv(source / "labels.csv", index=False)
    with pytest.raises(DataError, match=r"labels\.csv, column 'run': run 'run_05' is not listed"):
        prepare_spec(tmp_path, robot_spec("mapping", source))
    pd.concat([mapping, pd.DataFrame({"run": ["run_99"], "label": ["tile"]})]).to_csv(
        source / "labels.csv", index=False
    )
    with pytest.raises(DataError, match=r"lists run\(s\) that do not exist: run_99; runs are named by the \* values"):
        prepare_spec(tmp_path, robot_spec("mapping", source))


def test_column_label_and_a_label_that_changes_within_a_run(tmp_path):
    source = write_robot_logs(tmp_path / "logs", layout="column", runs=2, seconds=6.0)
    result = prepare_spec(tmp_path, robot_spec("column", source))
    assert result.manifest["classes"] == list(SURFACES)
    assert {r["name"]: r["label"] for r in result.manifest["runs"]}["run_03"] == "tile"
    motors = source / "run_03" / "motors.csv"
    frame = pd.read_csv(motors)
    frame.loc[40, "surface"] = "wood"
    frame.to_csv(motors, index=False)
    with pytest.raises(
        DataError,
        match=r"run_03/motors\.csv, run 'run_03', column 'surface', row 40: label column must hold one value per run; "
        r"row 0 has 'tile', row 40 has 'wood'",
    ):
        prepare_spec(tmp_path, robot_spec("column", source))


def test_declared_classes_and_exclude(tmp_path):
    source = write_robot_logs(tmp_path / "logs", runs=2, seconds=6.0)
    spec = {**robot_spec(source=source), "classes": ["carpet", "wood"], "exclude": ["tile"]}
    assert prepare_spec(tmp_path, spec).manifest["classes"] == ["carpet", "wood"]
    spec = {**robot_spec(source=source), "classes": ["carpet", "wood"]}
    with pytest.raises(
        DataError, match=r"run 'tile/2024-05-01_0': label 'tile' is not one of the classes carpet, wood"
    ):
        prepare_spec(tmp_path, spec)
    spec = {**robot_spec(source=source), "classes": ["carpet", "gravel", "tile", "wood"]}
    with pytest.raises(DataError, match=r"no runs for class 'gravel'"):
        prepare_spec(tmp_path, spec)


def test_optional_stream_leaves_the_run_out_of_its_views_only(tmp_path):
    source = write_robot_logs(tmp_path / "logs", runs=2, seconds=6.0)
    (source / "wood" / "2024-05-02_1" / "imu.csv").unlink()
    with pytest.raises(DataError, match=r"imu\.csv, run 'wood/2024-05-02_1': file is missing \(streams\.imu\.file"):
        prepare_spec(tmp_path, robot_spec(source=source))
    spec = robot_spec(source=source)
    spec["streams"]["imu"]["optional"] = True
    result = prepare_spec(tmp_path, spec)
    assert result.manifest["missing_files"] == [
        {"run": "wood/2024-05-02_1", "file": "wood/2024-05-02_1/imu.csv", "views": ["imu"]}
    ]
    assert result.manifest["views"]["motors"]["runs"] == 6 and result.manifest["views"]["imu"]["runs"] == 5


def test_rerun_is_a_no_op_and_a_changed_spec_rebuilds(tmp_path):
    source = write_robot_logs(tmp_path / "logs", runs=2, seconds=6.0)
    spec = robot_spec(source=source)
    first = prepare_spec(tmp_path, spec)
    assert prepare_spec(tmp_path, spec).status == "up-to-date"
    spec["constants"]["track"] = {"value": 0.5, "unit": "m", "source": "remeasured"}
    changed = prepare_spec(tmp_path, spec)
    assert changed.status == "prepared" and changed.manifest["fingerprint"] != first.manifest["fingerprint"]
    assert changed.manifest["definition"]["constants"]["track"]["value"] == 0.5


def test_a_new_feature_set_keeps_the_fingerprint_splits_and_bundles(tmp_path):
    from surfclass.inference.evaluate import evaluate_bundle
    from surfclass.training import TrainConfig, train

    source = write_robot_logs(tmp_path / "logs")
    spec = robot_spec(source=source)
    first = prepare_spec(tmp_path, spec)
    work = tmp_path / "w"
    prepared = PreparedDataset.open("fixture-robot", work)
    split = get_split(prepared, "motors", SplitConfig(chunk_seconds=2.0))
    config = TrainConfig(
        dataset="fixture-robot", model="cnn", features="energy", epochs=1, extend_epochs=0, seq_len=10,
        split=SplitConfig(chunk_seconds=2.0),
    )  # fmt: skip
    run = train(config, workdir=work, progress=False).path
    spec["feature_sets"]["speeds"] = {"view": "motors", "columns": ["velL", "velR"]}
    spec["title"] = "renamed"
    updated = prepare_spec(tmp_path, spec)
    assert updated.status == "updated" and updated.manifest["fingerprint"] == first.manifest["fingerprint"]
    assert updated.manifest["views"] == first.manifest["views"] and updated.manifest["title"] == "renamed"
    again = PreparedDataset.open("fixture-robot", work)
    assert again.definition.feature_set("speeds").columns == ("velL", "velR")
    assert get_split(again, "motors", SplitConfig(chunk_seconds=2.0)).key == split.key
    assert evaluate_bundle(run, workdir=work)["windows"] > 0  # the bundle's data is still this data
    assert prepare_spec(tmp_path, spec).status == "up-to-date"
    # a default window gives meaning to the runs and studies that take it: changing it is other data
    spec["views"]["motors"]["window_seconds"] = 2.5
    rebuilt = prepare_spec(tmp_path, spec)
    assert rebuilt.status == "prepared" and rebuilt.manifest["fingerprint"] != first.manifest["fingerprint"]
    definition = PreparedDataset.open("fixture-robot", work).definition
    assert definition.default_seq_len("motors", "cnn") == 50  # 2.5 s at 20 Hz
    assert definition.default_seq_len("imu", "cnn") == 50  # 1 s at 50 Hz, the default


def test_data_prepared_under_an_older_fingerprint_keeps_it_while_its_data_is_the_same(tmp_path):
    source = write_robot_logs(tmp_path / "logs", runs=2, seconds=6.0)
    spec = robot_spec(source=source)
    result = prepare_spec(tmp_path, spec)
    manifest_path = result.path / "manifest.json"
    legacy = {**result.manifest, "fingerprint": "f" * 64}  # as an earlier formula computed it
    manifest_path.write_text(json.dumps(legacy))
    assert prepare_spec(tmp_path, spec).status == "up-to-date"
    spec["feature_sets"]["speeds"] = {"view": "motors", "columns": ["velL", "velR"]}
    assert prepare_spec(tmp_path, spec).manifest["fingerprint"] == "f" * 64
    motors = motors_of_first_run(source)
    motors.loc[3, "I_left"] += 1.0
    motors.to_csv(source / "carpet" / "2024-05-01_0" / "motors.csv", index=False)
    changed = prepare_spec(tmp_path, spec)
    assert changed.status == "prepared" and changed.manifest["fingerprint"] != "f" * 64


def test_a_feature_set_naming_a_missing_column_is_refused_with_the_columns_the_view_has(tmp_path):
    from surfclass.datasets.store import check_feature_sets

    source = write_robot_logs(tmp_path / "logs", runs=2, seconds=6.0)
    prepared = prepare_spec(tmp_path, robot_spec(source=source))
    definition = PreparedDataset(prepared.path).definition
    broken = {name: {**view, "channels": view["channels"][1:]} for name, view in prepared.manifest["views"].items()}
    with pytest.raises(
        ConfigError, match=r"manifest: feature set 'energy' names column\(s\) 'curL' that view 'motors'"
    ):
        check_feature_sets(definition, broken, Path("manifest"))


def test_window_seconds_must_be_positive(tmp_path):
    spec = robot_spec(source=tmp_path)
    spec["views"]["motors"]["window_seconds"] = 0
    with pytest.raises(ConfigError, match=r"views\.motors\.window_seconds: expected a positive number; got 0"):
        load_spec(write_spec(tmp_path / "my_robot.yaml", spec))


def test_rate_mismatch_and_bad_cells_name_file_run_and_column(tmp_path):
    source = write_robot_logs(tmp_path / "logs", runs=2, seconds=6.0)
    spec = robot_spec(source=source)
    spec["streams"]["imu"]["rate"] = 100
    with pytest.raises(
        DataError,
        match=re.escape(
            f"file {source}/carpet/2024-05-01_0/imu.csv, run 'carpet/2024-05-01_0', column 'stamp_us': "
            "median time step 0.02 s (50 Hz) does not match the stream rate 100 Hz declared at streams.imu.rate "
            "(tolerance 5%)"
        ),
    ):
        prepare_spec(tmp_path, spec)
    motors = source / "tile" / "2024-05-02_1" / "motors.csv"
    frame = pd.read_csv(motors)
    frame.loc[7, "I_right"] = np.nan
    frame.to_csv(motors, index=False)
    with pytest.raises(DataError, match=r"motors\.csv, run 'tile/2024-05-02_1', column 'I_right', row 7: contains NaN"):
        prepare_spec(tmp_path, robot_spec(source=source))
    frame.drop(columns=["I_right"]).to_csv(motors, index=False)
    with pytest.raises(DataError, match=r"run 'tile/2024-05-02_1', column 'I_right': missing column"):
        prepare_spec(tmp_path, robot_spec(source=source))


def test_layout_errors(tmp_path):
    source = write_robot_logs(tmp_path / "logs", runs=2, seconds=6.0)
    spec = robot_spec(source=source)
    spec["streams"]["motors"]["file"] = "*/*/motor.csv"
    with pytest.raises(DataError, match=r"no file matches streams\.motors\.file '\*/\*/motor\.csv'"):
        prepare_spec(tmp_path, spec)
    (source / "tile" / "2024-05-09_9").mkdir()
    (source / "tile" / "2024-05-01_0" / "imu.csv").rename(source / "tile" / "2024-05-09_9" / "imu.csv")
    (source / "tile" / "2024-05-01_0" / "motors.csv").unlink()
    with pytest.raises(DataError, match=r"2024-05-09_9/imu\.csv: has no matching motors file tile/2024-05-09_9/motors"):
        prepare_spec(tmp_path, robot_spec(source=source))


# Each case: an edit of the valid spec, and the exact error after "my_robot.yaml: ".
SPEC_ERRORS = [
    (
        lambda s: s["streams"]["motors"].update(time_unit="sec"),
        "streams.motors.time_unit: expected one of s, ms, us, ns; got 'sec'",
    ),
    (
        lambda s: s["streams"]["motors"].update(time_units="ms"),
        "streams.motors: unknown key 'time_units' (did you mean 'time_unit'?); expected one of file, columns, time, "
        "time_unit, rate, rate_tolerance, sep, optional",
    ),
    (
        lambda s: s.update(clases=["a"]),
        "unknown key 'clases' (did you mean 'classes'?); expected one of name, label, streams, views, feature_sets, "
        "title, licence, home, source, classes, exclude, constants, derived",
    ),
    (
        lambda s: s["streams"]["motors"].update(rate="fast"),
        "streams.motors.rate: expected a positive number; got 'fast'",
    ),
    (lambda s: s["streams"]["motors"].update(rate=True), "streams.motors.rate: expected a positive number; got True"),
    (
        lambda s: s["streams"]["imu"].update(columns="ax"),
        "streams.imu.columns: expected a mapping (key: value); got 'ax'",
    ),
    (
        lambda s: s["views"]["imu"]["align"].update(gps="hold"),
        "views.imu.align: unknown stream 'gps'; streams: motors, imu",
    ),
    (
        lambda s: s["views"]["imu"].update(clock="imu2"),
        "views.imu.clock: expected uniform or one of the streams motors, imu; got 'imu2'",
    ),
    (
        lambda s: s["views"]["imu"]["align"].update(motors="cubic"),
        "views.imu.align.motors: expected one of hold, spline, linear; got 'cubic'",
    ),
    (lambda s: s["views"].update(grid={"clock": "uniform"}), "views.grid: a uniform clock needs a rate (Hz)"),
    (
        lambda s: s["views"]["motors"].update(rate=20),
        "views.motors.rate: only for clock: uniform (this view runs at the rate of stream 'motors')",
    ),
    (
        lambda s: s["feature_sets"]["energy"]["columns"].append("Ke2"),
        "feature_sets.energy.columns: view 'motors' has no column 'Ke2'; it has curL, curR, velL, velR, tauL, tauR, "
        "wL, wR, Ke1, powerL, powerR, pmechL, pmechR, pmech_mean, movedir",
    ),
    (
        lambda s: s["feature_sets"]["energy"].update(view="grid"),
        "feature_sets.energy.view: expected one of the views motors, imu; got 'grid'",
    ),
    (
        lambda s: s["derived"][0].update(currents=["curL", "curX"]),
        "derived[0].currents: unknown column 'curX'; streams and earlier entries give",
    ),
    (
        lambda s: s["derived"][0].update(speeds=["velL"]),
        "derived[0]: currents and speeds must list as many columns ({'currents': 2, 'speeds': 1})",
    ),
    (
        lambda s: s["derived"][0].update(voltages=["velL", "velR"]),
        "derived[0]: give exactly one of speeds or voltages",
    ),
    (lambda s: s["derived"][0].update(kind="ke2"), "derived[0].kind: expected one of ke1, motor_voltage, "),
    (lambda s: s["derived"][0].pop("kind"), "derived[0]: missing key 'kind' (ke1, motor_voltage, "),
    (
        lambda s: (
            s["derived"].append({"name": "mix", "kind": "side_mean", "columns": ["ax", "curL"]})
            or s["views"]["imu"].pop("align")
        ),
        "derived[5]: no view has all of its input columns (ax, curL)",
    ),
    (
        lambda s: s["derived"][1].update(name="power"),
        "derived[1].name: expected 2 name(s), one per output; got 'power'",
    ),
    (lambda s: s["derived"][4].update(name="curL"), "derived[4].name: column 'curL' exists already"),
    (
        lambda s: s["constants"].pop("no_load_current"),
        "derived[0]: needs constant 'no_load_current': add it under constants (value, unit, source)",
    ),
    (
        lambda s: s["derived"][4].update(constants={"track": "wheelbase"}),
        "derived[4].constants.track: expected one of the constants wheel_radius, gear_ratio, armature_resistance, "
        "back_emf_constant, no_load_current, track; got 'wheelbase'",
    ),
    (
        lambda s: s["constants"]["track"].pop("source"),
        "constants.track: missing key 'source'",
    ),
    (
        lambda s: s["constants"]["track"].update(value=-1),
        "constants.track.value: expected a positive number; got -1",
    ),
    (
        lambda s: s.update(classes=["wood", "carpet"]),
        "classes: must be in alphabetical order (label codes follow it): write ['carpet', 'wood']",
    ),
    (lambda s: s.update(name="borealtc"), "name: 'borealtc' is a registered dataset; choose another name"),
    (lambda s: s.update(name="my robot"), "name: expected a name of letters, digits"),
    (
        lambda s: s["streams"]["imu"].update(file="*/imu.csv"),
        "streams.imu.file: expected as many * as streams.motors.file (2)",
    ),
    (lambda s: s["streams"]["imu"].update(file="imu.csv"), "streams.imu.file: expected a pattern with * where runs"),
    (
        lambda s: s["streams"].update(gps={"file": "*/*/gps.csv", "columns": ["lat"]}),
        "streams.gps: not used by any view (nor by the label)",
    ),
    (lambda s: s["label"].update(level="0"), "label.level: expected an integer; got '0'"),
    (lambda s: s["label"].update(column="x"), "label: unknown key 'column'; expected one of from, level"),
    (lambda s: s["streams"]["motors"]["columns"].update(time="t"), "streams.motors.columns.time: run, label, time"),
    (
        lambda s: s["views"]["imu"]["align"].update(motors="hold") or s["streams"]["imu"]["columns"].update(curL="x"),
        "views.imu: column 'curL' comes from both stream 'imu' and 'motors'",
    ),
    (
        lambda s: s["streams"]["motors"].update(optional=True),
        "streams.motors.optional: the first stream defines the runs and cannot be optional",
    ),
]


@pytest.mark.parametrize(("edit", "message"), SPEC_ERRORS, ids=[m.split(":")[0] for _, m in SPEC_ERRORS])
def test_spec_errors_name_the_key_and_what_was_expected(tmp_path, edit, message):
    spec = copy.deepcopy(robot_spec())
    edit(spec)
    path = write_spec(tmp_path / "my_robot.yaml", spec)
    with pytest.raises(ConfigError) as error:
        load_spec(path)
    assert str(error.value).startswith(f"{path}: {message}"), str(error.value)


def test_yaml_level_errors(tmp_path):
    path = tmp_path / "my_robot.yaml"
    path.write_text("name: a\nname: b\n")
    with pytest.raises(ConfigError, match=r"my_robot\.yaml: not valid YAML .*key 'name' appears twice"):
        load_spec(path)
    path.write_text("- a\n")
    with pytest.raises(ConfigError, match=r"my_robot\.yaml: expected a mapping \(key: value\); got \['a'\]"):
        load_spec(path)
    with pytest.raises(ConfigError, match=r"cannot read spec file .*absent\.yaml"):
        load_spec(tmp_path / "absent.yaml")


def test_prepare_arguments(tmp_path, monkeypatch):
    monkeypatch.delenv("SURFCLASS_DATA", raising=False)
    spec = write_spec(tmp_path / "my_robot.yaml", robot_spec())
    with pytest.raises(ConfigError, match="either a registered dataset name or a spec file"):
        prepare("borealtc", spec=spec)
    with pytest.raises(ConfigError, match="options imu_alignment do not apply to a spec dataset"):
        prepare(spec=spec, options={"imu_alignment": "spline"})
    with pytest.raises(ConfigError, match="no source folder given for dataset folder 'fixture-robot'"):
        prepare(spec=spec, workdir=tmp_path / "w", progress=False)
    with pytest.raises(
        ConfigError, match=r"unknown dataset 'fixture-robot'; .* known once prepared \(prepare --spec\)"
    ):
        PreparedDataset.open("fixture-robot", tmp_path / "w")


def test_the_example_spec_and_log_generator(tmp_path):
    generator = importlib.util.spec_from_file_location("make_example_logs", REPO / "examples" / "make_example_logs.py")
    module = importlib.util.module_from_spec(generator)
    generator.loader.exec_module(module)
    source = module.write_logs(tmp_path / "logs", runs=2, seconds=8.0)
    result = prepare(spec=REPO / "examples" / "my_robot.yaml", source=source, workdir=tmp_path / "w", progress=False)
    prepared = PreparedDataset(result.path)
    assert prepared.classes == ["carpet", "tile", "wood"]
    assert {v: r["rate"] for v, r in result.manifest["views"].items()} == {"motors": 20.0, "imu": 50.0}
    view, features = prepared.feature_view("energy_imu")
    assert np.isfinite(view.array(features.columns)).all()


@pytest.mark.parametrize("feature_set", ["energy", "energy_imu"])
def test_a_spec_bundle_computes_the_prepared_features_from_the_robots_own_logs(robot, feature_set):
    from tests.inference.conftest import untrained_predictor

    prepared, source = robot
    predictor = untrained_predictor(prepared, feature_set, seq_len=10)
    folder = source / SURFACES[0] / "2024-05-01_0"
    logs = {name: pd.read_csv(folder / f"{name}.csv") for name in ("motors", "imu")}  # t_ms, I_left, … stamp_us, …
    streams = {s.name: logs[s.name] for s in predictor.inputs.sources}
    frame = predictor.features(**streams) if len(streams) > 1 else predictor.features(streams["motors"])
    view = prepared.view(prepared.feature_view(feature_set)[0].name)
    start, stop = view.run_bounds[0]
    expected = view.array(predictor.feature_names)[start:stop]
    np.testing.assert_allclose(frame.values, expected, rtol=1e-5, atol=1e-6)
    clock = predictor.inputs.clock
    stream = predictor.stream()
    events = sorted(
        (row[s.time_column] / s.ticks_per_second, s is clock, s.name, row)
        for s in predictor.inputs.sources
        for row in logs[s.name].to_dict("records")
    )
    pushed = [stream.push(t, row, stream=name) for t, _, name, row in events]  # the robot's own column names
    got = np.stack([p.probabilities for p in pushed if p is not None])
    batch = predictor.predict_proba(**streams) if len(streams) > 1 else predictor.predict_proba(streams["motors"])
    # the stream goes on holding the last motor sample where prepare (and batch) end the run one motor period on
    np.testing.assert_allclose(got[: len(batch)], batch, atol=1e-5)


def test_a_spec_bundle_names_the_robots_columns_when_one_is_missing(robot):
    from tests.inference.conftest import untrained_predictor

    prepared, source = robot
    predictor = untrained_predictor(prepared, "energy", seq_len=10)
    motors = pd.read_csv(source / SURFACES[0] / "2024-05-01_0" / "motors.csv").drop(columns="I_right")
    with pytest.raises(
        ConfigError, match=r"lacks column\(s\) 'curR'; the bundle reads the raw channels .*curR \(I_right in the logs\)"
    ):
        predictor.predict(motors)


def test_an_exclude_that_matches_no_label_is_an_error_listing_the_labels(tmp_path):
    source = write_robot_logs(tmp_path / "logs", runs=1, seconds=4)
    with pytest.raises(DataError, match=r"exclude lists 'Tile', which no run has; the labels found are carpet, tile"):
        prepare_spec(tmp_path, {**robot_spec(source=source), "exclude": ["Tile"]})


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ({"grid": 2.0}, "window_seconds names unknown view 'grid'; views: pro, imu"),
        ({"imu": 0}, "window_seconds.imu must be a positive number of seconds, got 0"),
        ({"imu": "2 s"}, "window_seconds.imu must be a positive number of seconds, got '2 s'"),
        (3, "window_seconds must map views to seconds, got 3"),
    ],
)
def test_a_definitions_window_seconds_is_checked(value, message):
    from surfclass.datasets.definition import parse_definition
    from surfclass.datasets.store import definition_record

    record = {**definition_record(get_dataset("borealtc")), "window_seconds": value}
    with pytest.raises(ConfigError, match=re.escape(f"manifest.json: {message}")):
        parse_definition(record, "manifest.json")
    assert parse_definition({**record, "window_seconds": {"imu": 2}}, "x").default_seq_len("imu", "cnn") != 200
