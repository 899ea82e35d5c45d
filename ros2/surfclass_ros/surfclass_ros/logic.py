"""From ROS 2 messages to surfclass stream samples and back, without rclpy (usable and testable without ROS).

Messages are read by attribute only, so anything shaped like them works:

- `sensor_msgs/Imu` gives the `imu` stream: wx, wy, wz = angular_velocity (rad/s), ax, ay, az =
  linear_acceleration (m/s²);
- `sensor_msgs/JointState` gives the bundle's other stream (BorealTC: `motors` = curL, curR, velL, velR), one
  channel per entry of a joint mapping: channel ← scale × `<field>[i]` of the joint `name[i]`, where field is
  position, velocity or effort. The ROS parameters `joints.<channel>` ("<joint>/<field>", e.g.
  "left_wheel_joint/effort") and `scales.<channel>` (e.g. 1/k_t to turn a torque into the motor current the
  bundle was trained on, -1.0 for a mirrored wheel) hold it.

A sample's time is its `header.stamp` (not its arrival), so bag playback and late messages give the
predictions of the logged data; the stream's `delay` lets clock-stream (IMU) samples wait that long for the
joint states of their time. A sample the stream refuses (late, out of order, off-rate, not finite, a missing
joint) is dropped with a reason, which the diagnostics report; stamps jumping back by more than `reset_after`
seconds (a bag loop) restart the stream.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from numpy.typing import NDArray

from surfclass.errors import ConfigError, SurfclassError
from surfclass.inference.features import InputPlan, Source

if TYPE_CHECKING:
    from surfclass.inference.predictor import BasePredictor

#: the channels of an `imu` stream that a sensor_msgs/Imu message gives
IMU_CHANNELS = ("wx", "wy", "wz", "ax", "ay", "az")
#: the sensor_msgs/JointState fields a channel may read
JOINT_FIELDS = ("position", "velocity", "effort")
#: the joint mapping of a differential-drive robot for the BorealTC motor channels
DEFAULT_JOINTS = {
    "curL": "left_wheel_joint/effort",
    "curR": "right_wheel_joint/effort",
    "velL": "left_wheel_joint/velocity",
    "velR": "right_wheel_joint/velocity",
}
#: the node's parameters and their defaults (config/params.yaml sets the same ones)
PARAMETERS: dict[str, Any] = {
    "bundle": "",  # a .onnx file exported by surfclass, or a bundle directory
    "hop": 10,  # a prediction every `hop` IMU samples once a window is full
    "threads": 1,  # onnxruntime intra-op threads (0: its default)
    "delay": 0.05,  # seconds an IMU sample waits for the joint states of its time
    "reset_after": 1.0,  # stamps jumping back by more than this (s) restart the stream
    "frame_id": "base_link",  # frame_id of the published classifications
    "reject": True,  # publish `unknown` when the window's score is below the bundle's threshold
    "smoothing": "",  # "ema[:SECONDS]" or "hmm[:SWITCHES_PER_SECOND]" over consecutive estimates; "" for none
    **{f"joints.{channel}": source for channel, source in DEFAULT_JOINTS.items()},
    **{f"scales.{channel}": 1.0 for channel in DEFAULT_JOINTS},
}


class MessageError(ValueError):
    """A message that cannot give a sample (e.g. a JointState lacking a mapped joint)."""


@dataclass(frozen=True)
class JointChannel:
    """Where one stream channel comes from in a sensor_msgs/JointState message."""

    joint: str
    field: str
    scale: float = 1.0

    def __post_init__(self) -> None:
        if self.field not in JOINT_FIELDS:
            raise ConfigError(f"joint field must be one of {', '.join(JOINT_FIELDS)}; got {self.field!r}")
        if not self.joint:
            raise ConfigError("a joint mapping needs a joint name")
        if not math.isfinite(self.scale):
            raise ConfigError(f"the scale of {self.joint}/{self.field} must be finite, got {self.scale!r}")

    @classmethod
    def parse(cls, text: str, scale: float = 1.0) -> JointChannel:
        """From "<joint>/<field>" (the joint name may hold slashes: the last one separates the field)."""
        joint, slash, name = str(text).rpartition("/")
        if not slash:
            raise ConfigError(f"expected <joint>/<field> with field one of {', '.join(JOINT_FIELDS)}; got {text!r}")
        return cls(joint, name, float(scale))


def joint_mapping(parameters: Mapping[str, Any], channels: Sequence[str]) -> dict[str, JointChannel]:
    """The mapping of `channels` from the flat node parameters `joints.<channel>` and `scales.<channel>`."""
    unmapped = [c for c in channels if not parameters.get(f"joints.{c}")]
    if unmapped:
        raise ConfigError(
            f"set the joint of {', '.join(unmapped)}: " + ", ".join(f"-p joints.{c}:=<joint>/<field>" for c in unmapped)
        )
    return {c: JointChannel.parse(parameters[f"joints.{c}"], parameters.get(f"scales.{c}", 1.0)) for c in channels}


def stamp_seconds(header: Any) -> float:
    """A std_msgs/Header's stamp (sec + nanosec) in seconds."""
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def stamp_parts(seconds: float) -> tuple[int, int]:
    """(sec, nanosec) of a time in seconds, for a builtin_interfaces/Time (to float64 precision)."""
    sec = math.floor(seconds)
    nanosec = round((seconds - sec) * 1e9)  # the fraction is exact: no rounding of sec x 1e9 beyond 2**53
    return (sec + 1, 0) if nanosec == 1_000_000_000 else (sec, nanosec)


