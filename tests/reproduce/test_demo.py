"""`surfclass demo` end to end: simulate, prepare, tune, train, evaluate, report; a second run is a no-op."""

import csv
import json

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

import surfclass
from surfclass.cli import app
from surfclass.datasets.store import PreparedDataset
from surfclass.reproduce.demo import DEMO_BUDGET, DEMO_MODELS, DEMO_SETS
from tests.inference.conftest import run_rows


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    work = tmp_path_factory.mktemp("demo") / "work"
    result = CliRunner().invoke(app, ["demo", "--workdir", str(work)], env={"SURFCLASS_DATA": ""})
    return work, result


def test_demo_prints_the_table_and_writes_the_report(demo):
    work, result = demo
    assert result.exit_code == 0, result.output
    assert "demo: test accuracy" in result.stdout
    report = work / "demo-results" / "demo"
    assert f"report: {report / 'table.md'}" in result.stdout.replace("\n", "")
    rows = list(csv.DictReader((report / "table.csv").open()))
    assert {(r["features"], r["model"]) for r in rows} == {(s, m) for s in DEMO_SETS for m in DEMO_MODELS}
    for row in rows:
        # five surfaces: chance is 0.2; the brief budget gives the CNN 0.77 and 0.93, the GRU 0.64 and 0.73
        assert float(row["accuracy_mean"]) > 0.5, row
        assert f"{float(row['accuracy_mean']):.3f}" in result.stdout
    meta = json.loads((report / "table.json").read_text())
    assert meta["budget"]["name"] == DEMO_BUDGET.name and meta["protocols"] == ["paper"]
    assert (report / "confusion-paper-energy.png").stat().st_size > 1000
    assert (work / "sources" / "demo").is_dir()  # simulated logs, since no data folder was configured


def test_demo_again_computes_nothing(demo):
    work, _ = demo
    again = CliRunner().invoke(app, ["demo", "--workdir", str(work)], env={"SURFCLASS_DATA": ""})
    assert again.exit_code == 0, again.output
    assert "window length" not in again.output and "test accuracy 0." not in again.output


def test_a_demo_bundle_classifies_raw_simulator_logs(demo):
    work, _ = demo
    record = json.loads(
        next((work / "reproduce" / "demo").glob("*/paper-chunk5s/cells/cnn-energy_imu.json")).read_text()
    )
    predictor = surfclass.load(work / record["runs"][0]["run"])
    prepared = PreparedDataset.open("demo", work)
    motors = pd.read_csv(work / "sources" / "demo" / "snow" / "motors_00.csv")
    imu = pd.read_csv(work / "sources" / "demo" / "snow" / "imu_00.csv")
    frame = predictor.features(imu=imu, motors=motors)
    start, stop = run_rows(prepared, "imu", "snow/00")
    np.testing.assert_allclose(frame.values, prepared.view("imu").array(predictor.feature_names)[start:stop], atol=1e-5)
    labels = predictor.predict(imu=imu, motors=motors, hop=10)
    assert len(labels) == len(range(predictor.seq_len - 1, stop - start, 10))
    assert (np.asarray(labels) == "snow").mean() > 0.5
