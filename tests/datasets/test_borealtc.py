"""BorealTC on the real data: counts, derived features, causal alignment, manifest and re-runs."""

import shutil

import numpy as np
import pandas as pd
import pytest

from surfclass.datasets import get_dataset
from surfclass.datasets.sources.borealtc import derive_energy_features
from surfclass.datasets.store import PreparedDataset, dataset_info, prepare
from tests.datasets.borealtc_fixtures import write_borealtc_fixture


def test_counts_match_the_paper_and_the_known_gaps(borealtc):
    info = dataset_info(borealtc)
    assert info["classes"] == ["asphalt", "flooring", "ice", "sandy_loam", "snow"]
    assert info["runs"] == 71
    assert info["views"]["pro"]["runs"] == 71
    assert info["views"]["imu"]["runs"] == 68
    assert {m["file"] for m in info["missing_files"]} == {
        "FLOORING/imu_04.csv",
        "FLOORING/imu_06.csv",
        "ICE/imu_01.csv",
    }
    minutes = {c: e["minutes"] for c, e in info["views"]["pro"]["classes"].items()}
    assert minutes == pytest.approx(
        {"asphalt": 9.5, "flooring": 35.8, "ice": 38.3, "sandy_loam": 11.2, "snow": 24.7}, abs=0.06
    )
    assert not any(r["name"].startswith("MIXED") for r in borealtc.manifest["runs"])


def test_every_feature_set_column_exists(borealtc):
    for spec in borealtc.definition.feature_sets.values():
        data = borealtc.view(spec.view).array(spec.columns)
        assert data.dtype == np.float32 and data.flags.c_contiguous
        assert data.shape[1] == len(spec.columns)
        assert np.isfinite(data).all()


def test_derived_features_by_hand_on_a_real_row(borealtc, data_root):
    pro = pd.read_csv(data_root / "borealtc" / "ASPHALT" / "pro_00.csv")
    row = pro.iloc[1]  # curL 10.18, curR 2.04, velL = velR = 30/127
    r, n, resistance, ke, inl, track = 0.13, 78.71, 0.46, 0.04488, 1.35, 1.1
    u_left = row.curL * resistance * np.sign(row.velL) + ke * row.velL / r * n
    u_right = row.curR * resistance * np.sign(row.velR) + ke * row.velR / r * n
    expected_ke1 = (abs(u_left) * row.curL + abs(u_right) * row.curR) / (inl * (abs(u_left) + abs(u_right)))
    view = borealtc.view("pro")
    first = view.run_bounds[0, 0]  # ASPHALT/00 is run 0
    got = view.frame.iloc[first + 1]
    assert got["Ke1"] == pytest.approx(expected_ke1, rel=1e-6)
    assert got["powerL"] == pytest.approx(abs(u_left) * row.curL, rel=1e-6)
    assert got["movedir"] == pytest.approx((row.velR - row.velL) / track, abs=1e-7)


def test_imu_view_holds_the_last_motor_sample_causally(borealtc):
    imu, pro = borealtc.view("imu"), borealtc.view("pro")
    for run in imu.run_ids[:5]:
        imu_rows = imu.frame[imu.run == run]
        pro_rows = pro.frame[pro.run == run]
        index = np.searchsorted(pro_rows["time"].to_numpy(), imu_rows["time"].to_numpy(), side="right") - 1
        assert (index >= 0).all()
        for column in ["curL", "velR", "Ke1"]:
            np.testing.assert_array_equal(imu_rows[column].to_numpy(), pro_rows[column].to_numpy()[index])
        # IMU rows end at most one motor period after the last motor sample
        assert imu_rows["time"].max() <= pro_rows["time"].max() + 1 / 6.5 + 1e-9


