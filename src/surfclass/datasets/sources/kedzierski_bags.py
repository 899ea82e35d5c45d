"""Kędzierski et al. from bagpy CSVs (`<surface>/<4W|6W>/<bag>/<topic>.csv`), and the loader for both layouts.

`KedzierskiLoader` (key `kedzierski`) serves `kedzierski-4w` and `kedzierski-6w` from either source layout,
chosen per source folder: `labels.json` → the authors' processed export (`KedzierskiExportLoader`); else
`<surface>/<kinematics>/<bag>/` folders → the bagpy CSVs of each recorded bag, processed here. A
`<surface>/<kinematics>/<bag>.bag` without such a folder beside it is read directly with the optional
`rosbags` package (extra `rosbag`) into the same four tables. Every top-level folder must be a known
surface name (Polish folder, display or class name, any case); only `<kinematics>` folders of the
definition's kinematics are read. Run name = `<surface folder>_<kinematics>_<bag>`.

Processing of one bag (docs/DATASETS.md §3.5, with the §3.8 index-alignment quirk fixed):
1. IMU rows are joined to `imu-time_ref.csv` on `header.seq` (an explicit join, not by position); rows
   without a time reference are dropped, time references without an IMU row are ignored.
2. Servo rows are kept within the bag-time range [t_min, t_max] of the kept IMU rows.
3. wheel_load.k = |Amper_k| / 100, wheel_angular_velocity.k = |AngVelocity_k|, k in sub-message order.
4. IMU time τ = time reference (sensor clock) minus its minimum; servo time = bag `Time` − t_min.
5. ⌊0.1·N⌋ of the N IMU rows are trimmed at each end, time restarts at 0 and linear_acceleration.z is
   centred on its mean over the trimmed rows.
6. The run is put on the uniform grid of the `imu` view (100 Hz), the export path's schema: IMU columns
   linearly interpolated from the IMU rows; servo columns linearly interpolated from the servo samples
   straight onto the grid, ends held (§3.5 interpolates them onto τ first: going through τ would only
   add a second, smoothing interpolation step).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from surfclass.datasets.base import RunSource, check_table, read_csv, require_regular_file
from surfclass.datasets.definition import DatasetDefinition
from surfclass.datasets.sources.kedzierski import (
    IMU_COLUMNS,
    KedzierskiExportLoader,
    check_source_rate,
    derive_wheel_features,
    surface_lookup,
    wheel_plan,
)
from surfclass.errors import ConfigError, DataError
from surfclass.features.align import linear, uniform_grid
from surfclass.features.plan import InputPlan

IMU = "imu-data"
TIME_REF = "imu-time_ref"
LOAD = "Servo_data"
SPEED = "wheel_feedback"
TOPICS = (IMU, TIME_REF, LOAD, SPEED)  # bagpy file stems of /imu/data, /imu/time_ref, /Servo_data, /wheel_feedback
SERVO_FIELDS = {LOAD: "Amper", SPEED: "AngVelocity"}
ROS_TOPICS = {"/imu/data": IMU, "/imu/time_ref": TIME_REF, "/Servo_data": LOAD, "/wheel_feedback": SPEED}
BAG = "bag"  # RunSource.files key of a run read from a .bag file
KINEMATICS_FOLDER = re.compile(r"^\d+W$")
ELEMENT_BREAK = re.compile(r",\s+(?=[A-Za-z_]\w*\s*:)")  # ", " before the first `Field:` of the next sub-message
TRIM_FRACTION = 0.1
ROW = "_row"  # row number: lets check_table validate a table whose row order does not matter
LAYOUTS = (
    "expected either the processed export (labels.json beside csv/<run>.csv.gz) or bagpy CSV folders "
    "<surface>/<4W|6W>/<bag>/ holding " + ", ".join(f"{t}.csv" for t in TOPICS) + " (or <bag>.bag files there, "
    "read with the optional rosbags package)"
)


def parse_values_cell(cell: object, field: str) -> list[float]:
    """The numeric `field` of each sub-message in a bagpy `values` cell, in list order.

    A cell is the Python list text of ROS messages, each rendered as `Field: value` lines, e.g.
    `[ID: 1\\nAmper: -3.5, ID: 2\\nAmper: 4.0]`; only top-level (unindented) fields are read.
    Raises ValueError describing the problem; the caller names the file and row.
    """
    if not isinstance(cell, str) or not cell.strip():
        raise ValueError("empty values cell")
    text = cell.strip()
    if len(text) < 2 or text[0] != "[" or text[-1] != "]":
        raise ValueError(f"values cell is not a [...] list: {text[:60]!r}")
    body = text[1:-1].strip()
    if not body:
        return []
    pattern = re.compile(rf"^{re.escape(field)}[ \t]*:[ \t]*(.*?)[ \t\r]*$", re.MULTILINE)
    values = []
    for number, element in enumerate(ELEMENT_BREAK.split(body), start=1):
        found = pattern.findall(element)
        if len(found) != 1:
            count = "no" if not found else f"{len(found)}"
            raise ValueError(f"sub-message {number} has {count} {field!r} fields: {element[:60]!r}")
        try:
            value = float(found[0])
        except ValueError:
            raise ValueError(f"sub-message {number}: {field} {found[0]!r} is not a number") from None
        if not np.isfinite(value):
            raise ValueError(f"sub-message {number}: {field} is {found[0]!r} (not finite)")
        values.append(value)
    return values


def servo_table(frame: pd.DataFrame, *, file: Path, run: str, field: str, wheels: int) -> tuple[NDArray, NDArray]:
    """Bag time and |field| per wheel of a servo topic table; a repeated time keeps its last message."""
    time = check_table(frame, file=file, run=run, columns=[], time_column="Time", repeated_times=True)["Time"]
    if "values" not in frame.columns:
        raise DataError(
            f"missing column 'values'; found {', '.join(map(str, frame.columns))}", file=file, run=run, column="values"
        )
    rows = []
    for row, cell in enumerate(frame["values"]):
        try:
            values = parse_values_cell(cell, field)
        except ValueError as exc:
            raise DataError(str(exc), file=file, run=run, column="values", row=row) from None
        if len(values) != wheels:
            raise DataError(
                f"holds {len(values)} sub-messages; expected {wheels}, one per wheel",
                file=file,
                run=run,
                column="values",
                row=row,
            )
        rows.append(values)
    time = time.to_numpy()
    last = np.r_[time[1:] != time[:-1], True]
    return time[last], np.abs(np.asarray(rows, dtype=np.float64).reshape(len(time), wheels))[last]


def process_bag(
    tables: dict[str, pd.DataFrame], files: dict[str, Path], definition: DatasetDefinition, run: str
) -> pd.DataFrame:
    """One bag's topic tables (bagpy columns) → the `imu` view table of the export path (see module doc)."""
    wheels = definition.loader_options["wheels"]
    imu = check_table(
        tables[IMU],
        file=files[IMU],
        run=run,
        columns=["header.seq", *IMU_COLUMNS],
        time_column="Time",
        repeated_times=True,
    )
    ref = check_table(  # rows in any order: only header.seq pairs a time reference with its IMU message
        tables[TIME_REF].assign(**{ROW: np.arange(len(tables[TIME_REF]))}),
        file=files[TIME_REF],
        run=run,
        columns=["header.seq", "time_ref.secs", "time_ref.nsecs"],
        time_column=ROW,
    )
    for topic, table in ((IMU, imu), (TIME_REF, ref)):
        repeated = table["header.seq"].duplicated()
        if repeated.any():
            row = int(np.flatnonzero(repeated)[0])
            raise DataError(
                f"header.seq {table['header.seq'].iloc[row]:.0f} occurs twice",
                file=files[topic],
                run=run,
                column="header.seq",
                row=row,
            )
    position = pd.Index(ref["header.seq"]).get_indexer(imu["header.seq"])
    kept = position >= 0
    if kept.sum() < 2:
        raise DataError(
            f"{kept.sum()} IMU message(s) have a time reference (header.seq found in {TIME_REF}.csv); need 2",
            file=files[IMU],
            run=run,
        )
    imu, position = imu[kept].reset_index(drop=True), position[kept]
    secs = ref["time_ref.secs"].to_numpy()[position]
    tau = (secs - secs.min()) + ref["time_ref.nsecs"].to_numpy()[position] * 1e-9
    tau -= tau.min()
    backwards = np.flatnonzero(np.diff(tau) <= 0)
    if len(backwards):
        seq = imu["header.seq"].iloc[backwards[0] + 1]
        raise DataError(
            f"time reference of header.seq {seq:.0f} is not after that of the IMU message before it",
            file=files[TIME_REF],
            run=run,
            column="time_ref.secs",
            row=int(position[backwards[0] + 1]),
        )
    check_source_rate(tau, definition, file=files[TIME_REF], run=run, column="time_ref.secs")
    bag_time = imu["Time"].to_numpy()
    t_min, t_max = bag_time.min(), bag_time.max()

    servo = {}
    for topic, field in SERVO_FIELDS.items():
        time, values = servo_table(tables[topic], file=files[topic], run=run, field=field, wheels=wheels)
        check_source_rate(time, definition, file=files[topic], run=run, column="Time")
        inside = (time >= t_min) & (time <= t_max)
        if not inside.any():
            raise DataError(
                f"no message within the IMU messages' bag-time range [{t_min:.3f}, {t_max:.3f}] s",
                file=files[topic],
                run=run,
                column="Time",
            )
        servo[topic] = (time[inside] - t_min, values[inside])

    trim = int(len(tau) * TRIM_FRACTION)
    stop = len(tau) - trim
    start_time = tau[trim]
    time = tau[trim:stop] - start_time
    rate = definition.views["imu"].rate
    grid_time = uniform_grid(time[-1], rate)
    if len(grid_time) < 2:
        raise DataError(
            f"run is shorter than one sample at {rate:g} Hz after trimming {trim} IMU rows at each end",
            file=files[IMU],
            run=run,
        )
    motion = imu[IMU_COLUMNS].to_numpy()[trim:stop].copy()
    z = IMU_COLUMNS.index("linear_acceleration.z")
    motion[:, z] -= motion[:, z].mean()
    grid = {"time": grid_time}
    grid.update(zip(IMU_COLUMNS, linear(time, motion, grid_time).T, strict=True))
    for topic, prefix in ((LOAD, "wheel_load"), (SPEED, "wheel_angular_velocity")):
        servo_time, values = servo[topic]
        if topic == LOAD:
            values = values / 100.0  # Amper is a percentage of the maximum load
        columns = [f"{prefix}.{k}" for k in range(1, wheels + 1)]
        grid.update(zip(columns, linear(servo_time - start_time, values, grid_time).T, strict=True))
    frame = pd.DataFrame(grid)
    return pd.concat([frame, pd.DataFrame(derive_wheel_features(frame, definition))], axis=1)


