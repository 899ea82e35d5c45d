"""Bad input: one clear DataError naming file, run, column and row; nothing half-written."""

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.pandas import column, data_frames, range_indexes

from surfclass.datasets import get_dataset
from surfclass.datasets.base import RunSource, check_table
from surfclass.datasets.sources.borealtc import BorealTCLoader
from surfclass.datasets.store import prepare
from surfclass.errors import DataError
from tests.datasets.borealtc_fixtures import write_borealtc_fixture


@pytest.fixture
def source(tmp_path):
    return write_borealtc_fixture(tmp_path / "src", runs_per_class=2, seconds=20)


def edit_csv(path, edit):
    frame = pd.read_csv(path)
    frame = edit(frame)
    frame.to_csv(path, index=False)


def prepare_fails(source, workdir, match):
    with pytest.raises(DataError, match=match):
        prepare("borealtc", source=source, workdir=workdir, progress=False)


def test_missing_column(source, tmp_path):
    edit_csv(source / "ICE" / "pro_01.csv", lambda f: f.drop(columns=["velR"]))
    prepare_fails(source, tmp_path / "w", r"file .*ICE/pro_01\.csv, run 'ICE/01', column 'velR': missing column")


def test_nan_and_inf(source, tmp_path):
    def with_nan(frame):
        frame.loc[7, "curL"] = np.nan
        return frame

    edit_csv(source / "SNOW" / "pro_00.csv", with_nan)
    prepare_fails(source, tmp_path / "w", r"SNOW/pro_00\.csv, run 'SNOW/00', column 'curL', row 7: contains NaN")
    edit_csv(source / "SNOW" / "pro_00.csv", lambda f: f.fillna(1.0))

    def with_inf(frame):
        frame.loc[3, "az"] = np.inf
        return frame

    edit_csv(source / "ASPHALT" / "imu_01.csv", with_inf)
    prepare_fails(source, tmp_path / "w", r"imu_01\.csv, run 'ASPHALT/01', column 'az', row 3: contains an infinite")


def test_non_numeric_cell(source, tmp_path):
    def with_text(frame):
        frame["wx"] = frame["wx"].astype(object)
        frame.loc[11, "wx"] = "n/a?"
        return frame

    edit_csv(source / "FLOORING" / "imu_00.csv", with_text)
    prepare_fails(source, tmp_path / "w", r"column 'wx', row 11: non-numeric value 'n/a\?'")


def test_time_going_backwards_and_repeated(source, tmp_path):
    def backwards(frame):
        frame.loc[5, "time"] = frame.loc[2, "time"]
        return frame

    edit_csv(source / "ICE" / "pro_00.csv", backwards)
    prepare_fails(source, tmp_path / "w", r"ICE/pro_00\.csv, run 'ICE/00', column 'time', row 5: time goes backwards")
    edit_csv(source / "ICE" / "pro_00.csv", lambda f: f.assign(time=np.arange(len(f)) / 6.5))

    def repeated(frame):
        frame.loc[9, "time"] = frame.loc[8, "time"]
        return frame

    edit_csv(source / "ICE" / "imu_00.csv", repeated)
    prepare_fails(source, tmp_path / "w", r"column 'time', row 9: time repeats the previous timestamp")


def test_empty_run_and_empty_file(source, tmp_path):
    edit_csv(source / "SANDY_LOAM" / "pro_01.csv", lambda f: f.iloc[:0])
    prepare_fails(source, tmp_path / "w", r"SANDY_LOAM/pro_01\.csv, run 'SANDY_LOAM/01': run has no rows")
    (source / "SANDY_LOAM" / "pro_01.csv").write_text("")
    prepare_fails(source, tmp_path / "w", r"run 'SANDY_LOAM/01': file is empty")


def test_unknown_class_folder_and_orphan_imu(source, tmp_path):
    (source / "GRAVEL").mkdir()
    prepare_fails(source, tmp_path / "w", r"GRAVEL: unknown class folder 'GRAVEL'; expected one of ASPHALT, FLOORING")
    (source / "GRAVEL").rmdir()
    (source / "ICE" / "pro_01.csv").unlink()
    prepare_fails(source, tmp_path / "w", r"ICE/imu_01\.csv: imu_01\.csv has no matching pro_01\.csv")


def test_class_without_runs(source, tmp_path):
    for path in (source / "ASPHALT").iterdir():
        path.unlink()
    prepare_fails(source, tmp_path / "w", r"no runs for class 'asphalt'")


