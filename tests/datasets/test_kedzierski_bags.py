"""Kędzierski from bagpy CSV folders: values cells, the header.seq join, trimming, agreement with the export path."""

import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from surfclass.datasets import get_dataset
from surfclass.datasets.sources.kedzierski_bags import parse_values_cell, process_bag
from surfclass.datasets.store import PreparedDataset, prepare
from surfclass.errors import ConfigError, DataError
from tests.datasets.kedzierski_bag_fixtures import (
    IMU_COLUMNS,
    bag_tables,
    export_table,
    values_cell,
    write_bag,
    write_bag_tree,
    write_export,
    write_rosbag,
)

TOPICS = ["imu-data", "imu-time_ref", "Servo_data", "wheel_feedback"]


def run_bag(tables, wheels=4):
    files = {topic: Path("bag") / f"{topic}.csv" for topic in TOPICS}
    return process_bag(tables, files, get_dataset(f"kedzierski-{wheels}w"), "run")


def prepared_view(name, source, workdir):
    return PreparedDataset(prepare(name, source=source, workdir=workdir, progress=False).path).view("imu")


def test_values_cells_are_parsed_in_list_order():
    cell = values_cell([{"ID": 1, "Voltage": 12.1, "Amper": -3.5}, {"ID": 2, "Voltage": 12.0, "Amper": 1e-05}])
    assert cell == "[ID: 1\nVoltage: 12.1\nAmper: -3.5, ID: 2\nVoltage: 12.0\nAmper: 1e-05]"
    assert parse_values_cell(cell, "Amper") == [-3.5, 1e-05]
    assert parse_values_cell(cell, "ID") == [1.0, 2.0]
    # inline arrays hold ", " too; indented (nested) fields and CRLF line ends are not top-level fields
    nested = "[ID: 1\r\nGains: [1.0, 2.0]\r\nlimits: \r\n  Amper: 99.0\r\nAmper: 4, ID: 2\r\nAmper: -6.25]"
    assert parse_values_cell(nested, "Amper") == [4.0, -6.25]
    assert parse_values_cell("[]", "Amper") == []


@pytest.mark.parametrize(
    ("cell", "message"),
    [
        (np.nan, "empty values cell"),
        ("ID: 1\nAmper: 2", r"not a \[\.\.\.\] list"),
        ("[ID: 1\nVoltage: 2]", "sub-message 1 has no 'Amper' fields"),
        ("[Amper: 1, Amper: 2\nAmper: 3]", "sub-message 2 has 2 'Amper' fields"),
        ("[Amper: 1, Amper: high]", "sub-message 2: Amper 'high' is not a number"),
        ("[Amper: 1, Amper: nan]", "sub-message 2: Amper is 'nan' .not finite"),
    ],
)
def test_malformed_values_cells(cell, message):
    with pytest.raises(ValueError, match=message):
        parse_values_cell(cell, "Amper")


def reference_frame(tables, wheels=4, rate=100.0):
    """An independent re-derivation of process_bag with dictionaries keyed on header.seq."""
    ref = tables["imu-time_ref"]
    sensor = {
        int(s): int(a) * 10**9 + int(b)
        for s, a, b in zip(ref["header.seq"], ref["time_ref.secs"], ref["time_ref.nsecs"], strict=True)
    }
    imu = tables["imu-data"]
    imu = imu[[int(s) in sensor for s in imu["header.seq"]]].reset_index(drop=True)
    ns = np.array([sensor[int(s)] for s in imu["header.seq"]])
    tau = (ns - ns.min()) / 1e9
    k = len(imu) // 10
    time = tau[k : len(imu) - k] - tau[k]
    values = imu[IMU_COLUMNS].to_numpy()[k : len(imu) - k].copy()
    values[:, 2] -= values[:, 2].mean()
    grid = np.arange(int(time[-1] * rate + 1e-9) + 1) / rate
    out = {"time": grid}
    for j, column in enumerate(IMU_COLUMNS):
        out[column] = np.interp(grid, time, values[:, j])
    servo = tables["Servo_data"]
    inside = servo["Time"].between(imu["Time"].min(), imu["Time"].max())
    amper = np.array([parse_values_cell(c, "Amper") for c in servo["values"][inside]])
    servo_time = servo["Time"][inside].to_numpy() - imu["Time"].min() - tau[k]
    for w in range(wheels):
        out[f"wheel_load.{w + 1}"] = np.interp(grid, servo_time, np.abs(amper[:, w]) / 100)
    return pd.DataFrame(out)


