"""Hostile and malformed input: unsafe names, files that are not regular files, stale staging folders,
broken CSV headers and rows, out-of-range spec values, non-UTF-8 text and timestamps in the wrong unit.
Each is refused with one ConfigError or DataError that names the file (and key, run, column, row)."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pandas as pd
import pytest

from surfclass.datasets import get_dataset
from surfclass.datasets.spec import loader as spec_loader
from surfclass.datasets.spec.schema import load_spec
from surfclass.datasets.store import MANIFEST, PreparedDataset, prepare
from surfclass.errors import ConfigError, DataError
from surfclass.io import read_mapping
from surfclass.names import check_name
from surfclass.paths import prepared_dir
from tests.datasets.borealtc_fixtures import write_borealtc_fixture
from tests.datasets.kedzierski_bag_fixtures import bag_tables, export_table, write_bag, write_export
from tests.datasets.spec_fixtures import robot_spec, write_robot_logs, write_spec

ESCAPE = "../../../../../ESCAPED"


@pytest.fixture
def source(tmp_path: Path) -> Path:
    return write_borealtc_fixture(tmp_path / "src", runs_per_class=2, seconds=12)


def prepare_fails(source: Path, workdir: Path, error: type[Exception], message: str) -> None:
    with pytest.raises(error, match=message):
        prepare("borealtc", source=source, workdir=workdir, progress=False)


@contextmanager
def deadline(seconds: int) -> Iterator[None]:
    """Fail instead of hanging: SIGALRM interrupts a blocked open() (e.g. of a FIFO)."""

    def expired(signum: int, frame: object) -> None:
        raise TimeoutError(f"still running after {seconds} s: blocked reading a FIFO?")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


# 1. names that become path components


@pytest.mark.parametrize(
    ("value", "problem"),
    [
        ("", "must be a non-empty string"),
        (".", "may not be '.' or '..'"),
        ("..", "may not be '.' or '..'"),
        ("/etc", "may not contain '/'"),
        (ESCAPE, "may not contain '/'"),
        ("a\\b", r"may not contain '\\\\'"),
        ("a\x00b", "may not contain NUL or other control characters"),
        ("a\nb", "may not contain NUL or other control characters"),
        ("-rf", "may not start with '-'"),
        ("x" * 101, "may have at most 100 characters"),
    ],
)
def test_check_name_refuses_names_that_are_not_one_path_component(value, problem):
    with pytest.raises(ConfigError, match=rf"^feature set name .* {problem}"):
        check_name("feature set", value)


def test_check_name_accepts_ordinary_names():
    for value in ("set_1", "kedzierski-4w", "my.robot", "x" * 100):
        assert check_name("dataset", value) == value


def test_a_spec_feature_set_or_view_named_like_a_path_is_refused_at_load(tmp_path):
    spec = robot_spec()
    spec["feature_sets"][ESCAPE] = spec["feature_sets"]["energy"]
    path = write_spec(tmp_path / "my_robot.yaml", spec)
    with pytest.raises(ConfigError) as error:
        load_spec(path)
    assert str(error.value).startswith(
        f"{path}: feature_sets.{ESCAPE}: feature set name '{ESCAPE}' may not contain '/'"
    ), str(error.value)
    spec = robot_spec()
    spec["views"][".."] = spec["views"].pop("motors")
    for feature_set in spec["feature_sets"].values():
        feature_set["view"] = ".." if feature_set["view"] == "motors" else feature_set["view"]
    path = write_spec(tmp_path / "my_robot.yaml", spec)
    with pytest.raises(ConfigError, match=re.escape(f"{path}: views...: view name '..' may not be '.' or '..'")):
        load_spec(path)


def test_a_manifest_with_an_unsafe_feature_set_name_is_refused(source, tmp_path):
    result = prepare("borealtc", source=source, workdir=tmp_path / "w", progress=False)
    manifest_path = result.path / MANIFEST
    manifest = json.loads(manifest_path.read_text())
    manifest["definition"]["feature_sets"][ESCAPE] = {"view": "pro", "columns": ["curL"]}
    manifest_path.write_text(json.dumps(manifest))
    with pytest.raises(ConfigError, match=re.escape(f"{manifest_path}: feature set name '{ESCAPE}' may not")):
        PreparedDataset(result.path).definition  # noqa: B018
    with pytest.raises(ConfigError, match=re.escape("feature set name '../x' may not contain '/'")):
        get_dataset("borealtc").feature_set("../x")


def test_prepared_dir_refuses_a_dataset_name_that_leaves_the_work_directory(tmp_path):
    with pytest.raises(ConfigError, match=re.escape("dataset name '../../x' may not contain '/'")):
        prepared_dir(tmp_path, "../../x")
    with pytest.raises(ConfigError, match=re.escape("dataset name '..' may not be")):
        PreparedDataset.open("..", tmp_path)


# 2. only regular files are read


def make_directory(path: Path) -> None:
    path.mkdir()


def make_dangling_link(path: Path) -> None:
    path.symlink_to(path.parent / "nowhere.csv")


def make_link_loop(path: Path) -> None:
    path.symlink_to(path.name)  # a link to itself


def make_fifo(path: Path) -> None:
    os.mkfifo(path)


SPECIAL = [
    (make_directory, "a directory"),
    (make_dangling_link, "a dangling symbolic link"),
    (make_link_loop, "a symbolic-link loop"),
    (make_fifo, "a FIFO"),
]


@pytest.mark.parametrize(("make", "what"), SPECIAL, ids=[what for _, what in SPECIAL])
def test_a_data_file_that_is_not_a_regular_file_is_one_data_error(source, tmp_path, make, what):
    make(source / "ICE" / "pro_80.csv")
    with deadline(30):
        prepare_fails(
            source,
            tmp_path / "w",
            DataError,
            rf"^file {re.escape(str(source))}/ICE/pro_80\.csv, run 'ICE/80': not a regular file \({what}\)",
        )


def test_a_fifo_in_place_of_an_imu_file_does_not_block(source, tmp_path):
    path = source / "SNOW" / "imu_01.csv"
    path.unlink()
    os.mkfifo(path)
    with deadline(30):
        prepare_fails(
            source, tmp_path / "w", DataError, r"SNOW/imu_01\.csv, run 'SNOW/01': not a regular file \(a FIFO\)"
        )


def test_a_symbolic_link_to_a_regular_file_is_read(source, tmp_path):
    real = source / "ICE" / "pro_00.csv"
    moved = tmp_path / "elsewhere.csv"
    real.rename(moved)
    real.symlink_to(moved)
    result = prepare("borealtc", source=source, workdir=tmp_path / "w", progress=False)
    assert "ICE/pro_00.csv" in result.manifest["inputs"]


@pytest.mark.parametrize(("make", "what"), SPECIAL, ids=[what for _, what in SPECIAL])
def test_a_spec_stream_file_that_is_not_a_regular_file_is_one_data_error(tmp_path, make, what):
    logs = write_robot_logs(tmp_path / "logs", runs=2, seconds=5.0)
    path = logs / "wood" / "2024-05-02_1" / "imu.csv"
    path.unlink()
    make(path)
    spec = write_spec(tmp_path / "my_robot.yaml", robot_spec(source=logs))
    with deadline(30), pytest.raises(DataError, match=rf"imu\.csv.*: not a regular file \({what}\)"):
        prepare(spec=spec, workdir=tmp_path / "w", progress=False)


# 3. staging folders of a killed prepare


def dead_pid() -> int:
    process = subprocess.Popen([sys.executable, "-c", "pass"])
    process.wait()
    return process.pid


def test_prepare_removes_the_staging_folders_of_killed_runs(source, tmp_path):
    prepared = tmp_path / "w" / "prepared"
    pid = dead_pid()
    hour_ago = time.time() - 7200
    stale = [f".borealtc.{pid}.k1lled_a", f".borealtc.old.{pid}.k1lled_b", ".borealtc.0ldstyle"]
    kept = [
        f".borealtc.{os.getpid()}.running1",  # a live writer
        ".borealtc.youngone",  # no pid, recent: may belong to a running older surfclass
        f".demo.{pid}.otherset",  # another dataset's
    ]
    for name in stale + kept:
        (prepared / name / "content").mkdir(parents=True)
        (prepared / name / "content" / "view-pro.parquet").write_bytes(b"partial")
    os.utime(prepared / ".borealtc.0ldstyle", (hour_ago, hour_ago))
    prepare("borealtc", source=source, workdir=tmp_path / "w", progress=False)
    assert sorted(p.name for p in prepared.iterdir()) == sorted(["borealtc", *kept])
    (prepared / f".borealtc.{pid}.k1lled_c").mkdir()
    assert prepare("borealtc", source=source, workdir=tmp_path / "w", progress=False).status == "up-to-date"
    assert sorted(p.name for p in prepared.iterdir()) == sorted(["borealtc", *kept])


# 4. CSV headers and rows


def test_a_header_that_names_a_column_twice_is_refused(source, tmp_path):
    path = source / "ICE" / "pro_01.csv"
    frame = pd.read_csv(path)
    frame.insert(5, "curL", frame["curR"], allow_duplicates=True)
    frame.to_csv(path, index=False)
    assert path.read_text().splitlines()[0] == "time,curL,curR,velL,velR,curL"
    prepare_fails(
        source,
        tmp_path / "w",
        DataError,
        r"ICE/pro_01\.csv, run 'ICE/01', column 'curL': the header names this column twice \(fields 2 and 6\)",
    )


@pytest.mark.parametrize(("line", "row"), [(12, 10), (2, 0)])
def test_a_row_with_an_extra_field_names_its_file_line_and_row(source, tmp_path, line, row):
    path = source / "ASPHALT" / "pro_01.csv"
    lines = path.read_text().splitlines()
    lines[line - 1] += ",9.5"
    path.write_text("\n".join(lines) + "\n")
    prepare_fails(
        source,
        tmp_path / "w",
        DataError,
        rf"ASPHALT/pro_01\.csv, run 'ASPHALT/01', row {row}: line {line} of the file \(counting from 1, the header "
        r"is line 1\) has more fields than the 5 of the header",
    )


def test_a_quoted_line_break_does_not_shift_the_reported_line(tmp_path):
    logs = write_robot_logs(tmp_path / "logs", layout="mapping", runs=2, seconds=5.0)
    lines = (logs / "labels.csv").read_text().splitlines()
    lines[1] = 'run_00,"carpet\n(first run)"'  # a label cell with a quoted line break: line 2–3
    lines[3] += ",extra"  # record 3 = line 5 of the file
    (logs / "labels.csv").write_text("\n".join(lines) + "\n")
    spec = write_spec(tmp_path / "my_robot.yaml", robot_spec("mapping", logs))
    with pytest.raises(DataError, match=r"labels\.csv, row 2: line 5 of the file"):
        prepare(spec=spec, workdir=tmp_path / "w", progress=False)


def test_timestamps_in_errors_are_plain_numbers(source, tmp_path):
    path = source / "ICE" / "pro_00.csv"
    frame = pd.read_csv(path)
    frame.loc[5, "time"] = frame.loc[2, "time"]
    frame.to_csv(path, index=False)
    written = pd.read_csv(path)["time"]
    with pytest.raises(DataError) as error:
        prepare("borealtc", source=source, workdir=tmp_path / "w", progress=False)
    assert f"time goes backwards ({float(written[4])!r} then {float(written[5])!r})" in str(error.value)
    assert "np." not in str(error.value)


# 5. spec values out of range, text that is not UTF-8


def spec_fails(tmp_path: Path, spec: dict, error: type[Exception], message: str) -> None:
    path = write_spec(tmp_path / "my_robot.yaml", spec)
    with pytest.raises(error) as raised:
        load_spec(path)
    assert str(raised.value).startswith(f"{path}: {message}"), str(raised.value)


@pytest.mark.parametrize("level", [-1, -2, 2, 7])
def test_a_label_level_outside_the_pattern_folders_is_refused(tmp_path, level):
    spec = robot_spec()
    spec["label"]["level"] = level
    spec_fails(
        tmp_path,
        spec,
        ConfigError,
        "label.level: expected the index of a folder with a * in streams.motors.file '*/*/motors.csv': 0, 1; "
        f"got {level}",
    )


def test_a_label_level_needs_a_folder_that_varies(tmp_path):
    spec = robot_spec()
    for stream in spec["streams"].values():
        stream["file"] = "logs/" + stream["file"]
    spec_fails(
        tmp_path,
        spec,
        ConfigError,
        "label.level: expected the index of a folder with a * in streams.motors.file 'logs/*/*/motors.csv': 1, 2; "
        "got 0",
    )


def test_rates_are_bounded(tmp_path):
    spec = robot_spec()
    spec["views"]["grid"] = {"clock": "uniform", "rate": 1.0e9, "align": {"motors": "hold", "imu": "linear"}}
    spec_fails(tmp_path, spec, ConfigError, "views.grid.rate: expected a rate of at most 100000 Hz; got 1000000000.0")
    spec = robot_spec()
    spec["streams"]["motors"]["rate"] = 5e5
    spec_fails(tmp_path, spec, ConfigError, "streams.motors.rate: expected a rate of at most 100000 Hz; got 500000.0")


def test_a_uniform_view_with_too_many_rows_is_refused_before_it_is_built(tmp_path, monkeypatch):
    monkeypatch.setattr(spec_loader, "MAX_UNIFORM_ROWS", 1000)
    logs = write_robot_logs(tmp_path / "logs", runs=2, seconds=5.0)
    spec = robot_spec(source=logs)
    spec["views"]["grid"] = {"clock": "uniform", "rate": 1000.0, "align": {"motors": "hold", "imu": "linear"}}
    path = write_spec(tmp_path / "my_robot.yaml", spec)
    with pytest.raises(ConfigError, match=rf"^{re.escape(str(path))}: views\.grid\.rate: 1000 Hz would give .* rows"):
        prepare(spec=path, workdir=tmp_path / "w", progress=False)


def test_a_spec_file_that_is_not_utf8_is_one_data_error(tmp_path):
    path = write_spec(tmp_path / "my_robot.yaml", robot_spec())
    text = path.read_text().replace("title: Fixture robot", "title: Fixture robot é")
    path.write_bytes(text.encode("latin-1"))
    with pytest.raises(DataError, match=rf"^file {re.escape(str(path))}: is not UTF-8 text \(byte 0xe9 on line 2 "):
        load_spec(path)


@pytest.mark.parametrize("suffix", [".json", ".yaml"])
def test_a_params_file_that_is_not_utf8_is_one_data_error(tmp_path, suffix):
    path = tmp_path / f"params{suffix}"
    path.write_bytes('{"hidden_size": 64, "note": "café"}'.encode("latin-1"))
    with pytest.raises(DataError, match=rf"^file {re.escape(str(path))}: is not UTF-8 text \(byte 0xe9 on line 1"):
        read_mapping(path, "parameters", "expected a mapping")


def test_a_labels_json_that_is_not_utf8_is_one_data_error(tmp_path):
    export = export_table(bag_tables(4), 4)
    source = write_export(tmp_path / "src", [("r0", "1_Panele", "4W", export)])
    (source / "labels.json").write_bytes(b'{"r0": {"surface": "\xe9", "kinematics": "4W"}}')
    with pytest.raises(DataError, match=r"labels\.json: is not UTF-8 text"):
        prepare("kedzierski-4w", source=source, workdir=tmp_path / "w", progress=False)


# 6. stream rates of the built-in datasets


@pytest.mark.parametrize(("file", "rate", "measured"), [("pro_01.csv", "6.5", "0.0065"), ("imu_01.csv", "100", "0.1")])
def test_borealtc_times_in_ms_are_refused(source, tmp_path, file, rate, measured):
    path = source / "FLOORING" / file
    frame = pd.read_csv(path)
    frame["time"] *= 1000
    frame.to_csv(path, index=False)
    view = file[:3]
    prepare_fails(
        source,
        tmp_path / "w",
        DataError,
        rf"FLOORING/{file}, run 'FLOORING/01', column 'time': median time step .* s \({measured} Hz\) does not match "
        rf"the stream rate {rate} Hz declared for view '{view}' of dataset 'borealtc' \(tolerance 0\.5 to 2 times\)",
    )


def test_kedzierski_export_times_in_ms_are_refused(tmp_path):
    export = export_table(bag_tables(4), 4)
    export["Time"] *= 1000
    source = write_export(tmp_path / "src", [("r0", "1_Panele", "4W", export)])
    with pytest.raises(DataError, match=r"r0\.csv\.gz, run 'r0', column 'Time': median time step .* declared for view"):
        prepare("kedzierski-4w", source=source, workdir=tmp_path / "w", progress=False)


def test_kedzierski_bag_servo_times_in_ms_are_refused(tmp_path):
    tables = bag_tables(4)
    tables["Servo_data"]["Time"] *= 1000
    write_bag(tmp_path / "src" / "1_Panele" / "4W" / "1", tables)
    with pytest.raises(DataError, match=r"Servo_data\.csv, run '1_Panele_4W_1', column 'Time': median time step"):
        prepare("kedzierski-4w", source=tmp_path / "src", workdir=tmp_path / "w", progress=False)