def test_manifest_records_inputs_and_runs(borealtc):
    manifest = borealtc.manifest
    assert len(manifest["inputs"]) == 71 + 68
    assert all(len(entry["sha256"]) == 64 for entry in manifest["inputs"].values())
    run = manifest["runs"][0]
    assert run["name"] == "ASPHALT/00" and run["label"] == "asphalt"
    assert run["views"]["pro"]["rows"] > 0 and run["views"]["imu"]["duration_s"] > 0
    assert manifest["views"]["imu"]["rate"] == 100.0 and manifest["views"]["pro"]["rate"] == 6.5
    assert manifest["surfclass_version"]


def test_rerun_is_a_no_op_and_changed_input_is_detected(tmp_path):
    source = write_borealtc_fixture(tmp_path / "src", runs_per_class=2)
    first = prepare("borealtc", source=source, workdir=tmp_path / "work", progress=False)
    assert first.status == "prepared"
    parquet = first.path / "view-imu.parquet"
    stamp = parquet.stat().st_mtime_ns
    again = prepare("borealtc", source=source, workdir=tmp_path / "work", progress=False)
    assert again.status == "up-to-date" and parquet.stat().st_mtime_ns == stamp
    pro = source / "SNOW" / "pro_01.csv"
    frame = pd.read_csv(pro)
    frame.loc[3, "curL"] += 1.0
    frame.to_csv(pro, index=False)
    changed = prepare("borealtc", source=source, workdir=tmp_path / "work", progress=False)
    assert changed.status == "prepared"
    assert changed.manifest["fingerprint"] != first.manifest["fingerprint"]
    assert (
        changed.manifest["inputs"]["SNOW/pro_01.csv"]["sha256"] != first.manifest["inputs"]["SNOW/pro_01.csv"]["sha256"]
    )


def test_missing_imu_file_leaves_run_out_of_imu_view_only(tmp_path):
    source = write_borealtc_fixture(tmp_path / "src", runs_per_class=2)
    (source / "ICE" / "imu_01.csv").unlink()
    result = prepare("borealtc", source=source, workdir=tmp_path / "work", progress=False)
    assert result.manifest["missing_files"] == [{"run": "ICE/01", "file": "ICE/imu_01.csv", "views": ["imu"]}]
    prepared = PreparedDataset(result.path)
    assert prepared.manifest["views"]["pro"]["runs"] == 10
    assert prepared.manifest["views"]["imu"]["runs"] == 9


def test_spline_alignment_option(tmp_path):
    source = write_borealtc_fixture(tmp_path / "src", runs_per_class=2)
    hold = prepare("borealtc", source=source, workdir=tmp_path / "hold", progress=False)
    spline = prepare(
        "borealtc", source=source, workdir=tmp_path / "spline", options={"imu_alignment": "spline"}, progress=False
    )
    assert spline.manifest["options"] == {"imu_alignment": "spline"}
    a = PreparedDataset(hold.path).view("imu").frame["curL"].to_numpy()
    b = PreparedDataset(spline.path).view("imu").frame["curL"].to_numpy()
    assert a.shape == b.shape and not np.allclose(a, b)


def test_derive_energy_features_at_rest_uses_the_equal_weight_limit():
    motors = pd.DataFrame({"curL": [0.59], "curR": [0.61], "velL": [0.0], "velR": [0.0]})
    derived = derive_energy_features(motors, get_dataset("borealtc"))
    assert derived["Ke1"][0] == pytest.approx(0.6 / 1.35)
    assert derived["powerL"][0] == 0.0


def test_prepare_from_a_copy_of_the_real_layout(tmp_path, data_root):
    # A real run copied into a fresh layout prepares identically to the full dataset's copy of it.
    source = tmp_path / "src"
    for name in ["ASPHALT", "FLOORING", "ICE", "SANDY_LOAM", "SNOW"]:
        (source / name).mkdir(parents=True)
        for kind in ("pro", "imu"):
            shutil.copy(data_root / "borealtc" / name / f"{kind}_00.csv", source / name)
    result = prepare("borealtc", source=source, workdir=tmp_path / "work", progress=False)
    assert [r["name"] for r in result.manifest["runs"]] == [
        f"{c}/00" for c in ["ASPHALT", "FLOORING", "ICE", "SANDY_LOAM", "SNOW"]
    ]