def imu_sample(message: Any) -> dict[str, float]:
    """The IMU channels of a sensor_msgs/Imu message."""
    w, a = message.angular_velocity, message.linear_acceleration
    return {"wx": w.x, "wy": w.y, "wz": w.z, "ax": a.x, "ay": a.y, "az": a.z}


def joint_sample(message: Any, mapping: Mapping[str, JointChannel]) -> dict[str, float]:
    """The mapped channels of a sensor_msgs/JointState message; a MessageError when a joint or value is missing."""
    index = {name: i for i, name in enumerate(message.name)}
    missing = sorted({source.joint for source in mapping.values()} - index.keys())
    if missing:
        present = ", ".join(message.name) or "none"
        raise MessageError(f"joint_states lacks the joint {', '.join(missing)} (its joints: {present})")
    sample: dict[str, float] = {}
    for channel, source in mapping.items():
        values, i = getattr(message, source.field), index[source.joint]
        if i >= len(values):
            raise MessageError(
                f"joint_states gives no {source.field} of {source.joint} (for {channel}): "
                f"{len(values)} {source.field} values for {len(message.name)} joints"
            )
        sample[channel] = float(values[i]) * source.scale
    return sample


def split_streams(plan: InputPlan) -> tuple[Source | None, Source | None]:
    """(the stream Imu messages feed, the stream JointState messages feed) of a bundle; either may be None."""
    imu = next((s for s in plan.sources if s.name == "imu" and set(s.columns) <= set(IMU_CHANNELS)), None)
    others = [s for s in plan.sources if s is not imu]
    if len(others) > 1:
        raise ConfigError(f"this bundle reads {plan.describe()}; the node feeds one IMU and one JointState stream")
    return imu, others[0] if others else None


@dataclass(frozen=True)
class Estimate:
    """The surface at one clock-stream sample: its time (s), the class name (`unknown` when rejected), the class
    probabilities and the score rejection compares with the threshold (the top probability, or the Mahalanobis
    score of a bundle trained with `--rejection mahalanobis`)."""

    time: float
    label: str
    probabilities: NDArray
    score: float = math.nan


def hypotheses(estimate: Estimate, classes: Sequence[str]) -> list[tuple[str, float]]:
    """The (class_id, score) pairs of a published Classification: every class with its probability, after
    (`unknown`, its score) when the estimate was rejected."""
    scores = list(zip(classes, estimate.probabilities.tolist(), strict=True))
    return [("unknown", float(estimate.score)), *scores] if estimate.label == "unknown" else scores


@dataclass(frozen=True)
class Update:
    """What one message gave: the estimates it released, or why its sample was refused."""

    estimates: list[Estimate] = field(default_factory=list)
    refused: str | None = None


@dataclass(frozen=True)
class Diagnostic:
    """A diagnostic_msgs/DiagnosticStatus in plain values: level "OK" or "WARN", a message, key-values."""

    level: str
    message: str
    values: dict[str, str]


