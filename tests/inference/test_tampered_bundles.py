"""Tampered bundles: every one is refused with a one-line error naming the file, from `surfclass.load` and
from the command line, before anything is built or any file outside the bundle is read."""

from __future__ import annotations

import json
import re
import shutil
import struct
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
import torch
from safetensors.torch import load_file, save_file
from typer.testing import CliRunner

import surfclass
from surfclass.cli import app
from surfclass.datasets.store import PreparedDataset
from surfclass.errors import ConfigError, SurfclassError
from surfclass.inference import BUNDLE_FILE, WEIGHTS_FILE
from tests.inference.conftest import untrained_bundle

runner = CliRunner()
Tamper = Callable[[Path], None]


def edit_meta(change: Callable[[dict[str, Any]], Any]) -> Tamper:
    """Rewrite bundle.json with `change` applied to its content."""

    def tamper(bundle: Path) -> None:
        meta = json.loads((bundle / BUNDLE_FILE).read_text())
        change(meta)
        (bundle / BUNDLE_FILE).write_text(json.dumps(meta))

    return tamper


def write(name: str, content: Callable[[bytes], bytes]) -> Tamper:
    """Replace a file of the bundle with `content` of its bytes."""

    def tamper(bundle: Path) -> None:
        (bundle / name).write_bytes(content((bundle / name).read_bytes()))

    return tamper


def wrong_shape(bundle: Path) -> None:
    """Give the first weights tensor one more column."""
    tensors = load_file(str(bundle / WEIGHTS_FILE))
    name = next(iter(tensors))
    tensors[name] = torch.cat([tensors[name], tensors[name][..., :1]], dim=-1)
    save_file(tensors, str(bundle / WEIGHTS_FILE))


def weights_linked_outside(bundle: Path) -> None:
    outside = bundle.parent / "elsewhere.safetensors"
    (bundle / WEIGHTS_FILE).rename(outside)
    (bundle / WEIGHTS_FILE).symlink_to(outside)


def drop(key: str) -> Tamper:
    return edit_meta(lambda meta: meta.pop(key))


def set_key(key: str, value: Any) -> Tamper:
    return edit_meta(lambda meta: meta.update({key: value}))


def set_scaler(field: str, value: float) -> Tamper:
    return edit_meta(lambda meta: meta["scaler"][field].__setitem__(0, value))


