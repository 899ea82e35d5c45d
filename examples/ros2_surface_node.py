"""Example ROS 2 node (rclpy): live surface classification with a surfclass bundle.

An example only: ROS 2 is not a dependency of surfclass, and nothing imports this file. It needs a
sourced ROS 2 installation with `sensor_msgs`, `std_msgs` and `vision_msgs`, and surfclass installed
in the same Python:

    python examples/ros2_surface_node.py --ros-args -p bundle:=surfclass-work/runs/borealtc/<run> -p hop:=10

Inputs: one topic per input stream of the bundle (see `predictor.inputs.describe()`):
  ~/imu     sensor_msgs/Imu              (wx, wy, wz = angular_velocity; ax, ay, az = linear_acceleration),
                                         for an `imu` stream of these channels only (BorealTC, specs alike)
  ~/<name>  std_msgs/Float64MultiArray   for every other stream (e.g. ~/motors), `data` holding the stream's
                                         raw channels in its column order (BorealTC: curL, curR, velL, velR)
Output: ~/surface vision_msgs/Classification, every `hop` IMU (clock-stream) samples once a window is full:
one ObjectHypothesis (class_id, score) per class.

Samples are stamped with the node's clock when they arrive (set use_sim_time for bag playback), so all
streams share one clock, as the streaming predictor requires. A sample not later than the previous one
of its stream is dropped; a clock jump back by more than `reset_after` seconds (a bag loop) restarts
the stream. Parameters: bundle (required), hop (10), runtime (torch | onnx), frame_id (base_link),
reset_after (1.0).
"""

from __future__ import annotations

from typing import Any

IMU_CHANNELS = ("wx", "wy", "wz", "ax", "ay", "az")


def imu_sample(message: Any) -> dict[str, float]:
    """The BorealTC IMU channels of a sensor_msgs/Imu message."""
    w, a = message.angular_velocity, message.linear_acceleration
    return {"wx": w.x, "wy": w.y, "wz": w.z, "ax": a.x, "ay": a.y, "az": a.z}


class SurfaceClassifier:
    """Feeds the messages of a node's subscriptions to a streaming predictor and publishes its predictions."""

    def __init__(
        self, node: Any, predictor: Any, messages: dict[str, Any], hop: int, frame_id: str, reset_after: float
    ) -> None:
        self.node = node
        self.classes = predictor.classes
        self.stream = predictor.stream(hop=hop)
        self.multi = len(predictor.inputs.sources) > 1
        self.messages = messages
        self.frame_id = frame_id
        self.reset_after = reset_after
        self.last_time = {source.name: float("-inf") for source in predictor.inputs.sources}
        self.publisher = node.create_publisher(messages["Classification"], "~/surface", 10)
        for source in predictor.inputs.sources:
            if source.name == "imu" and set(source.columns) <= set(IMU_CHANNELS):
                node.create_subscription(messages["Imu"], "~/imu", lambda m: self.on_sample("imu", imu_sample(m)), 50)
            else:
                node.create_subscription(
                    messages["Float64MultiArray"],
                    f"~/{source.name}",
                    lambda m, name=source.name: self.on_sample(name, list(m.data)),
                    50,
                )
        node.get_logger().info(f"classifying {', '.join(self.classes)} from {predictor.inputs.describe()}")

    def on_sample(self, stream: str, sample: Any) -> None:
        """Push one sample, stamped now; publish the prediction when one is due."""
        from surfclass.errors import SurfclassError

        now = self.node.get_clock().now()
        t = now.nanoseconds * 1e-9
        if t < self.last_time[stream] - self.reset_after:
            self.node.get_logger().warning("the clock jumped back: restarting the stream")
            self.stream.reset()
            self.last_time = dict.fromkeys(self.last_time, float("-inf"))
        if t <= self.last_time[stream]:
            return
        self.last_time[stream] = t
        try:
            result = self.stream.push(t, sample, stream=stream if self.multi else None)
        except SurfclassError as exc:
            self.node.get_logger().warning(f"{stream} sample dropped: {exc}", throttle_duration_sec=5.0)
            return
        if result is None:
            return
        message = self.messages["Classification"]()
        message.header.stamp = now.to_msg()
        message.header.frame_id = self.frame_id
        hypothesis = self.messages["ObjectHypothesis"]
        scores = zip(self.classes, result.probabilities.tolist(), strict=True)
        message.results = [hypothesis(class_id=name, score=score) for name, score in scores]
        self.publisher.publish(message)


def main(args: list[str] | None = None) -> None:
    """Start the node; ROS 2 and the message packages are imported here only."""
    import rclpy
    from sensor_msgs.msg import Imu
    from std_msgs.msg import Float64MultiArray
    from vision_msgs.msg import Classification, ObjectHypothesis

    import surfclass
    from surfclass.inference.onnx import load_onnx

    rclpy.init(args=args)
    node = rclpy.create_node("surface_classifier")
    bundle = node.declare_parameter("bundle", "").value
    if not bundle:
        raise SystemExit("set the bundle parameter: --ros-args -p bundle:=<run directory>")
    runtime = node.declare_parameter("runtime", "torch").value
    predictor = load_onnx(bundle, threads=1) if runtime == "onnx" else surfclass.load(bundle)
    messages = {
        "Imu": Imu,
        "Float64MultiArray": Float64MultiArray,
        "Classification": Classification,
        "ObjectHypothesis": ObjectHypothesis,
    }
    SurfaceClassifier(
        node,
        predictor,
        messages,
        hop=node.declare_parameter("hop", 10).value,
        frame_id=node.declare_parameter("frame_id", "base_link").value,
        reset_after=node.declare_parameter("reset_after", 1.0).value,
    )
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