def rosbags_highlevel() -> Any:
    """The `rosbags.highlevel` module, imported on first use; if missing, the error says how to install it."""
    try:
        from rosbags import highlevel
    except ImportError:
        raise ConfigError(
            "reading .bag files needs the optional dependency rosbags: pip install 'surfclass[rosbag]' "
            "(or convert the bags to CSV folders with bagpy)"
        ) from None
    return highlevel


def values_text(elements: Any) -> str:
    """A list of sub-messages as bagpy writes it: each element's scalar fields as `Field: value` lines."""
    rendered = []
    for element in elements:
        names = [name for name in element.__dataclass_fields__ if not name.startswith("__")]
        scalars = {name: getattr(element, name) for name in names}
        rendered.append("\n".join(f"{k}: {v}" for k, v in scalars.items() if isinstance(v, int | float | str)))
    return "[" + ", ".join(rendered) + "]"


ROW_BUILDERS: dict[str, Callable[[float, Any], dict[str, Any]]] = {
    IMU: lambda time, m: {
        "Time": time,
        "header.seq": m.header.seq,
        **{f"linear_acceleration.{a}": getattr(m.linear_acceleration, a) for a in "xyz"},
        **{f"angular_velocity.{a}": getattr(m.angular_velocity, a) for a in "xyz"},
    },
    TIME_REF: lambda time, m: {
        "Time": time,
        "header.seq": m.header.seq,
        "time_ref.secs": m.time_ref.sec,
        "time_ref.nsecs": m.time_ref.nanosec,
    },
    LOAD: lambda time, m: {"Time": time, "values": values_text(m.values)},
    SPEED: lambda time, m: {"Time": time, "values": values_text(m.values)},
}