#: name → (tampering, what the error says besides the file's name, the file it names)
CASES: dict[str, tuple[Tamper, str, str]] = {
    "truncated weights": (
        write(WEIGHTS_FILE, lambda b: b[: len(b) // 2]),
        "not a valid safetensors file",
        WEIGHTS_FILE,
    ),
    "empty weights": (write(WEIGHTS_FILE, lambda b: b""), "not a valid safetensors file", WEIGHTS_FILE),
    "oversized header length": (
        write(WEIGHTS_FILE, lambda b: struct.pack("<Q", 2**62) + b[8:]),
        "not a valid safetensors file",
        WEIGHTS_FILE,
    ),
    "garbage header": (
        write(WEIGHTS_FILE, lambda b: struct.pack("<Q", 64) + b"\xff" * 64 + b[8:]),
        "not a valid safetensors file",
        WEIGHTS_FILE,
    ),
    "tensor shape mismatch": (
        wrong_shape,
        r"does not hold the weights bundle.json describes \(tensor '.+' has shape \[.+\], the model needs \[.+\]\)",
        WEIGHTS_FILE,
    ),
    "truncated bundle.json": (write(BUNDLE_FILE, lambda b: b[: len(b) // 2]), "not a readable JSON file", BUNDLE_FILE),
    "bundle.json is a list": (
        write(BUNDLE_FILE, lambda b: b"[1, 2, 3]"),
        "holds a JSON array, not an object",
        BUNDLE_FILE,
    ),
    "no model": (drop("model"), "lacks the key\\(s\\) 'model'", BUNDLE_FILE),
    "temperature zero": (
        edit_meta(lambda meta: meta["model"].update(temperature=0)),
        "`model.temperature` must be a positive number",
        BUNDLE_FILE,
    ),
    "rejection threshold 2": (
        set_key("rejection", {"score": "max_probability", "threshold": 2, "target_false_rejection": 0.05}),
        "`rejection` must be an object with score 'max_probability' and a `threshold` in \\[0, 1\\]",
        BUNDLE_FILE,
    ),
    "temperature text": (
        edit_meta(lambda meta: meta["model"].update(temperature="hot")),
        "`model.temperature` must be a positive number",
        BUNDLE_FILE,
    ),
    "no scaler": (drop("scaler"), "lacks the key\\(s\\) 'scaler'", BUNDLE_FILE),
    "no classes": (drop("classes"), "lacks the key\\(s\\) 'classes'", BUNDLE_FILE),
    "no seq_len": (drop("seq_len"), "lacks the key\\(s\\) 'seq_len'", BUNDLE_FILE),
    "seq_len command": (set_key("seq_len", "8; rm -rf /"), "seq_len must be an integer", BUNDLE_FILE),
    "seq_len not an integer": (set_key("seq_len", 8.5), "seq_len must be an integer", BUNDLE_FILE),
    "seq_len negative": (set_key("seq_len", -8), "seq_len must be an integer", BUNDLE_FILE),
    "seq_len zero": (set_key("seq_len", 0), "seq_len must be an integer", BUNDLE_FILE),
    "scaler length": (
        edit_meta(lambda meta: meta["scaler"]["scale"].pop()),
        r"the scaler `scale` must hold \d+ finite numbers > 0, one per feature column",
        BUNDLE_FILE,
    ),
    "weights linked outside": (weights_linked_outside, "outside the bundle directory", BUNDLE_FILE),
    # the format version and the scaler statistics
    "format 99": (set_key("format", 99), "bundle format 99: this surfclass reads format 1", BUNDLE_FILE),
    "no format": (drop("format"), "lacks the key\\(s\\) 'format'", BUNDLE_FILE),
    "scale zero": (set_scaler("scale", 0.0), "the scaler `scale` must hold", BUNDLE_FILE),
    "scale negative": (set_scaler("scale", -1.0), "the scaler `scale` must hold", BUNDLE_FILE),
    "scale NaN": (set_scaler("scale", float("nan")), "the scaler `scale` must hold", BUNDLE_FILE),
    "scale inf": (set_scaler("scale", float("inf")), "the scaler `scale` must hold", BUNDLE_FILE),
    "mean NaN": (set_scaler("mean", float("nan")), "the scaler `mean` must hold", BUNDLE_FILE),
    "mean inf": (set_scaler("mean", float("-inf")), "the scaler `mean` must hold", BUNDLE_FILE),
    # files and the dataset named in bundle.json
    "dataset path": (set_key("dataset", "../../other/prepared/borealtc"), "dataset name", BUNDLE_FILE),
    "dataset absolute": (set_key("dataset", "/tmp/borealtc"), "dataset name", BUNDLE_FILE),
    "dataset dot-dot": (set_key("dataset", ".."), "dataset name", BUNDLE_FILE),
    "baseline state /etc/passwd": (
        edit_meta(lambda meta: meta.update(model={"name": "gbm", "params": {}, "state": {"file": "/etc/passwd"}})),
        "file '/etc/passwd' is /etc/passwd, outside the bundle directory",
        BUNDLE_FILE,
    ),
    "baseline state ../x": (
        edit_meta(lambda meta: meta.update(model={"name": "gbm", "params": {}, "state": {"file": "../x.txt"}})),
        "file '../x.txt' is .*, outside the bundle directory",
        BUNDLE_FILE,
    ),
}


@pytest.fixture
def copy_bundle(pro_bundle: Path, tmp_path: Path) -> Callable[[str], Path]:
    """A copy of the trained cnn bundle (pro view, L = 8) tampered as the case says."""

    def make(case: str) -> Path:
        bundle = tmp_path / "bundle"
        shutil.copytree(pro_bundle, bundle)
        (tmp_path / "x.txt").write_text("outside the bundle\n")
        CASES[case][0](bundle)
        return bundle

    return make


def assert_one_line(message: str, pattern: str, path: Path) -> None:
    assert "\n" not in message.strip(), message
    assert str(path) in message, message
    assert re.search(pattern, message), message


@pytest.mark.parametrize("case", sorted(CASES))
def test_load_refuses_a_tampered_bundle(copy_bundle, case):
    bundle = copy_bundle(case)
    with pytest.raises(SurfclassError) as caught:
        surfclass.load(bundle)
    assert_one_line(str(caught.value), CASES[case][1], bundle / CASES[case][2])


@pytest.mark.parametrize("case", sorted(CASES))
def test_cli_refuses_a_tampered_bundle_in_one_line(copy_bundle, fixture_work, case):
    bundle = copy_bundle(case)
    csv = fixture_work.parent / "src" / "ASPHALT" / "pro_00.csv"
    for args in (
        ["predict", str(bundle), "--input", str(csv)],
        ["evaluate", str(bundle), "--workdir", str(fixture_work)],
    ):
        result = runner.invoke(app, args)
        assert result.exit_code == 2, (args[0], result.output)  # an uncaught exception exits with 1
        assert "Traceback" not in result.output
        lines = result.output.strip().splitlines()  # stdout and stderr together
        assert len(lines) == 1 and lines[0].startswith("error: ") and result.stderr.startswith("error: "), result.output
        assert_one_line(lines[0], CASES[case][1], bundle / CASES[case][2])


def test_evaluate_reads_and_writes_nothing_in_another_work_directory(pro_bundle, fixture_work, tmp_path):
    """A dataset of `../../other/prepared/borealtc` would lead evaluate to the prepared data of another work
    directory, where it would write a split file."""
    other = tmp_path / "other" / "prepared" / "borealtc"
    shutil.copytree(fixture_work / "prepared" / "borealtc", other)
    shutil.rmtree(other / "splits", ignore_errors=True)
    before = sorted(p.relative_to(other) for p in other.rglob("*"))
    bundle = tmp_path / "bundle"
    shutil.copytree(pro_bundle, bundle)
    set_key("dataset", "../../other/prepared/borealtc")(bundle)
    result = runner.invoke(app, ["evaluate", str(bundle), "--workdir", str(tmp_path / "work")])
    assert result.exit_code == 2 and "dataset name '../../other/prepared/borealtc'" in result.stderr
    assert sorted(p.relative_to(other) for p in other.rglob("*")) == before


def test_weights_linked_inside_the_bundle_load(pro_bundle, tmp_path):
    bundle = tmp_path / "bundle"
    shutil.copytree(pro_bundle, bundle)
    (bundle / WEIGHTS_FILE).rename(bundle / "weights-v1.safetensors")
    (bundle / WEIGHTS_FILE).symlink_to("weights-v1.safetensors")
    original, linked = surfclass.load(pro_bundle), surfclass.load(bundle)
    assert [p.tolist() for p in original.model.state_dict().values()] == [
        p.tolist() for p in linked.model.state_dict().values()
    ]


@pytest.mark.parametrize(
    ("model", "change"),
    [
        ("cnn", lambda meta: meta["model"]["params"].update(conv_channels=1_000_000)),
        ("cnn", lambda meta: meta["model"]["params"].update(mlp_layers=100_000)),
        ("cnn", lambda meta: meta["model"]["params"].update(conv_layers=10**12)),
        ("cnn", lambda meta: meta["model"].update(ensemble={"members": 10**9})),
        ("transformer", lambda meta: meta.update(seq_len=1e9)),
        ("transformer", lambda meta: meta.update(seq_len=10**9)),
    ],
)
def test_absurd_sizes_are_refused_before_anything_is_allocated(fixture_work, tmp_path, model, change):
    bundle = untrained_bundle(PreparedDataset.open("borealtc", fixture_work), "set_3", model, 8, tmp_path / model)
    edit_meta(change)(bundle)
    started = time.perf_counter()
    with pytest.raises(SurfclassError) as caught:
        surfclass.load(bundle)
    assert time.perf_counter() - started < 5.0
    message = str(caught.value)
    assert "\n" not in message and str(bundle) in message
    assert any(s in message for s in ("far more parameters", "seq_len must be an integer", "within ±1e+06")), message


def test_onnx_metadata_is_validated_like_bundle_json(pro_bundle, tmp_path):
    pytest.importorskip("onnxruntime")
    onnx = pytest.importorskip("onnx")
    from surfclass.inference.onnx import META_KEY, OnnxPredictor, export_onnx, load_onnx

    with pytest.raises(ConfigError, match="onnxruntime cannot load it"):
        OnnxPredictor(b"not an onnx model")
    bundle = tmp_path / "bundle"
    shutil.copytree(pro_bundle, bundle)
    exported = export_onnx(bundle, tmp_path / "elsewhere.onnx")
    (bundle / "model.onnx").symlink_to(exported)
    with pytest.raises(ConfigError, match="outside the bundle directory"):
        load_onnx(bundle)
    set_key("format", 99)(bundle)
    with pytest.raises(ConfigError, match="bundle format 99"):
        export_onnx(bundle, tmp_path / "again.onnx")
    model = onnx.load(str(exported))
    for entry in model.metadata_props:
        if entry.key == META_KEY:
            meta = json.loads(entry.value)
            meta["scaler"]["scale"][0] = 0.0
            entry.value = json.dumps(meta)
    with pytest.raises(ConfigError, match="the scaler `scale` must hold"):
        OnnxPredictor(model.SerializeToString())


@pytest.mark.parametrize(("key", "value"), [("split", None), ("split", {"protocol": "paper"}), ("data_fingerprint", 3)])
def test_evaluate_names_a_missing_split_or_fingerprint_in_one_line(pro_bundle, fixture_work, tmp_path, key, value):
    bundle = tmp_path / "bundle"
    shutil.copytree(pro_bundle, bundle)
    set_key(key, value)(bundle)
    result = runner.invoke(app, ["evaluate", str(bundle), "--workdir", str(fixture_work)])
    assert result.exit_code == 2 and result.stderr.count("\n") == 1, result.output
    assert "lacks the split (`split.config`, `split.protocol`) or the data fingerprint" in result.stderr
    assert len(surfclass.load(bundle).predict(pd.read_csv(fixture_work.parent / "src" / "ASPHALT" / "pro_00.csv"))) > 0
