"""The surfclass_ros package without ROS: messages (fakes of the same shape) to samples, the estimator against
batch prediction, and the package's files (package.xml, launch file, parameters)."""

from __future__ import annotations

import ast
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
import yaml
from surfclass_ros import node
from surfclass_ros.logic import (
    DEFAULT_JOINTS,
    PARAMETERS,
    JointChannel,
    MessageError,
    SurfaceEstimator,
    hypotheses,
    imu_sample,
    joint_mapping,
    joint_sample,
    stamp_parts,
    stamp_seconds,
)

import surfclass
from surfclass.errors import ConfigError
from surfclass.inference.onnx import export_onnx, load_onnx
from tests.datasets.borealtc_fixtures import imu_frame, pro_frame
from tests.ros2.conftest import PACKAGE

#: stamps on a robot's wall clock (2023), far from the logs' times from 0
BASE = 1_700_000_000
#: the joint states of a robot with one more joint than the wheels, in another order than the mapping
JOINTS = ["caster_joint", "right_wheel_joint", "left_wheel_joint"]


def header(t: float) -> SimpleNamespace:
    nanoseconds = round(t * 1e9)
    stamp = SimpleNamespace(sec=BASE + nanoseconds // 10**9, nanosec=nanoseconds % 10**9)
    return SimpleNamespace(stamp=stamp, frame_id="base_link")


def imu_message(t: float, row: pd.Series) -> SimpleNamespace:
    return SimpleNamespace(
        header=header(t),
        angular_velocity=SimpleNamespace(x=row["wx"], y=row["wy"], z=row["wz"]),
        linear_acceleration=SimpleNamespace(x=row["ax"], y=row["ay"], z=row["az"]),
    )


def joint_message(t: float, row: pd.Series, names: list[str] = JOINTS) -> SimpleNamespace:
    """A JointState with the motor row under the default mapping (efforts = currents, velocities)."""
    values = {"caster_joint": (0.0, 0.0), "right_wheel_joint": (row["velR"], row["curR"])}
    values["left_wheel_joint"] = (row["velL"], row["curL"])
    return SimpleNamespace(
        header=header(t),
        name=list(names),
        position=[1.0] * len(names),
        velocity=[values[n][0] for n in names],
        effort=[values[n][1] for n in names],
    )


def default_mapping() -> dict[str, JointChannel]:
    return joint_mapping(PARAMETERS, list(DEFAULT_JOINTS))


@pytest.fixture(scope="module")
def logs() -> dict[str, pd.DataFrame]:
    """Six seconds of a synthetic BorealTC run: IMU at 100 Hz, motors at 6.5 Hz."""
    rng = np.random.default_rng(3)
    return {"imu": imu_frame(6.0, rng, surface=2), "motors": pro_frame(5.5, rng, surface=2)}


@pytest.fixture(scope="module")
def onnx_model(imu_bundle: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return export_onnx(imu_bundle, tmp_path_factory.mktemp("ros2") / "model.onnx")


def arrivals(logs: dict[str, pd.DataFrame], motor_lag: float) -> list[SimpleNamespace]:
    """The messages of the logs in arrival order, the joint states arriving `motor_lag` s after their stamps."""
    imu, motors = logs["imu"], logs["motors"]
    events = [(t, 1, imu_message(t, row)) for t, (_, row) in zip(imu["time"], imu.iterrows(), strict=True)]
    events += [
        (t + motor_lag, 0, joint_message(t, row)) for t, (_, row) in zip(motors["time"], motors.iterrows(), strict=True)
    ]
    events.sort(key=lambda e: (e[0], e[1]))
    return [message for *_, message in events]


def feed(estimator: SurfaceEstimator, messages: list[SimpleNamespace]) -> tuple[list, list[str]]:
    estimates, refused = [], []
    for message in messages:
        update = estimator.on_joint_state(message) if hasattr(message, "name") else estimator.on_imu(message)
        estimates += update.estimates
        refused += [update.refused] if update.refused else []
    return estimates, refused


def test_stamps_and_imu_samples():
    stamp = SimpleNamespace(stamp=SimpleNamespace(sec=BASE, nanosec=250_000_000))
    assert stamp_seconds(stamp) == BASE + 0.25
    assert stamp_parts(BASE + 0.25) == (BASE, 250_000_000)
    sec, nanosec = stamp_parts(stamp_seconds(header(12.34)))
    assert sec == BASE + 12 and abs(nanosec - 340_000_000) < 250  # float64 at 1.7e9 s: 0.24 µs steps
    assert stamp_parts(BASE + 0.9999999999) == (BASE + 1, 0)
    row = pd.Series({"wx": 0.1, "wy": 0.2, "wz": 0.3, "ax": 1.0, "ay": 2.0, "az": 9.81})
    assert imu_sample(imu_message(0.0, row)) == row.to_dict()


def test_joint_mapping_picks_the_names_fields_and_scales():
    parameters = {**PARAMETERS, "scales.curL": 2.0, "scales.velR": -1.0, "joints.curR": "right_wheel_joint/position"}
    mapping = joint_mapping(parameters, ["curL", "curR", "velL", "velR"])
    assert mapping["curL"] == JointChannel("left_wheel_joint", "effort", 2.0)
    row = pd.Series({"curL": 3.0, "curR": 4.0, "velL": 0.5, "velR": 0.25})
    sample = joint_sample(joint_message(0.0, row), mapping)
    assert sample == {"curL": 6.0, "curR": 1.0, "velL": 0.5, "velR": -0.25}  # curR: the position (1.0)
    assert JointChannel.parse("arm/left_wheel/velocity") == JointChannel("arm/left_wheel", "velocity")
    with pytest.raises(ConfigError, match="field must be one of position, velocity, effort; got 'torque'"):
        JointChannel.parse("left_wheel_joint/torque")
    with pytest.raises(ConfigError, match="expected <joint>/<field>"):
        JointChannel.parse("left_wheel_joint")
    with pytest.raises(ConfigError, match=r"set the joint of pwm: -p joints\.pwm:=<joint>/<field>"):
        joint_mapping(parameters, ["curL", "pwm"])
    with pytest.raises(MessageError, match="lacks the joint right_wheel_joint"):
        joint_sample(joint_message(0.0, row, ["left_wheel_joint"]), mapping)


def test_refused_messages_give_reasons_and_warn(imu_bundle):
    estimator = SurfaceEstimator(surfclass.load(imu_bundle), default_mapping(), hop=1)
    row = pd.Series({"curL": 3.0, "curR": 4.0, "velL": 0.5, "velR": 0.25})
    update = estimator.on_joint_state(joint_message(0.0, row, ["caster_joint", "left_wheel_joint"]))
    assert update.estimates == [] and "motors sample refused: joint_states lacks the joint right_wheel_joint" in (
        update.refused or ""
    )
    no_effort = joint_message(0.0, row)
    no_effort.effort = []
    assert "gives no effort of left_wheel_joint (for curL): 0 effort values for 3 joints" in (
        estimator.on_joint_state(no_effort).refused or ""
    )
    status = estimator.diagnostic()
    assert status.level == "WARN" and status.message.startswith("2 refused: motors sample refused: joint_states")
    assert status.values["refused"] == "2"
    assert estimator.diagnostic().message == "no samples received"  # a new period
    assert estimator.on_joint_state(joint_message(0.0, row)).refused is None
    assert estimator.on_joint_state(joint_message(0.0, row)).refused.endswith(
        f"motors time must increase: {BASE + 0.0!r} after {BASE + 0.0!r} (reset() to restart)"
    )
    estimator.diagnostic()
    assert estimator.on_joint_state(joint_message(0.2, row)).refused is None
    status = estimator.diagnostic()
    assert (status.level, status.message) == ("OK", "filling the first window")
    assert status.values["samples"] == "2" and status.values["refused"] == "3"


def test_stamps_jumping_back_restart_the_stream(imu_bundle):
    estimator = SurfaceEstimator(surfclass.load(imu_bundle), default_mapping(), hop=1, reset_after=1.0)
    row = pd.Series({"curL": 3.0, "curR": 4.0, "velL": 0.5, "velR": 0.25})
    for t in (5.0, 5.2, 5.4):
        assert estimator.on_joint_state(joint_message(t, row)).refused is None
    assert "time must increase" in estimator.on_joint_state(joint_message(4.9, row)).refused  # within reset_after
    assert estimator.on_joint_state(joint_message(0.0, row)).refused is None  # a bag loop: restarted
    status = estimator.diagnostic()
    assert status.level == "WARN"
    assert "motors stamps jumped back to 1700000000.0: the stream restarted" in status.message


@pytest.mark.parametrize("motor_lag", [0.0, 0.03])
def test_estimates_equal_batch_prediction_by_the_stamps(imu_bundle, onnx_model, logs, motor_lag):
    """Fed as messages on the ONNX runtime, by their stamps, with the joint states arriving up to 30 ms late
    (delay 0.05 s), the estimates are the batch predictions of PyTorch on the same logs."""
    batch = surfclass.load(imu_bundle).predict_table(imu=logs["imu"], motors=logs["motors"], hop=5)
    estimator = SurfaceEstimator(load_onnx(onnx_model, threads=1), default_mapping(), hop=5, delay=0.05)
    assert estimator.classes == [c.removeprefix("p_") for c in batch.filter(like="p_").columns]
    estimates, refused = feed(estimator, arrivals(logs, motor_lag))
    assert refused == []
    # prepare ends the run one motor period after its last motor sample; the stream keeps holding it
    assert len(estimates) >= len(batch) > 50
    common = estimates[: len(batch)]
    np.testing.assert_allclose([e.time - BASE for e in common], batch["time"], rtol=0, atol=1e-6)  # the stamps
    probabilities = np.stack([e.probabilities for e in common])
    np.testing.assert_allclose(probabilities, batch.filter(like="p_").to_numpy(), rtol=0, atol=1e-4)
    assert [e.label for e in common] == [estimator.classes[i] for i in probabilities.argmax(1)]
    status = estimator.diagnostic()
    assert status.level == "OK" and status.values["estimates"] == str(len(estimates))


def test_rejected_estimates_are_published_as_unknown(onnx_model, logs):
    """With `reject` (the node's default), an estimate below the threshold is `unknown`, published first."""
    predictor = load_onnx(onnx_model, threads=1)
    predictor.threshold = 0.99  # above every probability of this briefly trained model
    estimator = SurfaceEstimator(predictor, default_mapping(), hop=5, delay=0.05, reject=True, smoothing="ema:0.5")
    estimates, _ = feed(estimator, arrivals(logs, 0.0))
    assert estimates and all(e.label == "unknown" for e in estimates)
    first = estimates[0]
    pairs = hypotheses(first, estimator.classes)
    assert (
        pairs[0] == ("unknown", pytest.approx(first.probabilities.max())) and len(pairs) == len(estimator.classes) + 1
    )
    predictor.threshold = 0.0
    accepted, _ = feed(SurfaceEstimator(predictor, default_mapping(), hop=5, reject=True), arrivals(logs, 0.0))
    assert "unknown" not in {e.label for e in accepted}
    assert [name for name, _ in hypotheses(accepted[0], estimator.classes)] == estimator.classes


def test_late_joint_states_without_delay_are_refused(onnx_model, logs):
    """Without the delay, IMU samples are classified as they arrive: a joint state 30 ms late is refused."""
    estimator = SurfaceEstimator(load_onnx(onnx_model, threads=1), default_mapping(), hop=5, delay=0.0)
    _, refused = feed(estimator, arrivals(logs, 0.03))
    assert refused and all("is late" in reason for reason in refused)
    assert estimator.diagnostic().level == "WARN"


def test_the_onnx_path_imports_no_pytorch(onnx_model):
    script = f"""
import sys
sys.path.insert(0, {str(PACKAGE)!r})
from surfclass.inference.onnx import load_onnx
from surfclass_ros import node
from surfclass_ros.logic import DEFAULT_JOINTS, PARAMETERS, SurfaceEstimator, joint_mapping
SurfaceEstimator(load_onnx({str(onnx_model)!r}, threads=1), joint_mapping(PARAMETERS, list(DEFAULT_JOINTS)))
assert "torch" not in sys.modules and "rclpy" not in sys.modules, "imported PyTorch or rclpy"
"""
    subprocess.run([sys.executable, "-c", script], check=True, timeout=120)


def test_package_xml_names_the_dependencies():
    root = ET.parse(PACKAGE / "package.xml").getroot()
    assert root.get("format") == "3" and root.findtext("name") == "surfclass_ros"
    depends = {e.text for e in root.findall("depend")}
    assert {"rclpy", "sensor_msgs", "std_msgs", "vision_msgs", "diagnostic_msgs"} <= depends
    assert "python3-numpy" in {e.text for e in root.findall("exec_depend")}
    assert root.find("export").findtext("build_type") == "ament_python"
    assert (PACKAGE / "resource" / "surfclass_ros").is_file()


def flat(parameters: dict, prefix: str = "") -> dict:
    """ROS 2 parameter names of a nested ros__parameters mapping (joints: {curL: ...} -> joints.curL)."""
    out = {}
    for key, value in parameters.items():
        name = f"{prefix}{key}"
        out.update(flat(value, f"{name}.") if isinstance(value, dict) else {name: value})
    return out


def test_params_yaml_sets_the_declared_parameters_and_the_launch_file_runs_the_node():
    params = yaml.safe_load((PACKAGE / "config" / "params.yaml").read_text())
    assert list(params) == [node.NODE_NAME]
    declared = flat(params[node.NODE_NAME]["ros__parameters"])
    assert declared == node.PARAMETERS and node.PARAMETERS is PARAMETERS
    types = {name: type(value) for name, value in declared.items()}
    assert types == {name: type(value) for name, value in PARAMETERS.items()}  # ROS 2 refuses 1 for a double
    launch = (PACKAGE / "launch" / "surfclass.launch.py").read_text()
    functions = {n.name for n in ast.walk(ast.parse(launch)) if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in functions
    assert f'name="{node.NODE_NAME}"' in launch and 'executable="surface_node"' in launch
    assert '"surface_node = {PACKAGE}.node:main"' in (PACKAGE / "setup.py").read_text()
