"""Kędzierski export on the real data: counts, the 100 Hz grid, recomputed power and side means."""

import json

import numpy as np
import pandas as pd
import pytest

from surfclass.datasets.store import PreparedDataset, dataset_info, prepare
from surfclass.errors import DataError

CLASSES = [
    "artificial_grass", "ceramic_tiles", "eva_foam_tiles", "foam_underlayment", "laminate_flooring",
    "linoleum", "long_carpet", "osb", "pvc_foamboard", "short_carpet",
]  # fmt: skip


@pytest.mark.parametrize(("fixture", "runs", "wheels"), [("kedzierski_4w", 349, 4), ("kedzierski_6w", 320, 6)])
def test_counts_classes_and_columns(request, fixture, runs, wheels):
    prepared = request.getfixturevalue(fixture)
    info = dataset_info(prepared)
    assert info["runs"] == runs and info["classes"] == CLASSES
    assert all(entry["runs"] >= 32 for entry in info["views"]["imu"]["classes"].values())
    view = prepared.view("imu")
    for spec in prepared.definition.feature_sets.values():
        assert view.array(spec.columns).shape[1] == len(spec.columns)
    assert f"wheel_load.{wheels}" in view.channels and f"wheel_load.{wheels + 1}" not in view.channels


def test_uniform_100hz_grid_per_run(kedzierski_4w):
    view = kedzierski_4w.view("imu")
    for start, stop in view.run_bounds[:20]:
        time = view.frame["time"].to_numpy()[start:stop]
        assert time[0] == 0.0
        np.testing.assert_allclose(np.diff(time), 0.01, atol=1e-9)


def test_power_and_side_means_recomputed_for_6w(kedzierski_6w):
    frame = kedzierski_6w.view("imu").frame
    load = frame[[f"wheel_load.{k}" for k in range(1, 7)]].to_numpy(np.float64)
    speed = frame[[f"wheel_angular_velocity.{k}" for k in range(1, 7)]].to_numpy(np.float64)
    power = frame[[f"estimated_power.{k}" for k in range(1, 7)]].to_numpy(np.float64)
    np.testing.assert_allclose(power, load * speed, rtol=1e-5, atol=1e-6)
    # 6W alternating sides: left 1, 3, 5 and right 2, 4, 6 (the export used the 4W grouping)
    np.testing.assert_allclose(frame["mean_power_left"], power[:, [0, 2, 4]].mean(axis=1), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(frame["mean_power_right"], power[:, [1, 3, 5]].mean(axis=1), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(
        frame["robot_omega"], speed[:, [1, 3, 5]].mean(axis=1) - speed[:, [0, 2, 4]].mean(axis=1), atol=1e-5
    )


def test_grid_matches_a_slow_reference_interpolation(kedzierski_4w, data_root):
    name = kedzierski_4w.manifest["runs"][0]["name"]
    raw = pd.read_csv(data_root / "kedzierski" / "csv" / f"{name}.csv.gz")
    time = (raw["Time"] - raw["Time"].iloc[0]).tolist()
    loads = raw[[f"Load_{k}" for k in range(1, 5)]].to_numpy().tolist()
    samples: dict[float, float] = {}  # servo samples: rows where any load changes; a repeated time keeps the last
    for i, (t, row) in enumerate(zip(time, loads, strict=True)):
        if i == 0 or row != loads[i - 1]:
            samples[t] = row[0]
    points = sorted(samples.items())
    view = kedzierski_4w.view("imu")
    start, _ = view.run_bounds[0]
    got = view.frame["wheel_load.1"].to_numpy()[start : start + 300]
    for k, value in enumerate(got):
        g = k / 100
        j = max(i for i, (t, _) in enumerate(points) if t <= g)
        if j + 1 < len(points):
            (t0, v0), (t1, v1) = points[j], points[j + 1]
            expected = v0 + (v1 - v0) * (g - t0) / (t1 - t0)
        else:
            expected = points[j][1]
        assert value == pytest.approx(expected, abs=1e-6), f"grid row {k}"


def write_export(root, runs):
    (root / "csv").mkdir(parents=True)
    labels = {}
    for name, surface, frame in runs:
        labels[name] = {"surface": surface, "kinematics": "4W"}
        frame.to_csv(root / "csv" / f"{name}.csv.gz", index=False)
    (root / "labels.json").write_text(json.dumps(labels))
    return root


def export_frame(rows=400, seed=0):
    rng = np.random.default_rng(seed)
    time = np.cumsum(rng.uniform(0.001, 0.005, rows))
    time[5] = time[4]  # a repeated timestamp, as the export has
    frame = {"Time": time - time[0]}
    for axis in "xyz":
        frame[f"linear_acceleration.{axis}"] = rng.normal(size=rows)
    for axis in "xyz":
        frame[f"angular_velocity.{axis}"] = rng.normal(size=rows)
    held = np.repeat(rng.uniform(0, 0.3, (rows // 10 + 1, 4)), 10, axis=0)[:rows]
    for k in range(4):
        frame[f"Load_{k + 1}"] = held[:, k]
        frame[f"AngVel_{k + 1}"] = held[:, k] * 20
        frame[f"Power_{k + 1}"] = held[:, k] ** 2 * 20
    frame["mean_power_left"] = 0.0
    frame["mean_power_right"] = 0.0
    return pd.DataFrame(frame)


def test_export_layout_errors(tmp_path):
    source = write_export(tmp_path / "a", [(f"r{i}", f"{i % 10 + 1}_x", export_frame()) for i in range(2)])
    with pytest.raises(DataError, match=r"labels\.json, run 'r0': unknown surface '1_x'"):
        prepare("kedzierski-4w", source=source, workdir=tmp_path / "w", progress=False)
    source = write_export(tmp_path / "b", [("r0", "1_Panele", export_frame())])
    (source / "csv" / "r0.csv.gz").unlink()
    with pytest.raises(DataError, match="run 'r0': run file is missing"):
        prepare("kedzierski-4w", source=source, workdir=tmp_path / "w", progress=False)


def test_export_with_polish_english_and_snake_names(tmp_path):
    runs = [
        ("a", "1_Panele", export_frame(seed=1)),
        ("b", "Laminate flooring", export_frame(seed=2)),
        ("c", "OSB", export_frame(seed=3)),
        ("d", "osb", export_frame(seed=4)),
    ]
    source = write_export(tmp_path / "src", runs)
    result = prepare("kedzierski-4w", source=source, workdir=tmp_path / "w", progress=False)
    assert [r["label"] for r in result.manifest["runs"]] == ["laminate_flooring", "laminate_flooring", "osb", "osb"]
    view = PreparedDataset(result.path).view("imu")
    assert np.isfinite(view.array(view.channels)).all()
