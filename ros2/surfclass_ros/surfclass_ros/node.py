"""The `surface_classifier` node: live surface classification from an IMU and the wheel joint states.

Subscribes (qos_profile_sensor_data), each sample taken at its `header.stamp`:
  ~/imu           sensor_msgs/Imu         the bundle's `imu` stream (angular_velocity, linear_acceleration)
  ~/joint_states  sensor_msgs/JointState  the bundle's other stream (BorealTC `motors`), by the joint mapping
Publishes:
  ~/surface       vision_msgs/Classification  every `hop` IMU samples once a window is full, stamped with the
                                              IMU sample's stamp: one ObjectHypothesis (class_id, score) per class
  /diagnostics    diagnostic_msgs/DiagnosticArray  once a second: OK, or WARN with the reason samples were refused

Parameters: see `surfclass_ros.logic.PARAMETERS` and config/params.yaml. The model runs on onnxruntime
(`surfclass.inference.onnx.load_onnx`), which imports no PyTorch. The messages-to-samples logic lives in
`surfclass_ros.logic`; this module only wires it to rclpy, imported in `main`.
"""

from __future__ import annotations

from typing import Any

from surfclass_ros.logic import (
    PARAMETERS,
    SurfaceEstimator,
    Update,
    hypotheses,
    joint_mapping,
    split_streams,
    stamp_parts,
)

NODE_NAME = "surface_classifier"
#: seconds between two /diagnostics messages
DIAGNOSTIC_PERIOD = 1.0

__all__ = ["NODE_NAME", "PARAMETERS", "main"]


def declare_parameters(node: Any) -> dict[str, Any]:
    """Declare PARAMETERS on the node; their values."""
    return {name: node.declare_parameter(name, default).value for name, default in PARAMETERS.items()}


def declare_channels(node: Any, values: dict[str, Any], channels: tuple[str, ...]) -> None:
    """Declare the mapping of joint channels beyond the defaults (a bundle of other motor channels)."""
    for channel in channels:
        for name, default in ((f"joints.{channel}", ""), (f"scales.{channel}", 1.0)):
            if name not in values:
                values[name] = node.declare_parameter(name, default).value


def main(args: list[str] | None = None) -> None:
    """Run the node until shutdown."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Imu, JointState
    from vision_msgs.msg import Classification, ObjectHypothesis

    from surfclass.errors import ConfigError, SurfclassError
    from surfclass.inference.onnx import load_onnx

    rclpy.init(args=args)
    node = rclpy.create_node(NODE_NAME)
    logger = node.get_logger()
    values = declare_parameters(node)
    try:
        if not values["bundle"]:
            raise ConfigError("set the bundle parameter: --ros-args -p bundle:=<model.onnx or bundle directory>")
        predictor = load_onnx(values["bundle"], threads=int(values["threads"]) or None)
        _, joints = split_streams(predictor.inputs)
        channels = joints.columns if joints is not None else ()
        declare_channels(node, values, channels)
        estimator = SurfaceEstimator(
            predictor,
            joint_mapping(values, channels),
            hop=int(values["hop"]),
            delay=float(values["delay"]),
            reset_after=float(values["reset_after"]),
            reject=bool(values["reject"]),
            smoothing=str(values["smoothing"]),
        )
    except SurfclassError as exc:
        logger.fatal(str(exc))
        node.destroy_node()
        rclpy.try_shutdown()
        raise SystemExit(1) from None
    frame_id = str(values["frame_id"])
    surface = node.create_publisher(Classification, "~/surface", 10)
    diagnostics = node.create_publisher(DiagnosticArray, "/diagnostics", 10)

    def publish(update: Update) -> None:
        if update.refused:
            logger.warning(update.refused, throttle_duration_sec=5.0)
        for estimate in update.estimates:
            message = Classification()
            message.header.stamp.sec, message.header.stamp.nanosec = stamp_parts(estimate.time)
            message.header.frame_id = frame_id
            pairs = hypotheses(estimate, estimator.classes)
            message.results = [ObjectHypothesis(class_id=name, score=score) for name, score in pairs]
            surface.publish(message)

    def report() -> None:
        status = estimator.diagnostic()
        array = DiagnosticArray()
        array.header.stamp = node.get_clock().now().to_msg()
        array.status = [
            DiagnosticStatus(
                level=getattr(DiagnosticStatus, status.level),
                name=f"{node.get_fully_qualified_name()}: surface",
                message=status.message,
                hardware_id=str(values["bundle"]),
                values=[KeyValue(key=key, value=value) for key, value in status.values.items()],
            )
        ]
        diagnostics.publish(array)

    if estimator.imu is not None:
        node.create_subscription(Imu, "~/imu", lambda m: publish(estimator.on_imu(m)), qos_profile_sensor_data)
    if estimator.joints is not None:
        node.create_subscription(
            JointState, "~/joint_states", lambda m: publish(estimator.on_joint_state(m)), qos_profile_sensor_data
        )
    node.create_timer(DIAGNOSTIC_PERIOD, report)
    logger.info(f"classifying {', '.join(estimator.classes)} from {predictor.inputs.describe()}")
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