def test_failed_prepare_leaves_previous_output_intact(source, tmp_path):
    workdir = tmp_path / "w"
    good = prepare("borealtc", source=source, workdir=workdir, progress=False)
    before = {p.name: p.read_bytes() for p in good.path.iterdir() if p.is_file()}
    edit_csv(source / "SNOW" / "imu_01.csv", lambda f: f.drop(columns=["wz"]))
    prepare_fails(source, workdir, "column 'wz'")
    after = {p.name: p.read_bytes() for p in good.path.iterdir() if p.is_file()}
    assert after == before
    assert sorted(p.name for p in good.path.parent.iterdir()) == ["borealtc"]  # no staging left behind


def test_failed_first_prepare_writes_nothing(source, tmp_path):
    edit_csv(source / "SNOW" / "imu_01.csv", lambda f: f.drop(columns=["wz"]))
    prepare_fails(source, tmp_path / "w", "column 'wz'")
    prepared = tmp_path / "w" / "prepared"
    assert not prepared.exists() or list(prepared.iterdir()) == []


finite = st.floats(allow_nan=True, allow_infinity=True, width=64)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    data_frames(
        columns=[column("time", elements=finite), column("a", elements=finite), column("b", elements=finite)],
        index=range_indexes(min_size=0, max_size=12),
    ),
    st.booleans(),
)
def test_check_table_accepts_only_clean_frames(frame, repeated_times):
    try:
        out = check_table(
            frame, file="f.csv", run="r", columns=["a", "b"], time_column="time", repeated_times=repeated_times
        )
    except DataError as exc:
        assert str(exc).startswith("file f.csv, run 'r'")
        values = frame.to_numpy(dtype=np.float64)
        with np.errstate(over="ignore", invalid="ignore"):
            step = np.diff(frame["time"].to_numpy(dtype=np.float64))
        bad_time = (step < 0).any() if repeated_times else (step <= 0).any()
        assert len(frame) == 0 or not np.isfinite(values).all() or bad_time
    else:
        assert len(out) == len(frame) > 0
        assert np.isfinite(out.to_numpy()).all()
        step = np.diff(out["time"].to_numpy())
        assert (step >= 0).all() if repeated_times else (step > 0).all()


@settings(max_examples=60, deadline=None)
@given(st.lists(st.sampled_from(["time", "a", "b", "c", "zz"]), min_size=0, max_size=4, unique=True))
def test_check_table_names_the_first_missing_column(present):
    frame = pd.DataFrame({name: [0.0, 1.0] for name in present})
    required = ["a", "b"]
    missing = [c for c in ["time", *required] if c not in present]
    if missing:
        with pytest.raises(DataError, match=f"column '{missing[0]}': missing column"):
            check_table(frame, file="f.csv", run="r", columns=required, time_column="time")
    else:
        check_table(frame, file="f.csv", run="r", columns=required, time_column="time")


cell = st.one_of(st.floats(-1e6, 1e6), st.just(np.nan), st.just(np.inf), st.sampled_from(["x", ""]))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.data())
def test_loaders_raise_data_error_or_return_clean_tables(tmp_path_factory, data):
    """Generated malformed and edge-case files reach the real loaders: a DataError or clean finite tables."""
    folder = tmp_path_factory.mktemp("gen")
    rows = data.draw(st.integers(0, 25))
    increasing = data.draw(st.booleans())

    def times(rate):
        if increasing:
            return (np.arange(rows) / rate).tolist()
        return data.draw(st.lists(st.floats(0, 10), min_size=rows, max_size=rows))

    def values(count):
        return [data.draw(st.lists(cell, min_size=rows, max_size=rows)) for _ in range(count)]

    pro = pd.DataFrame(dict(zip(["curL", "curR", "velL", "velR"], values(4), strict=True)))
    pro.insert(0, "time", times(6.5))
    imu = pd.DataFrame(dict(zip(["wx", "wy", "wz", "ax", "ay", "az"], values(6), strict=True)))
    imu.insert(0, "time", times(100.0))
    pro.to_csv(folder / "pro_00.csv", index=False)
    imu.to_csv(folder / "imu_00.csv", index=False)
    run = RunSource("SNOW/00", "snow", {"pro": folder / "pro_00.csv", "imu": folder / "imu_00.csv"})
    try:
        tables = BorealTCLoader().load_run(get_dataset("borealtc"), run, {"imu_alignment": "hold"})
    except DataError as exc:
        assert "run 'SNOW/00'" in str(exc)
    else:
        for table in tables.values():
            assert len(table) > 0 and np.isfinite(table.to_numpy(dtype=np.float64)).all()
            assert (np.diff(table["time"].to_numpy()) > 0).all()