def test_imu_times_come_from_the_seq_join_not_row_positions():
    tables = bag_tables(seed=3)
    got = run_bag(tables)
    expected = reference_frame(tables)
    pd.testing.assert_frame_equal(got[expected.columns], expected, rtol=1e-9, atol=1e-9)
    # time references shuffled, one more dropped: the other IMU messages keep their times
    ref = tables["imu-time_ref"]
    dropped = ref[ref["header.seq"] == tables["imu-data"]["header.seq"].iloc[180]].index
    shuffled = {**tables, "imu-time_ref": ref.drop(index=dropped).sample(frac=1.0, random_state=1)}
    again = run_bag(shuffled)
    pd.testing.assert_frame_equal(again[expected.columns], reference_frame(shuffled), rtol=1e-9, atol=1e-9)
    assert len(again) == len(got)
    # only the grid rows next to the dropped message change (≤ 2 within its ±10 ms); acc-z's mean moves a little
    motion = [c for c in IMU_COLUMNS if c != "linear_acceleration.z"]
    assert 0 < (np.abs(again[motion] - got[motion]) > 1e-12).any(axis=1).sum() <= 2
    # assigning the time references by row position (the §3.8 quirk) would shift every IMU time by one row
    positional = {**tables, "imu-time_ref": ref.assign(**{"header.seq": tables["imu-data"]["header.seq"][: len(ref)]})}
    assert np.abs(run_bag(positional)["linear_acceleration.x"] - got["linear_acceleration.x"]).max() > 0.1


def test_trimming_restarts_time_and_centres_acc_z():
    tables = bag_tables(seed=4, latency_jitter=0.0, clock_drift=0.0, missing_refs=(), orphan_refs=0)
    imu = tables["imu-data"]
    n = len(imu)
    k = n // 10
    frame = run_bag(tables)
    assert frame["time"].iloc[0] == 0.0
    np.testing.assert_allclose(np.diff(frame["time"]), 0.01, atol=1e-12)
    assert frame["time"].iloc[-1] == pytest.approx(np.floor((n - 1 - 2 * k) * 0.0100033 * 100) / 100)
    # grid time 0 is IMU row k, the first row kept
    assert frame["linear_acceleration.x"].iloc[0] == pytest.approx(imu["linear_acceleration.x"].iloc[k])
    z = imu["linear_acceleration.z"].to_numpy()
    assert frame["linear_acceleration.z"].iloc[0] == pytest.approx(z[k] - z[k : n - k].mean())
    assert frame["linear_acceleration.z"].mean() == pytest.approx(0.0, abs=0.01)
    assert (frame.filter(like="wheel_").to_numpy() > 0).all()  # signed Amper / AngVelocity → absolute values


def test_bag_tree_for_both_kinematics(tmp_path):
    source = write_bag_tree(tmp_path / "src", surfaces=("1_Panele", "OSB", "laminate FLOORING"), bags=2)
    expected = {
        "1_Panele": "laminate_flooring",
        "OSB": "osb",
        "laminate FLOORING": "laminate_flooring",
    }
    for kinematics, wheels in (("4W", 4), ("6W", 6)):
        result = prepare(f"kedzierski-{wheels}w", source=source, workdir=tmp_path / "w", progress=False)
        runs = result.manifest["runs"]
        assert [r["name"] for r in runs] == [f"{s}_{kinematics}_{b}" for s in sorted(expected) for b in (1, 2)]
        assert [r["label"] for r in runs] == [expected[s] for s in sorted(expected) for _ in (1, 2)]
        assert set(runs[0]["files"]) == set(TOPICS)
        view = PreparedDataset(result.path).view("imu")
        assert f"wheel_load.{wheels}" in view.channels and f"wheel_load.{wheels + 1}" not in view.channels
        assert np.isfinite(view.array(view.channels)).all()


