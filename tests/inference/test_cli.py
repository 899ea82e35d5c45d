"""The predict and bench latency commands."""

from __future__ import annotations

import io
import json

import pandas as pd
from typer.testing import CliRunner

import surfclass
from surfclass.bench.latency import count_macs
from surfclass.cli import app

runner = CliRunner()


def test_predict_writes_the_window_predictions_as_csv(imu_bundle, real_run, tmp_path):
    imu, motors = tmp_path / "imu.csv", tmp_path / "pro.csv"
    real_run["imu"].to_csv(imu, index=False)
    real_run["motors"].to_csv(motors, index=False)
    out = tmp_path / "out" / "predictions.csv"
    args = ["predict", str(imu_bundle), "--input", str(imu), "--motors", str(motors), "--hop", "10"]
    result = runner.invoke(app, [*args, "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    written = pd.read_csv(out)
    predictor = surfclass.load(imu_bundle)
    expected = predictor.predict_table(**real_run, hop=10)
    assert list(written.columns) == ["row", "time", "label", "score", *(f"p_{c}" for c in predictor.classes)]
    pd.testing.assert_frame_equal(written, expected, check_dtype=False, atol=1e-7)
    summary = json.loads(result.stdout)
    assert summary["windows"] == len(expected) and sum(summary["labels"].values()) == len(expected)
    assert not list(out.parent.glob(".*"))  # the temporary file was renamed into place
    stdout = runner.invoke(app, args)
    assert stdout.exit_code == 0 and stdout.stdout.splitlines()[0].startswith("row,time,label,score,p_asphalt")
    records = json.loads(runner.invoke(app, [*args, "--json"]).stdout)["predictions"]
    assert len(records) == len(expected) and set(records[0]) == set(expected.columns)

    threshold = float(expected["score"].median())
    rejecting = runner.invoke(app, [*args, "--reject", "--threshold", str(threshold), "--smooth", "hmm:0.5"])
    assert rejecting.exit_code == 0, rejecting.output
    table = pd.read_csv(io.StringIO(rejecting.stdout))
    predictor.threshold = threshold
    smoothed = predictor.predict_table(**real_run, hop=10, reject=True, smoothing="hmm:0.5")
    assert table["label"].tolist() == smoothed["label"].tolist() and "unknown" in set(table["label"])
    no_reject = runner.invoke(app, [*args, "--threshold", "0.5"])
    assert no_reject.exit_code == 2 and "needs --reject" in no_reject.stderr
    bad_smooth = runner.invoke(app, [*args, "--smooth", "median"])
    assert bad_smooth.exit_code == 2 and "unknown smoothing 'median'" in bad_smooth.stderr


def test_predict_errors_are_one_line(imu_bundle, pro_bundle, real_run, tmp_path):
    imu, motors = tmp_path / "imu.csv", tmp_path / "pro.csv"
    real_run["imu"].to_csv(imu, index=False)
    real_run["motors"].rename(columns={"curL": "current_left"}).to_csv(motors, index=False)
    no_motors = runner.invoke(app, ["predict", str(imu_bundle), "--input", str(imu)])
    assert no_motors.exit_code == 2 and "give the motors CSV with --motors" in no_motors.stderr
    misnamed = runner.invoke(app, ["predict", str(imu_bundle), "--input", str(imu), "--motors", str(motors)])
    assert misnamed.exit_code == 2 and "motors input lacks column(s) 'curL'" in misnamed.stderr
    assert len(misnamed.stderr.strip().splitlines()) == 1
    extra = runner.invoke(app, ["predict", str(pro_bundle), "--input", str(motors), "--motors", str(motors)])
    assert extra.exit_code == 2 and "--motors does not apply" in extra.stderr
    missing = runner.invoke(app, ["predict", str(pro_bundle), "--input", str(tmp_path / "nope.csv")])
    assert missing.exit_code == 2 and "cannot read" in missing.stderr


def test_bench_latency_reports_every_figure(imu_bundle):
    result = runner.invoke(
        app, ["bench", "latency", str(imu_bundle), "--repeats", "5", "--pushes", "30", "--batch-size", "8", "--json"]
    )
    assert result.exit_code == 0, result.output
    body = json.loads(result.stdout)
    predictor = surfclass.load(imu_bundle)
    assert body["parameters"] == sum(p.numel() for p in predictor.model.parameters())
    assert {r["runtime"] for r in body["runtimes"]} <= {"torch", "onnxruntime"}
    for row in body["runtimes"]:
        for key in ("latency_p50_ms", "latency_p99_ms", "windows_per_s", "cpu_ms_per_push", "core_share_percent"):
            assert row[key] > 0
        assert row["rate_hz"] == 100.0
    table = runner.invoke(app, ["bench", "latency", str(imu_bundle), "--repeats", "5", "--pushes", "30"])
    assert table.exit_code == 0 and "MACs/window" in table.stdout


def test_macs_of_the_gru_model_match_the_closed_form(imu_bundle):
    """rnn, L = 20, 11 → 16 → 32 funnel, GRU(32 → 64), head 64 → 5: matmul multiply-accumulates per window."""
    predictor = surfclass.load(imu_bundle)
    encoder = 11 * 16 + 16 * 32
    gru = 3 * (32 * 64 + 64 * 64)
    assert count_macs(predictor.model, 20, 11) == 20 * (encoder + gru) + 64 * 5