@dataclass
class _Counts:
    accepted: int = 0
    refused: int = 0
    estimates: int = 0
    last_refusal: str | None = None


class SurfaceEstimator:
    """Feeds Imu and JointState messages to a bundle's streaming predictor, by their stamps."""

    def __init__(
        self,
        predictor: BasePredictor,
        mapping: Mapping[str, JointChannel] | None = None,
        hop: int = 10,
        delay: float = 0.05,
        reset_after: float = 1.0,
        reject: bool = False,
        smoothing: str | None = None,
    ) -> None:
        self.classes = list(predictor.classes)
        self.imu, self.joints = split_streams(predictor.inputs)
        self.mapping = dict(mapping or {})
        if self.joints is not None:
            unmapped = [c for c in self.joints.columns if c not in self.mapping]
            if unmapped:
                raise ConfigError(f"the joint mapping lacks {', '.join(unmapped)} of the {self.joints.name} stream")
            self.mapping = {c: self.mapping[c] for c in self.joints.columns}
        self.stream = predictor.stream(hop=hop, delay=delay, reject=reject, smoothing=smoothing or None)
        self.reset_after = float(reset_after)
        self._multi = len(predictor.inputs.sources) > 1
        self._last = {s.name: -math.inf for s in predictor.inputs.sources}
        self._total, self._period = _Counts(), _Counts()
        self._latest: Estimate | None = None

    def on_imu(self, message: Any) -> Update:
        """Push a sensor_msgs/Imu message's sample."""
        if self.imu is None:
            return self._refuse("this bundle reads no IMU stream")
        return self._push(self.imu, message, lambda: imu_sample(message))

    def on_joint_state(self, message: Any) -> Update:
        """Push a sensor_msgs/JointState message's mapped sample."""
        if self.joints is None:
            return self._refuse("this bundle reads no joint stream")
        return self._push(self.joints, message, lambda: joint_sample(message, self.mapping))

    def _push(self, source: Source, message: Any, sample: Callable[[], dict[str, float]]) -> Update:
        try:
            t = stamp_seconds(message.header)
            if t < self._last[source.name] - self.reset_after:
                self.reset()
                self._note(f"{source.name} stamps jumped back to {t!r}: the stream restarted")
            released = self.stream.feed(t, sample(), stream=source.name if self._multi else None)
        except (MessageError, SurfclassError) as exc:
            return self._refuse(f"{source.name} sample refused: {exc}")
        self._last[source.name] = t
        estimates = [Estimate(time, p.label, p.probabilities, p.score) for time, p in released]
        for counts in (self._total, self._period):
            counts.accepted += 1
            counts.estimates += len(estimates)
        if estimates:
            self._latest = estimates[-1]
        return Update(estimates)

    def reset(self) -> None:
        """Forget all samples (the counts stay)."""
        self.stream.reset()
        self._last = dict.fromkeys(self._last, -math.inf)

    def _note(self, reason: str) -> None:
        for counts in (self._total, self._period):
            counts.last_refusal = reason

    def _refuse(self, reason: str) -> Update:
        for counts in (self._total, self._period):
            counts.refused += 1
        self._note(reason)
        return Update(refused=reason)

    def diagnostic(self) -> Diagnostic:
        """The status since the previous call: WARN with the reason when samples were refused (or the stream
        restarted) or none arrived, else OK."""
        period, self._period = self._period, _Counts()
        if period.last_refusal is not None:
            level = "WARN"
            message = period.last_refusal if not period.refused else f"{period.refused} refused: {period.last_refusal}"
        elif not period.accepted:
            level, message = "WARN", "no samples received"
        else:
            level = "OK"
            message = f"surface {self._latest.label}" if self._latest else "filling the first window"
        values = {
            "samples": str(self._total.accepted),
            "refused": str(self._total.refused),
            "estimates": str(self._total.estimates),
            "last refusal": self._total.last_refusal or "",
        }
        if self._latest is not None:
            values["surface"] = self._latest.label
            values["time"] = f"{self._latest.time:.6f}"
            values.update({f"p_{c}": f"{p:.4f}" for c, p in zip(self.classes, self._latest.probabilities, strict=True)})
        return Diagnostic(level, message, values)