@pytest.mark.parametrize("wheels", [4, 6])
def test_bag_and_export_paths_agree_on_one_run(tmp_path, wheels):
    # The same run in both layouts: sensor and bag clocks tick alike (no latency jitter, no drift), the export
    # is cut at the bag path's trim bounds. Remaining differences, by design of the two formats:
    # - servo columns: the export forward-fills, so its first row holds the servo sample before the cut and
    #   its last stretch holds the last sample, where the bag path interpolates between the true neighbours;
    #   they agree (to float32) between the export's first and last servo sample, i.e. all but ≤ 1 servo
    #   period (~48 ms, 5 grid rows) at each end;
    # - linear_acceleration.z: the export centred it on its merged rows' mean (each IMU value repeated over
    #   the servo rows that follow it), the bag path on the IMU rows' mean: a constant offset (measured 0.006);
    # - IMU columns otherwise: bag times (float seconds ~1.7e9, 0.24 µs resolution) vs sensor nanoseconds
    #   give sample times that differ by < 0.3 µs: < 5e-5 here (measured 1.7e-5).
    kinematics = f"{wheels}W"
    tables = bag_tables(wheels, seed=11, latency_jitter=0.0, clock_drift=0.0)
    bags = write_bag(tmp_path / "bags" / "OSB" / kinematics / "7", tables)
    export = export_table(tables, wheels)
    write_export(tmp_path / "export", [(f"OSB_{kinematics}_7", "8_Pusta_plyta", kinematics, export)])
    name = f"kedzierski-{wheels}w"
    from_bags = prepared_view(name, bags.parents[2], tmp_path / "wb").frame
    from_export = prepared_view(name, tmp_path / "export", tmp_path / "we").frame
    assert list(from_bags.columns) == list(from_export.columns) and len(from_bags) == len(from_export)
    np.testing.assert_array_equal(from_bags["time"], from_export["time"])
    for column in [c for c in IMU_COLUMNS if c != "linear_acceleration.z"]:
        np.testing.assert_allclose(from_bags[column], from_export[column], atol=5e-5)
    offset = from_bags["linear_acceleration.z"] - from_export["linear_acceleration.z"]
    assert abs(offset.mean()) < 0.05 and offset.std() < 1e-4
    samples = [export["Time"][export[c].diff().fillna(1) != 0] for c in ("Load_1", "AngVel_1")]
    first, last = max(t.iloc[1] for t in samples), min(t.iloc[-1] for t in samples)  # iloc[0]: the held value
    time = from_bags["time"]
    interior = (time >= first) & (time <= last)
    assert (~interior).sum() <= 12
    servo = [c for c in from_bags.columns if c.startswith(("wheel_", "estimated_", "mean_power", "robot_omega"))]
    # both paths compute in float32, in a different order: a few ulps of values near 1 apart (numpy-version dependent)
    np.testing.assert_allclose(from_bags.loc[interior, servo], from_export.loc[interior, servo], atol=4e-6)
    assert np.abs(from_bags[servo] - from_export[servo]).to_numpy().max() < 0.2  # the ends: within one sample step


def edit(path, change):
    change(pd.read_csv(path)).to_csv(path, index=False)


def fails(tmp_path, source, match, name="kedzierski-4w"):
    with pytest.raises(DataError, match=match):
        prepare(name, source=source, workdir=tmp_path / "w", progress=False)


@pytest.fixture
def source(tmp_path):
    return write_bag_tree(tmp_path / "src", surfaces=("1_Panele", "OSB"), kinematics=("4W",), bags=1, seconds=1.0)


def test_layout_errors(tmp_path, source):
    fails(tmp_path, source, r"no 6W bags \(<surface>/6W/<bag>/ or <bag>\.bag\)", name="kedzierski-6w")
    (tmp_path / "empty").mkdir()
    fails(
        tmp_path, tmp_path / "empty", r"no Kędzierski data found; expected either the processed export .*imu-data\.csv"
    )
    (source / "Carpet_15mm" / "4W").mkdir(parents=True)
    fails(tmp_path, source, r"Carpet_15mm: unknown surface folder 'Carpet_15mm'; expected one of 10_mata_ukladana")
    (source / "Carpet_15mm" / "4W").rmdir()
    (source / "Carpet_15mm").rmdir()
    (source / "OSB" / "4W" / "1" / "wheel_feedback.csv").unlink()
    fails(tmp_path, source, r"wheel_feedback\.csv, run 'OSB_4W_1': topic CSV wheel_feedback\.csv is missing")


def test_values_cell_errors_name_file_and_row(tmp_path, source):
    path = source / "OSB" / "4W" / "1" / "Servo_data.csv"
    original = pd.read_csv(path)

    def cell(row, text):
        frame = original.copy()
        frame.loc[row, "values"] = text
        frame.to_csv(path, index=False)

    where = r"Servo_data\.csv, run 'OSB_4W_1', column 'values', row 3: "
    cell(3, values_cell({"ID": k, "Amper": -1.0} for k in range(3)))
    fails(tmp_path, source, where + "holds 3 sub-messages; expected 4, one per wheel")
    cell(3, "[ID: 1 Amper -1.0]")
    fails(tmp_path, source, where + "sub-message 1 has no 'Amper' fields")
    cell(3, values_cell({"ID": k, "Amper": "nan"} for k in range(4)))
    fails(tmp_path, source, where + r"sub-message 1: Amper is 'nan' \(not finite\)")
    cell(3, None)
    fails(tmp_path, source, where + "empty values cell")
    original.drop(columns=["values"]).to_csv(path, index=False)
    fails(tmp_path, source, r"Servo_data\.csv, run 'OSB_4W_1', column 'values': missing column 'values'")


