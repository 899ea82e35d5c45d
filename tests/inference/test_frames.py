"""Raw-channel frames: the bundle derives its features as prepare does, for every supported loader."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import surfclass
from surfclass.datasets import get_loader
from surfclass.datasets.store import PreparedDataset, prepare
from surfclass.errors import ConfigError
from tests.datasets.bk_fixtures import write_bk_fixture
from tests.datasets.kedzierski_bag_fixtures import write_export
from tests.datasets.spec_fixtures import BASE_SPEC, write_robot_logs, write_spec
from tests.inference.conftest import REAL_RUN, run_rows, untrained_predictor

IMU = ["wx", "wy", "wz", "ax", "ay", "az"]
MOTORS = ["curL", "curR", "velL", "velR"]


def view_windows(values: np.ndarray, seq_len: int, hop: int = 1) -> np.ndarray:
    return np.lib.stride_tricks.sliding_window_view(values, seq_len, axis=0)[::hop].transpose(0, 2, 1)


def test_imu_bundle_on_a_real_run_equals_the_prepared_view(imu_bundle, borealtc, real_run):
    predictor = surfclass.load(imu_bundle)
    assert [s.name for s in predictor.inputs.sources] == ["imu", "motors"]
    assert predictor.inputs.sources[1].columns == tuple(MOTORS)  # Ke1 is derived, not read
    start, stop = run_rows(borealtc, "imu", REAL_RUN)
    expected = borealtc.view("imu").array(predictor.feature_names)[start:stop]
    frame = predictor.features(imu=real_run["imu"], motors=real_run["motors"])
    np.testing.assert_array_equal(frame.values, expected)  # bit-identical: same functions, same hold
    np.testing.assert_array_equal(frame.time, borealtc.view("imu").frame["time"].to_numpy()[start:stop])
    windows = view_windows(expected, predictor.seq_len, hop=9)
    proba = predictor.predict_proba(imu=real_run["imu"], motors=real_run["motors"], hop=9)
    np.testing.assert_array_equal(proba, predictor.predict_windows_proba(windows))
    labels = predictor.predict({"imu": real_run["imu"], "motors": real_run["motors"]}, hop=9)
    np.testing.assert_array_equal(labels, predictor.predict_windows(windows))
    table = predictor.predict_table(imu=real_run["imu"], motors=real_run["motors"], hop=9)
    assert list(table.columns) == ["row", "time", "label", "score", *(f"p_{c}" for c in predictor.classes)]
    assert table["row"].iloc[0] == predictor.seq_len - 1 and np.diff(table["row"]).tolist() == [9] * (len(table) - 1)


def test_pro_bundle_on_a_real_run_and_the_input_forms(pro_bundle, borealtc, real_run):
    predictor = surfclass.load(pro_bundle)
    assert predictor.feature_names == ["movedir", "Ke1"] and predictor.inputs.clock.columns == tuple(MOTORS)
    start, stop = run_rows(borealtc, "pro", REAL_RUN)
    expected = borealtc.view("pro").array(predictor.feature_names)[start:stop]
    motors = real_run["motors"]
    np.testing.assert_array_equal(predictor.features(motors).values, expected)
    reference = predictor.predict_proba(motors)
    np.testing.assert_array_equal(reference, predictor.predict_windows_proba(view_windows(expected, 8)))
    no_time = motors[["velR", "curL", "velL", "curR"]]  # any order; time is optional with one stream
    np.testing.assert_array_equal(predictor.predict_proba(no_time), reference)
    assert "time" not in predictor.predict_table(no_time).columns
    structured = motors.to_records(index=False)
    np.testing.assert_array_equal(predictor.predict_proba(structured), reference)
    np.testing.assert_array_equal(predictor.predict_proba(motors.to_numpy(), columns=list(motors.columns)), reference)
    np.testing.assert_array_equal(
        predictor.predict_proba(motors.astype(np.float32)),
        predictor.predict_proba(motors.astype(np.float32).astype(np.float64)),
    )
    assert len(predictor.predict_proba(motors.iloc[:7])) == 0  # shorter than a window: no windows


def test_column_dtype_and_value_errors(imu_bundle, pro_bundle, real_run):
    imu_predictor, pro_predictor = surfclass.load(imu_bundle), surfclass.load(pro_bundle)
    imu, motors = real_run["imu"], real_run["motors"]
    with pytest.raises(ConfigError, match=r"motors input lacks column\(s\) 'curL' \(found 'CurL': names are case"):
        imu_predictor.features(imu=imu, motors=motors.rename(columns={"curL": "CurL"}))
    with pytest.raises(
        ConfigError,
        match=r"lacks column\(s\) 'curR'; the bundle reads the raw channels curL, curR, "
        r"velL, velR \(it computes Ke1, movedir, powerL, powerR from them\)",
    ):
        pro_predictor.features(motors.drop(columns="curR"))
    with pytest.raises(ConfigError, match=r"imu input lacks column\(s\) 'time'"):
        imu_predictor.features(imu=imu.drop(columns="time"), motors=motors)
    text = motors.assign(velL=motors["velL"].astype(str))
    with pytest.raises(ConfigError, match=r"column\(s\) velL \(\w+\) are not numeric; expected integer or float"):
        pro_predictor.features(text)
    with pytest.raises(ConfigError, match=r"velR \(bool\) are not numeric"):
        pro_predictor.features(motors.assign(velR=motors["velR"] > 0))
    with pytest.raises(ConfigError, match=r"column 'curL' holds nan at row 3"):
        pro_predictor.features(motors.assign(curL=np.where(np.arange(len(motors)) == 3, np.nan, motors["curL"])))
    with pytest.raises(ConfigError, match=r"time must increase; row 2 has"):
        pro_predictor.features(motors.assign(time=np.r_[0.0, 1.0, 1.0, motors["time"].to_numpy()[3:] + 9]))
    with pytest.raises(
        ConfigError,
        match=r"reads imu \(100 Hz: wx, wy, wz, ax, ay, az\) and motors \(6\.5 Hz: curL, "
        r"curR, velL, velR\): pass each stream by name, e.g\. imu=\.\.\., motors=\.\.\.",
    ):
        imu_predictor.predict(imu)
    with pytest.raises(ConfigError, match=r"no input for motors"):
        imu_predictor.features(imu=imu)
    with pytest.raises(ConfigError, match=r"unknown stream\(s\) pro"):
        imu_predictor.features(imu=imu, motors=motors, pro=motors)
    with pytest.raises(ConfigError, match=r"do not overlap in time"):
        imu_predictor.features(imu=imu, motors=motors.assign(time=motors["time"] + 1e4))
    with pytest.raises(ConfigError, match=r"a plain array needs columns="):
        pro_predictor.features(motors.to_numpy())
    with pytest.raises(ConfigError, match=r"expected a 2-D array with 3 columns"):
        pro_predictor.features(motors.to_numpy(), columns=["a", "b", "c"])
    with pytest.raises(ConfigError, match=r"windows must have shape \(batch, 8, 2\)"):
        pro_predictor.predict_proba(np.zeros((2, 7, 2)))  # a plain array is still feature windows
    with pytest.raises(ConfigError, match="hop must be an integer >= 1"):
        pro_predictor.predict(motors, hop=0)


def test_kedzierski_grid_channels(tmp_path):
    rng = np.random.default_rng(0)
    runs = []
    for k, surface in enumerate(["1_Panele", "8_Pusta_plyta"]):
        time = np.cumsum(rng.uniform(0.002, 0.004, 600))
        frame = {"Time": time - time[0]}
        for axis in "xyz":
            frame[f"linear_acceleration.{axis}"] = rng.normal(size=600)
            frame[f"angular_velocity.{axis}"] = rng.normal(size=600)
        for wheel in range(1, 5):
            frame[f"Load_{wheel}"] = np.repeat(rng.uniform(0, 0.3, 60), 10)
            frame[f"AngVel_{wheel}"] = np.repeat(rng.uniform(0, 6, 60), 10)
        runs.append((f"r{k}", surface, "4W", pd.DataFrame(frame)))
    source = write_export(tmp_path / "src", runs)
    prepared = PreparedDataset(prepare("kedzierski-4w", source=source, workdir=tmp_path / "w", progress=False).path)
    table = loader_table(prepared, source, "imu")
    for feature_set in ("set_3", "set_6"):
        predictor = untrained_predictor(prepared, feature_set)
        raw = table[["time", *predictor.inputs.clock.columns]]  # the grid channels, before derivation
        expected = table[predictor.feature_names].to_numpy(np.float32)
        np.testing.assert_array_equal(predictor.features(raw).values, expected)


def loader_table(prepared: PreparedDataset, source, view: str) -> pd.DataFrame:
    """The first run's float64 table of `view` as the loader makes it (prepare stores it as float32)."""
    definition = prepared.definition
    loader = get_loader(definition)
    runs = [r for r in loader.discover(definition, source) if getattr(r, "view", view) == view]
    return loader.load_run(definition, runs[0], prepared.manifest["options"])[view]


