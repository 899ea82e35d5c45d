"""Synthetic Kędzierski bags as bagpy CSVs (docs/DATASETS.md §3.4, §3.10), and the same run as a processed export.

A bag: `/imu/data` at ~100 Hz with header.seq, `/imu/time_ref` on the sensor clock (other epoch, slight drift;
a few IMU messages have no time reference and one time reference has no IMU message), `/Servo_data` and
`/wheel_feedback` at ~20.8 Hz with `values` cells in bagpy's list-of-messages text, signed Amper/AngVelocity.
`write_rosbag` writes the same tables as a ROS 1 bag with rosbags' own writer (needs the `rosbag` extra).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np
import pandas as pd

from surfclass.datasets.sources.kedzierski import IMU_COLUMNS
from surfclass.datasets.sources.kedzierski_bags import parse_values_cell

BAG_EPOCH = 1_689_260_000.0  # bag record time (s) of the first IMU message's true sample time
SENSOR_EPOCH_NS = 52_123_456_789_000  # sensor clock (ns) of the same instant
SERVO_PERIOD = 1 / 20.8
SERVO_STREAMS = (("Servo_data", "Amper", "Load", 100.0), ("wheel_feedback", "AngVelocity", "AngVel", 1.0))


def values_cell(elements: Iterable[dict[str, object]]) -> str:
    """bagpy's text of a list of ROS messages: `[Field: value⏎Field: value, Field: value⏎…]`."""
    return "[" + ", ".join("\n".join(f"{key}: {value}" for key, value in e.items()) for e in elements) + "]"