def read_rosbag(path: Path, run: str) -> dict[str, pd.DataFrame]:
    """The four topic tables of a ROS 1 bag with bagpy's columns (only those `process_bag` reads).

    `Time` is the record time in seconds; message types are taken from the bag's own definitions.
    """
    highlevel = rosbags_highlevel()
    rows: dict[str, list[dict[str, Any]]] = {stem: [] for stem in TOPICS}
    try:
        with highlevel.AnyReader([path]) as reader:
            connections = [c for c in reader.connections if c.topic in ROS_TOPICS]
            missing = sorted(set(ROS_TOPICS) - {c.topic for c in connections})
            if missing:
                raise DataError(f"bag has no topic(s) {', '.join(missing)}", file=path, run=run)
            for connection, timestamp, raw in reader.messages(connections=connections):
                stem = ROS_TOPICS[connection.topic]
                message = reader.deserialize(raw, connection.msgtype)
                try:
                    rows[stem].append(ROW_BUILDERS[stem](timestamp * 1e-9, message))
                except AttributeError as exc:
                    raise DataError(
                        f"{connection.topic} message ({connection.msgtype}) lacks a field bagpy would write ({exc})",
                        file=path,
                        run=run,
                    ) from None
    except highlevel.AnyReaderError as exc:
        raise DataError(f"cannot be read as a ROS bag ({exc})", file=path, run=run) from None
    return {stem: pd.DataFrame(rows[stem]) for stem in TOPICS}