def test_numeric_errors_name_file_column_and_row(tmp_path, source):
    bag = source / "1_Panele" / "4W" / "1"

    def nan_at(column, row):
        def change(frame):
            frame.loc[row, column] = np.nan
            return frame

        return change

    edit(bag / "imu-data.csv", nan_at("linear_acceleration.x", 7))
    fails(tmp_path, source, r"imu-data\.csv, run '1_Panele_4W_1', column 'linear_acceleration.x', row 7: contains NaN")
    edit(bag / "imu-data.csv", lambda f: f.fillna({"linear_acceleration.x": 0.0}))
    edit(bag / "imu-time_ref.csv", nan_at("time_ref.nsecs", 2))
    fails(tmp_path, source, r"imu-time_ref\.csv, run '1_Panele_4W_1', column 'time_ref.nsecs', row 2: contains NaN")
    edit(bag / "imu-time_ref.csv", lambda f: f.fillna({"time_ref.nsecs": 0}))
    fails(tmp_path, source, r"imu-time_ref\.csv, .*column 'time_ref.secs', row 2: time reference of header.seq \d+ is")
    edit(bag / "imu-time_ref.csv", lambda f: f.assign(**{"header.seq": f["header.seq"] + 10**6}))
    fails(tmp_path, source, r"imu-data\.csv, run '1_Panele_4W_1': 0 IMU message\(s\) have a time reference")


def test_duplicate_seq_and_servo_outside_the_imu_range():
    tables = bag_tables(seed=5, seconds=1.0)
    imu = tables["imu-data"].copy()
    imu.loc[4, "header.seq"] = imu.loc[3, "header.seq"]
    with pytest.raises(DataError, match=r"imu-data\.csv, run 'run', column 'header.seq', row 4: header.seq \d+ occurs"):
        run_bag({**tables, "imu-data": imu})
    late = tables["wheel_feedback"].assign(Time=tables["wheel_feedback"]["Time"] + 100)
    with pytest.raises(DataError, match=r"wheel_feedback\.csv, run 'run', column 'Time': no message within the IMU"):
        run_bag({**tables, "wheel_feedback": late})


def test_bag_files_read_with_rosbags_like_their_bagpy_csvs(tmp_path):
    pytest.importorskip("rosbags")
    tables = bag_tables(6, seed=8)
    write_bag(tmp_path / "csv" / "osb" / "6W" / "1", tables)
    write_rosbag(tmp_path / "bag" / "osb" / "6W" / "1.bag", tables)
    from_csv = prepared_view("kedzierski-6w", tmp_path / "csv", tmp_path / "wc").frame
    result = prepare("kedzierski-6w", source=tmp_path / "bag", workdir=tmp_path / "wb", progress=False)
    assert result.manifest["runs"][0]["name"] == "osb_6W_1"
    assert result.manifest["runs"][0]["files"] == {"bag": "osb/6W/1.bag"}
    from_bag = PreparedDataset(result.path).view("imu").frame
    assert list(from_bag.columns) == list(from_csv.columns) and len(from_bag) == len(from_csv)
    # bag record times are integer ns, the CSV's float seconds (0.24 µs resolution): sub-µs time differences
    np.testing.assert_allclose(from_bag.to_numpy(), from_csv.to_numpy(), atol=1e-5)
    # a bagpy CSV folder beside its .bag is preferred (no rosbags needed)
    write_bag(tmp_path / "bag" / "osb" / "6W" / "1", tables)
    result = prepare("kedzierski-6w", source=tmp_path / "bag", workdir=tmp_path / "wb", progress=False)
    assert set(result.manifest["runs"][0]["files"]) == set(TOPICS)


def test_bag_file_errors(tmp_path, monkeypatch):
    pytest.importorskip("rosbags")
    tables = bag_tables(4, seed=9, seconds=1.0)
    write_rosbag(
        tmp_path / "src" / "OSB" / "4W" / "2.bag", tables, topics=["/imu/data", "/imu/time_ref", "/Servo_data"]
    )
    fails(tmp_path, tmp_path / "src", r"2\.bag, run 'OSB_4W_2': bag has no topic\(s\) /wheel_feedback")
    (tmp_path / "src" / "OSB" / "4W" / "2.bag").write_bytes(b"#ROSBAG V2.0\nnot a bag")
    fails(tmp_path, tmp_path / "src", r"2\.bag, run 'OSB_4W_2': cannot be read as a ROS bag")
    monkeypatch.setitem(sys.modules, "rosbags", None)
    with pytest.raises(ConfigError, match=r"needs the optional dependency rosbags: pip install 'surfclass\[rosbag\]'"):
        prepare("kedzierski-4w", source=tmp_path / "src", workdir=tmp_path / "w", progress=False)