def stamp(time: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Float seconds → ROS (secs, nsecs)."""
    seconds = np.floor(time)
    return seconds.astype(np.int64), np.round((time - seconds) * 1e9).astype(np.int64)


def servo_signals(time: np.ndarray, wheels: int) -> tuple[np.ndarray, np.ndarray]:
    """Signed Amper (% of max load) and AngVelocity per wheel: smooth, right-hand wheels negative."""
    phase = 2 * np.pi * 0.7 * time[:, None] + np.arange(wheels)[None, :]
    sign = np.where(np.arange(wheels) % 2 == 1, -1.0, 1.0)
    return sign * (20 + 8 * np.sin(phase)), sign * (3 + np.cos(phase))


def bag_tables(
    wheels: int = 4,
    seconds: float = 4.0,
    seed: int = 0,
    *,
    imu_period: float = 0.0100033,
    latency_jitter: float = 0.002,
    clock_drift: float = 2e-5,
    missing_refs: tuple[int, ...] = (5, 6, 57, 200),
    orphan_refs: int = 1,
) -> dict[str, pd.DataFrame]:
    """The four bagpy topic tables of one bag, keyed by file stem.

    IMU message i is sampled at s_i = i·imu_period; it is recorded at BAG_EPOCH + s_i + latency and its time
    reference reads SENSOR_EPOCH + s_i·(1 + clock_drift). `missing_refs` (message indices) have no time
    reference; the first `orphan_refs` messages have a time reference but are absent from imu-data.
    """
    rng = np.random.default_rng(seed)
    n = int(seconds / imu_period) + orphan_refs
    sample = np.arange(n) * imu_period
    seq = 4000 + np.arange(n)
    bag_time = BAG_EPOCH + sample + 0.003 + rng.uniform(0, latency_jitter, n)
    motion = rng.normal(0, 0.3, (n, 6)) + np.sin(2 * np.pi * 1.3 * sample)[:, None]
    motion[:, 2] += 9.81
    stamp_secs, stamp_nsecs = stamp(bag_time - 0.001)
    imu = {"Time": bag_time, "header.seq": seq, "header.stamp.secs": stamp_secs, "header.stamp.nsecs": stamp_nsecs}
    imu["header.frame_id"] = "imu_link"
    imu.update({f"orientation.{a}": 0.0 if a != "w" else 1.0 for a in "xyzw"})
    imu.update({f"orientation_covariance_{i}": 0.0 for i in range(9)})
    imu.update({f"angular_velocity.{a}": motion[:, 3 + i] for i, a in enumerate("xyz")})
    imu.update({f"angular_velocity_covariance_{i}": 0.0 for i in range(9)})
    imu.update({f"linear_acceleration.{a}": motion[:, i] for i, a in enumerate("xyz")})
    imu.update({f"linear_acceleration_covariance_{i}": 0.0 for i in range(9)})
    sensor_ns = SENSOR_EPOCH_NS + np.round(sample * (1 + clock_drift) * 1e9).astype(np.int64)
    ref = {
        "Time": bag_time + 0.0002,
        "header.seq": seq,
        "header.stamp.secs": stamp_secs,
        "header.stamp.nsecs": stamp_nsecs,
        "header.frame_id": "imu_link",
        "time_ref.secs": sensor_ns // 1_000_000_000,
        "time_ref.nsecs": sensor_ns % 1_000_000_000,
        "source": "imu",
    }
    has_ref = np.ones(n, dtype=bool)
    has_ref[[i for i in missing_refs if i < n]] = False
    tables = {
        "imu-data": pd.DataFrame(imu).iloc[orphan_refs:].reset_index(drop=True),
        "imu-time_ref": pd.DataFrame(ref)[has_ref].reset_index(drop=True),
    }
    servo_time = np.arange(-0.04, sample[-1] + 0.06, SERVO_PERIOD)  # starts and ends outside the IMU range
    amper, velocity = servo_signals(servo_time, wheels)
    tables["Servo_data"] = pd.DataFrame(
        {
            "Time": BAG_EPOCH + servo_time + 0.004,
            "values": [
                values_cell({"ID": k + 1, "Voltage": 12.1, "Amper": float(a)} for k, a in enumerate(row))
                for row in np.round(amper, 4)
            ],
        }
    )
    tables["wheel_feedback"] = pd.DataFrame(
        {
            "Time": BAG_EPOCH + servo_time + 0.006,
            "values": [
                values_cell({"ID": k + 1, "AngVelocity": float(w)} for k, w in enumerate(row))
                for row in np.round(velocity, 4)
            ],
        }
    )
    return tables


def write_bag(folder: Path, tables: dict[str, pd.DataFrame]) -> Path:
    """Write one bag's tables as `<folder>/<stem>.csv`, the way bagpy does (quoted multi-line cells)."""
    folder.mkdir(parents=True, exist_ok=True)
    for stem, frame in tables.items():
        frame.to_csv(folder / f"{stem}.csv", index=False)
    return folder


def write_bag_tree(
    root: Path,
    surfaces: Iterable[str] = ("1_Panele", "OSB", "short_carpet"),
    kinematics: Iterable[str] = ("4W", "6W"),
    bags: int = 2,
    seconds: float = 4.0,
) -> Path:
    """`<root>/<surface>/<kinematics>/<n>/` with the four bagpy CSVs, bags numbered 1..bags."""
    seed = 0
    for surface in surfaces:
        for kin in kinematics:
            for bag in range(1, bags + 1):
                seed += 1
                write_bag(root / surface / kin / str(bag), bag_tables(int(kin[:-1]), seconds, seed))
    return root


def export_table(tables: dict[str, pd.DataFrame], wheels: int) -> pd.DataFrame:
    """The processed-export form of a bag (§3.9): IMU and servo rows outer-merged on bag time, forward-filled.

    Built from the IMU messages that have a time reference, cut at the bag-path trim bounds (IMU rows
    ⌊0.1·N⌋ and N − 1 − ⌊0.1·N⌋), Time from 0, acc-z centred on the mean over the merged rows, as the
    export's pipeline centred it; columns Time, IMU, Load_k, AngVel_k, Power_k, mean_power_left/right.
    """
    imu = tables["imu-data"]
    imu = imu[imu["header.seq"].isin(tables["imu-time_ref"]["header.seq"])].reset_index(drop=True)
    parts = [imu[["Time", *IMU_COLUMNS]]]
    for stem, field, prefix, scale in SERVO_STREAMS:
        values = [parse_values_cell(cell, field) for cell in tables[stem]["values"]]
        servo = pd.DataFrame(np.abs(values) / scale, columns=[f"{prefix}_{k}" for k in range(1, wheels + 1)])
        servo.insert(0, "Time", tables[stem]["Time"])
        parts.append(servo)
    merged = parts[0]
    for part in parts[1:]:
        merged = merged.merge(part, on="Time", how="outer")
    merged = merged.sort_values("Time", kind="stable").ffill().reset_index(drop=True)
    trim = len(imu) // 10
    start, stop = imu["Time"].iloc[trim], imu["Time"].iloc[len(imu) - 1 - trim]
    merged = merged[(merged["Time"] >= start) & (merged["Time"] <= stop)].reset_index(drop=True)
    merged["Time"] -= start
    merged["linear_acceleration.z"] -= merged["linear_acceleration.z"].mean()
    for k in range(1, wheels + 1):
        merged[f"Power_{k}"] = merged[f"Load_{k}"] * merged[f"AngVel_{k}"]
    merged["mean_power_left"] = merged[["Power_1", "Power_4"]].mean(axis=1)  # the export's 4W grouping
    merged["mean_power_right"] = merged[["Power_2", "Power_3"]].mean(axis=1)
    return merged


def write_export(root: Path, runs: Iterable[tuple[str, str, str, pd.DataFrame]]) -> Path:
    """`<root>/labels.json` + `<root>/csv/<run>.csv.gz` for (run name, surface folder, kinematics, table)."""
    (root / "csv").mkdir(parents=True, exist_ok=True)
    labels = {}
    for name, surface, kinematics, frame in runs:
        labels[name] = {"surface": surface, "kinematics": kinematics}
        frame.to_csv(root / "csv" / f"{name}.csv.gz", index=False)
    (root / "labels.json").write_text(json.dumps(labels))
    return root


SERVO_MESSAGES = {  # assumed definitions of the custom servo messages (their real fields are UNVERIFIED, §3.4)
    "kin_odom_msg/msg/Servo": "uint8 ID\nfloat64 Voltage\nfloat64 Amper",
    "kin_odom_msg/msg/Measurements": "kin_odom_msg/Servo[] values",
    "kin_odom_msg/msg/Wheel": "uint8 ID\nfloat64 AngVelocity",
    "kin_odom_msg/msg/VelocityWheel": "kin_odom_msg/Wheel[] values",
}


def write_rosbag(path: Path, tables: dict[str, pd.DataFrame], topics: Iterable[str] | None = None) -> Path:
    """Write the four tables as a ROS 1 bag with rosbags' own writer (record time = `Time`), `topics` only if given."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    for name, text in SERVO_MESSAGES.items():
        store.register(get_types_from_msg(text, name))
    t = store.types
    header, stamp_type = t["std_msgs/msg/Header"], t["builtin_interfaces/msg/Time"]
    vector = t["geometry_msgs/msg/Vector3"]

    def imu_message(row: pd.Series) -> object:
        zeros = np.zeros(9)
        return t["sensor_msgs/msg/Imu"](
            header=header(seq=int(row["header.seq"]), stamp=stamp_type(sec=0, nanosec=0), frame_id="imu_link"),
            orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            orientation_covariance=zeros,
            angular_velocity=vector(*(row[f"angular_velocity.{a}"] for a in "xyz")),
            angular_velocity_covariance=zeros,
            linear_acceleration=vector(*(row[f"linear_acceleration.{a}"] for a in "xyz")),
            linear_acceleration_covariance=zeros,
        )

    def time_ref_message(row: pd.Series) -> object:
        return t["sensor_msgs/msg/TimeReference"](
            header=header(seq=int(row["header.seq"]), stamp=stamp_type(sec=0, nanosec=0), frame_id="imu_link"),
            time_ref=stamp_type(sec=int(row["time_ref.secs"]), nanosec=int(row["time_ref.nsecs"])),
            source="imu",
        )

    def servo_message(element: str, fields: tuple[str, ...], kind: str) -> Callable[[pd.Series], object]:
        def build(row: pd.Series) -> object:
            columns = [parse_values_cell(row["values"], field) for field in fields]
            values = [t[element](int(v[0]), *v[1:]) for v in zip(*columns, strict=True)]
            return t[kind](values=values)

        return build

    streams = {
        "/imu/data": ("imu-data", "sensor_msgs/msg/Imu", imu_message),
        "/imu/time_ref": ("imu-time_ref", "sensor_msgs/msg/TimeReference", time_ref_message),
        "/Servo_data": (
            "Servo_data",
            "kin_odom_msg/msg/Measurements",
            servo_message("kin_odom_msg/msg/Servo", ("ID", "Voltage", "Amper"), "kin_odom_msg/msg/Measurements"),
        ),
        "/wheel_feedback": (
            "wheel_feedback",
            "kin_odom_msg/msg/VelocityWheel",
            servo_message("kin_odom_msg/msg/Wheel", ("ID", "AngVelocity"), "kin_odom_msg/msg/VelocityWheel"),
        ),
    }
    messages = []
    path.parent.mkdir(parents=True, exist_ok=True)
    with Writer(path) as writer:
        for topic, (stem, kind, build) in streams.items():
            if topics is not None and topic not in topics:
                continue
            connection = writer.add_connection(topic, kind, typestore=store)
            for _, row in tables[stem].iterrows():
                data = store.serialize_ros1(build(row), kind)
                messages.append((round(row["Time"] * 1e9), connection, data))
        for timestamp, connection, data in sorted(messages, key=lambda m: m[0]):
            writer.write(connection, timestamp, data)
    return path
