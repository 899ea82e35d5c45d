"""ONNX export: onnxruntime equals PyTorch on real BorealTC windows for every model; the export command."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

import surfclass
from surfclass.cli import app
from surfclass.datasets.store import PreparedDataset
from surfclass.errors import ConfigError
from surfclass.inference import onnx as onnx_module
from surfclass.inference.onnx import ONNX_FILE, check_export, export_onnx, load_onnx
from tests.inference.conftest import REAL_RUN, run_rows, untrained_bundle

needs_onnxruntime = pytest.mark.skipif(
    importlib.util.find_spec("onnxruntime") is None or importlib.util.find_spec("onnx") is None,
    reason="onnx and onnxruntime are not installed (pip install 'surfclass[onnx]')",
)
#: the paper's window lengths on the imu view (BorealTC seq_len), so each graph is exported at full size
SEQ_LEN = {"rnn": 80, "cnn": 80, "transformer": 40, "mamba": 70}


def real_windows(prepared: PreparedDataset, columns: list[str], seq_len: int, count: int = 512) -> np.ndarray:
    start, stop = run_rows(prepared, "imu", REAL_RUN)
    values = prepared.view("imu").array(columns)[start:stop]
    windows = np.lib.stride_tricks.sliding_window_view(values, seq_len, axis=0).transpose(0, 2, 1)
    return np.ascontiguousarray(windows[:: max(1, len(windows) // count)][:count])


@needs_onnxruntime
@pytest.mark.parametrize("model", ["rnn", "cnn", "transformer", "mamba"])
def test_onnxruntime_equals_pytorch_on_real_windows(borealtc, tmp_path, model):
    bundle = untrained_bundle(borealtc, "set_6", model, SEQ_LEN[model], tmp_path / model)
    path = export_onnx(bundle)
    assert path == bundle / ONNX_FILE
    predictor, exported = surfclass.load(bundle), load_onnx(bundle, threads=1)
    windows = real_windows(borealtc, predictor.feature_names, predictor.seq_len)
    check = check_export(predictor, exported, windows)
    print(f"{model}: {check}")
    assert check["windows"] == 512
    assert check["max_abs_logits"] <= 1e-4 and check["max_abs_probabilities"] <= 1e-4, check
    single = exported.predict_windows_proba(windows[:1])  # the batch axis is dynamic
    np.testing.assert_allclose(single, predictor.predict_windows_proba(windows[:1]), atol=1e-4)
    assert exported.classes == predictor.classes and exported.inputs.sources == predictor.inputs.sources


@needs_onnxruntime
def test_onnx_predictor_frames_streams_and_stale_export(imu_bundle, fixture_work, real_run, tmp_path):
    out = export_onnx(imu_bundle, tmp_path / "rnn.onnx")
    predictor, exported = surfclass.load(imu_bundle), load_onnx(out)  # the .onnx alone carries the bundle metadata
    assert predictor.temperature != 1.0  # both runtimes give the calibrated probabilities
    torch_table = predictor.predict_table(**real_run, hop=25)
    onnx_table = exported.predict_table(**real_run, hop=25)
    assert onnx_table["label"].tolist() == torch_table["label"].tolist()
    np.testing.assert_allclose(onnx_table.filter(like="p_"), torch_table.filter(like="p_"), atol=1e-5)
    stream = exported.stream(hop=25)
    assert stream.push(0.0, np.ones(4), stream="motors") is None
    stale = untrained_bundle(
        PreparedDataset(predictor.path.parents[2] / "prepared" / "borealtc"), "set_6", "rnn", 20, tmp_path / "stale"
    )
    export_onnx(stale)
    (stale / "model.safetensors").write_bytes((imu_bundle / "model.safetensors").read_bytes())
    with pytest.raises(ConfigError, match="was exported from other weights"):
        load_onnx(stale)


def test_missing_onnx_packages_name_the_extra(monkeypatch, imu_bundle):
    def missing(name):
        raise ImportError(name)

    monkeypatch.setattr(onnx_module.importlib, "import_module", missing)
    with pytest.raises(ConfigError, match=r"ONNX export needs the onnx package: pip install 'surfclass\[onnx\]'"):
        export_onnx(imu_bundle)
    with pytest.raises(ConfigError, match=r"needs the onnxruntime package: pip install 'surfclass\[runtime\]'"):
        onnx_module.OnnxPredictor(b"")


@needs_onnxruntime
def test_export_command(imu_bundle, tmp_path):
    runner = CliRunner()
    out = tmp_path / "model.onnx"
    result = runner.invoke(app, ["export", str(imu_bundle), "--format", "onnx", "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    body = json.loads(result.stdout)
    assert body["out"] == str(out) and out.is_file() and body["opset"] == 17
    assert body["check"]["max_abs_probabilities"] <= 1e-4
    text = runner.invoke(app, ["export", str(imu_bundle), "--out", str(out)])
    assert text.exit_code == 0 and "onnxruntime vs PyTorch" in text.stdout
    wrong = runner.invoke(app, ["export", str(imu_bundle), "--format", "tflite"])
    assert wrong.exit_code == 2 and "unknown export format 'tflite'; supported: onnx" in wrong.stderr
    old = runner.invoke(app, ["export", str(imu_bundle), "--opset", "13"])
    assert old.exit_code == 2 and "opset must be >= 17" in old.stderr


RUNTIME_ONLY = """
import importlib.abc, json, sys
BLOCKED = ("torch", "sklearn", "scipy", "optuna", "matplotlib")
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ImportError(f"{name} is not installed on this robot")
sys.meta_path.insert(0, Block())
import pandas as pd
from surfclass.inference.onnx import load_onnx
predictor = load_onnx(sys.argv[1], threads=1)
frames = {name: pd.read_csv(path) for name, path in zip(("imu", "motors"), sys.argv[2:4])}
table = predictor.predict_table(frames, hop=7)
stream = predictor.stream(hop=7)
events = sorted(
    (t, rank, name, row)
    for rank, (name, frame) in enumerate((("motors", frames["motors"]), ("imu", frames["imu"])))
    for t, row in zip(frame["time"], frame[list(predictor.inputs.source(name).columns)].to_numpy())
)
pushed = [stream.push(t, row, stream=name) for t, _, name, row in events]
probabilities = [p.probabilities.tolist() for p in pushed if p is not None]
print(json.dumps({"table": table.filter(like="p_").to_numpy().tolist(), "stream": probabilities,
                  "blocked": sorted(m for m in sys.modules if m.split(".")[0] in BLOCKED)}))
"""


@needs_onnxruntime
def test_an_exported_bundle_predicts_and_streams_without_pytorch(imu_bundle, real_run, tmp_path):
    exported = export_onnx(imu_bundle, tmp_path / "model.onnx")
    paths = [tmp_path / f"{name}.csv" for name in ("imu", "motors")]
    for path, name in zip(paths, ("imu", "motors"), strict=True):
        real_run[name].to_csv(path, index=False)
    script = tmp_path / "runtime_only.py"
    script.write_text(RUNTIME_ONLY)
    done = subprocess.run(
        [sys.executable, str(script), str(exported), *map(str, paths)], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result["blocked"] == []
    expected = surfclass.load(imu_bundle).predict_table(imu=real_run["imu"], motors=real_run["motors"], hop=7)
    np.testing.assert_allclose(result["table"], expected.filter(like="p_").to_numpy(), atol=1e-4)
    np.testing.assert_allclose(result["stream"][: len(expected)], result["table"], atol=1e-5)