def test_belyaev_kushnarev_no_filter_sets_and_kalman_refused(tmp_path):
    write_bk_fixture(tmp_path / "src")
    prepared = PreparedDataset(
        prepare("belyaev-kushnarev", source=tmp_path / "src", workdir=tmp_path / "w", progress=False).path
    )
    table = loader_table(prepared, tmp_path / "src", "main")
    for feature_set in ("set_2", "set_3", "set_4_extra"):
        predictor = untrained_predictor(prepared, feature_set)
        assert "m1setvel" not in predictor.inputs.clock.columns
        raw = table[list(predictor.inputs.clock.columns)]
        expected = table[predictor.feature_names].to_numpy(np.float32)
        np.testing.assert_array_equal(predictor.features(raw).values, expected)
    with pytest.raises(ConfigError, match=r"Ke1_corr come from the per-motor Kalman filter"):
        _ = untrained_predictor(prepared, "kalman_set_3").inputs


def test_spec_dataset_streams_in_seconds_with_canonical_names(tmp_path):
    source = write_robot_logs(tmp_path / "logs", runs=1)
    spec = write_spec(tmp_path / "robot.yaml", {**BASE_SPEC, "source": str(source)})
    prepared = PreparedDataset(prepare(spec=spec, workdir=tmp_path / "w", progress=False).path)
    predictor = untrained_predictor(prepared, "energy_imu")
    assert [(s.name, s.align) for s in predictor.inputs.sources] == [("imu", None), ("motors", "hold")]
    assert predictor.inputs.sources[1].columns == ("curL", "curR", "velL", "velR")  # no torque: not needed
    folder = source / "carpet" / "2024-05-01_0"
    streams = prepared.definition.loader_options["streams"]
    frames, nanoseconds = {}, {}
    for name, ns_per_tick in (("motors", 10**6), ("imu", 10**3)):  # ms and µs stamps
        raw = pd.read_csv(folder / f"{name}.csv")
        nanoseconds[name] = raw[streams[name]["time"]].to_numpy().astype(np.int64) * ns_per_tick
        frames[name] = raw.rename(columns={c["source"]: k for k, c in streams[name]["columns"].items()})
    origin = min(int(ns[0]) for ns in nanoseconds.values())
    for name, frame in frames.items():  # the loader's clock: seconds from the run's earliest sample, exact ties
        frame["time"] = (nanoseconds[name] - origin) / 1e9
    start, stop = run_rows(prepared, "imu", "carpet/2024-05-01_0")
    expected = prepared.view("imu").array(predictor.feature_names)[start:stop]
    np.testing.assert_array_equal(predictor.features(**frames).values, expected)


