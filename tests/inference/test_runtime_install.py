"""The runtime install: a fresh virtual environment holding the core and the `runtime` extra only (no PyTorch,
SciPy, scikit-learn, matplotlib or Optuna) classifies and streams a real BorealTC run from an exported bundle,
as the full install does."""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import surfclass
from surfclass.inference.onnx import export_onnx

REPO = Path(__file__).resolve().parents[2]
TRAINING = ("torch", "scipy", "sklearn", "matplotlib", "optuna", "safetensors")

#: run in the runtime venv: batch and stream predictions of a real run, and the training modules imported
SCRIPT = """
import json, sys
import pandas as pd
from surfclass.inference.onnx import load_onnx

predictor = load_onnx(sys.argv[1], threads=1)
streams = {"imu": pd.read_csv(sys.argv[2]), "motors": pd.read_csv(sys.argv[3])}
table = predictor.predict_table(streams, hop=10, reject=True, smoothing="hmm:0.2")
stream = predictor.stream(hop=10, reject=True, smoothing="hmm:0.2")
events = []
for rank, source in enumerate(reversed(predictor.inputs.sources)):  # at equal times the motors first
    frame = streams[source.name]
    rows = frame[list(source.columns)].to_numpy()
    events += [(t, rank, source.name, row) for t, row in zip(frame["time"], rows)]
pushed = [stream.push(t, row, stream=name) for t, _, name, row in sorted(events, key=lambda e: e[:2])]
print(json.dumps({
    "labels": table["label"].tolist(),
    "probabilities": table.filter(like="p_").to_numpy().tolist(),
    "streamed": [p.label for p in pushed if p is not None][: len(table)],
    "imported": sorted(m for m in sys.modules if m.split(".")[0] in TRAINING),
}))
""".replace("TRAINING", repr(TRAINING))


@pytest.fixture(scope="module")
def runtime_env(tmp_path_factory) -> Path:
    """A venv with `pip install -e .[runtime]` only."""
    venv = tmp_path_factory.mktemp("runtime") / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    pip = [str(venv / "bin" / "pip"), "install", "-q", "--disable-pip-version-check"]
    subprocess.run([*pip, "-e", f"{REPO}[runtime]"], check=True, timeout=900, capture_output=True)
    return venv


def test_the_runtime_extra_predicts_and_streams_without_the_training_toolkit(
    runtime_env, imu_bundle, real_run, tmp_path
):
    python = runtime_env / "bin" / "python"
    installed = subprocess.run([str(python), "-c", "import torch"], capture_output=True)
    assert installed.returncode != 0  # the runtime install has no PyTorch
    model = export_onnx(imu_bundle, tmp_path / "model.onnx")
    imu, motors = tmp_path / "imu.csv", tmp_path / "pro.csv"
    real_run["imu"].to_csv(imu, index=False)
    real_run["motors"].to_csv(motors, index=False)
    ran = subprocess.run([str(python), "-c", SCRIPT, str(model), str(imu), str(motors)], capture_output=True, text=True)
    assert ran.returncode == 0, ran.stderr
    result = json.loads(ran.stdout)
    assert result["imported"] == []
    expected = surfclass.load(imu_bundle).predict_table(**real_run, hop=10, reject=True, smoothing="hmm:0.2")
    assert result["labels"] == expected["label"].tolist() == result["streamed"]
    np.testing.assert_allclose(result["probabilities"], expected.filter(like="p_").to_numpy(), atol=1e-4)
    cli = runtime_env / "bin" / "surfclass"
    predicted = subprocess.run(
        [str(cli), "predict", str(model), "--input", str(imu), "--motors", str(motors), "--hop", "10", "--reject"],
        capture_output=True,
        text=True,
    )
    assert predicted.returncode == 0, predicted.stderr
    table = pd.read_csv(io.StringIO(predicted.stdout))
    plain = surfclass.load(imu_bundle).predict_table(**real_run, hop=10, reject=True)
    assert table["label"].tolist() == plain["label"].tolist()
    refused = subprocess.run(
        [str(cli), "train", "borealtc", "--model", "cnn", "--features", "set_1"], capture_output=True, text=True
    )
    assert refused.returncode == 2
    assert refused.stderr.strip() == (
        "error: this needs the training toolkit, which is not installed (no module 'torch'): "
        "pip install torch==2.13.0 'surfclass[train]' (an exported model.onnx runs without it)"
    )