def has_bag_folders(source: Path) -> bool:
    """Whether `source` looks like the bagpy layout: some `<surface>/<n>W/` folder."""
    return any(
        kinematics.is_dir() and KINEMATICS_FOLDER.match(kinematics.name)
        for surface in source.iterdir()
        if surface.is_dir() and not surface.name.startswith(".")
        for kinematics in surface.iterdir()
    )


class KedzierskiBagLoader:
    """Loader for one kinematics (4W or 6W) of the bagpy CSV folders (or `.bag` files, read with rosbags)."""

    def index_files(self, definition: DatasetDefinition, source: Path) -> list[Path]:
        return []

    def discover(self, definition: DatasetDefinition, source: Path) -> list[RunSource]:
        lookup = surface_lookup(definition)
        kinematics = definition.loader_options["kinematics"]
        runs = []
        for surface in sorted(p for p in source.iterdir() if p.is_dir() and not p.name.startswith(".")):
            label = lookup.get(surface.name.lower())
            if label is None:
                raise DataError(
                    f"unknown surface folder {surface.name!r}; expected one of {', '.join(sorted(lookup))}",
                    file=surface,
                )
            folder = surface / kinematics
            if not folder.is_dir():
                continue
            entries = [p for p in folder.iterdir() if not p.name.startswith(".")]
            folders = {p.name: p for p in entries if p.is_dir()}
            bag_files = {p.stem: p for p in entries if p.is_file() and p.suffix == ".bag" and p.stem not in folders}
            for bag in sorted({**folders, **bag_files}):
                name = f"{surface.name}_{kinematics}_{bag}"
                if bag in bag_files:
                    runs.append(RunSource(name=name, label=label, files={BAG: bag_files[bag]}))
                    continue
                files = {topic: folders[bag] / f"{topic}.csv" for topic in TOPICS}
                for path in files.values():
                    require_regular_file(path, name, missing=f"topic CSV {path.name} is missing")
                runs.append(RunSource(name=name, label=label, files=files))
        if not runs:
            raise DataError(f"no {kinematics} bags (<surface>/{kinematics}/<bag>/ or <bag>.bag)", file=source)
        if any(BAG in run.files for run in runs):
            rosbags_highlevel()  # fail before hashing the bags
        return runs

    def load_run(
        self, definition: DatasetDefinition, run: RunSource, options: dict[str, Any]
    ) -> dict[str, pd.DataFrame]:
        if BAG in run.files:
            tables = read_rosbag(run.files[BAG], run.name)
            files = dict.fromkeys(TOPICS, run.files[BAG])
        else:
            tables = {topic: read_csv(run.files[topic], run.name) for topic in TOPICS}
            files = run.files
        return {"imu": process_bag(tables, files, definition, run.name)}


class KedzierskiLoader:
    """Kędzierski 4W or 6W from either source layout, chosen per source folder (module doc)."""

    def __init__(self) -> None:
        self.export = KedzierskiExportLoader()
        self.bags = KedzierskiBagLoader()

    def _layout(self, source: Path) -> KedzierskiExportLoader | KedzierskiBagLoader:
        if (source / "labels.json").is_file():
            return self.export
        if has_bag_folders(source):
            return self.bags
        raise DataError(f"no Kędzierski data found; {LAYOUTS}", file=source)

    def index_files(self, definition: DatasetDefinition, source: Path) -> list[Path]:
        return self._layout(source).index_files(definition, source)

    def discover(self, definition: DatasetDefinition, source: Path) -> list[RunSource]:
        return self._layout(source).discover(definition, source)

    def load_run(
        self, definition: DatasetDefinition, run: RunSource, options: dict[str, Any]
    ) -> dict[str, pd.DataFrame]:
        loader = self.export if set(run.files) == {"imu"} else self.bags  # the export's one file per run
        return loader.load_run(definition, run, options)

    def input_plan(
        self, definition: DatasetDefinition, view: str, features: tuple[str, ...], options: dict[str, Any]
    ) -> InputPlan:
        """`wheel_plan`: both layouts give the same 100 Hz grid."""
        return wheel_plan(definition, view, features)