def test_spline_alignment_in_batch_and_refused_by_streams(fixture_work, tmp_path):
    source = fixture_work.parent / "src"
    result = prepare("borealtc", source=source, workdir=tmp_path, options={"imu_alignment": "spline"}, progress=False)
    prepared = PreparedDataset(result.path)
    predictor = untrained_predictor(prepared, "set_6")
    assert predictor.inputs.sources[1].align == "spline"
    frames = {"imu": pd.read_csv(source / "ICE" / "imu_01.csv"), "motors": pd.read_csv(source / "ICE" / "pro_01.csv")}
    start, stop = run_rows(prepared, "imu", "ICE/01")
    expected = prepared.view("imu").array(predictor.feature_names)[start:stop]
    np.testing.assert_array_equal(predictor.features(**frames).values, expected)
    with pytest.raises(ConfigError, match="aligned by spline interpolation, which reads later samples"):
        predictor.stream()


def test_demo_bundles_on_the_simulators_own_logs_equal_the_prepared_views(tmp_path):
    prepared = PreparedDataset(prepare("demo", workdir=tmp_path / "w", progress=False).path)
    run = prepared.manifest["runs"][0]
    source = tmp_path / "w" / "sources" / "demo"
    motors, imu = (pd.read_csv(source / run["files"][stream]) for stream in ("motors", "imu"))
    for feature_set, view, streams in (
        ("energy", "motors", {"motors": motors}),
        ("power", "motors", {"motors": motors}),
        ("energy_imu", "imu", {"imu": imu, "motors": motors}),
    ):
        predictor = untrained_predictor(prepared, feature_set)
        start, stop = run_rows(prepared, view, run["name"])
        expected = prepared.view(view).array(predictor.feature_names)[start:stop]
        np.testing.assert_array_equal(predictor.features(**streams).values, expected)
