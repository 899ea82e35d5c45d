"""A small simulator of a skid-steer (differential-drive) robot on five surfaces: the source logs of `demo`.

A run drives laps of a course of segments (straight, curves to either side, spin in place, reverse,
stop) in random order, each with a commanded linear speed v and yaw rate ω taken from a few presets;
the body follows the commands ramped in over `Robot.ramp_time` and through a first-order lag. The
surface acts through its `Surface` properties:

- rolling resistance C_rr: a force C_rr·m·g against the wheels' motion, shared by both sides;
- turning resistance μ: skidding the wheels sideways costs a moment μ·m·g·W/4 (W the wheelbase),
  which the outer side pushes and the inner side brakes against, M/B each (B the track);
- slip: the wheels turn faster than the ground passes, by the slip ratio s (wheel speed = ground
  speed / (1 − s)), and a turn needs a wider wheel-speed difference, by the skid factor χ (the
  sides run at v ∓ ω·χ·B/2);
- vibration: noise in the surface's frequency band, its amplitude proportional to the wheel speed;
  it changes the normal force and shakes the body, so it also ripples the currents.

Motors (20 Hz): each side's current I = I_nl·tanh(ω_m/ω_0) + τ/K_t, with τ = F·r/N the motor torque for
the side's force F (rolling + acceleration + turning) and ω_m the motor shaft speed, logged as a
magnitude through a first-order lag with noise; wheel speeds (m/s) come from the encoders with noise.
IMU (100 Hz): gyro wx, wy = vibration, wz = the body's yaw rate; accelerometer ax = dv/dt, ay = v·ω,
az = g, with gravity tilted by the run's slope; every channel has vibration, noise and (gyro) a bias.

Runs differ in payload, tyre pressure (scales C_rr and slip), vibration amplitude, slope and gyro
bias, and C_rr changes slowly along a run (patches of terrain). Randomness comes only from
`numpy.random.default_rng`, seeded per run, so a seed gives byte-identical files.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
from numpy.typing import NDArray
from pyarrow import csv as pa_csv

from surfclass.errors import ConfigError
from surfclass.io import replacing

MOTOR_RATE = 20.0  # Hz
IMU_RATE = 100.0  # Hz, also the simulation step
GRAVITY = 9.81  # m/s²
DECIMALS = 5  # of every logged value
#: Coulomb friction (rolling, skidding) is smoothed with tanh below these speeds: no jump at rest
FRICTION_SPEED = 0.05  # m/s
FRICTION_TURN = 0.1  # rad/s
#: vibration per IMU channel relative to the vertical acceleration (gyro: rad/s per m/s²)
VIBRATION_AXES = {"wx": 0.1, "wy": 0.1, "ax": 0.4, "ay": 0.4, "az": 1.0}


@dataclass(frozen=True)
class Robot:
    """The simulated robot: geometry, drive train, controller and sensor noise."""

    mass: float = 50.0  # kg, without payload
    wheel_radius: float = 0.1  # m
    gear_ratio: float = 20.0
    track: float = 0.5  # m, between the sides
    wheelbase: float = 0.35  # m, front to rear axle
    torque_constant: float = 0.05  # N·m/A, equal to the back-EMF constant in V·s/rad
    armature_resistance: float = 0.4  # ohm; currents are logged, the dataset derives the voltage with it
    no_load_current: float = 0.6  # A, drawn by a freely spinning motor
    no_load_speed: float = 20.0  # rad/s, motor speed by which the no-load current is reached (tanh)
    nominal_skid: float = 1.5  # skid factor of the dataset's effective track
    ramp_time: float = 1.5  # s, over which a change of command is ramped in (the acceleration limit)
    speed_lag: float = 0.15  # s, time constant of the body's response to the ramped commands
    current_lag: float = 0.05  # s, time constant of the current sensor
    current_noise: float = 0.05  # A
    speed_noise: float = 0.01  # m/s
    accel_noise: float = 0.05  # m/s²
    gyro_noise: float = 0.01  # rad/s

    @property
    def effective_track(self) -> float:
        """Track that turns wheel speeds into the yaw rate on a surface of the nominal skid factor (m)."""
        return self.track * self.nominal_skid


@dataclass(frozen=True)
class Surface:
    """How a surface loads the drive train, lets the wheels slip and shakes the robot."""

    rolling_resistance: float  # C_rr
    turn_resistance: float  # μ of the lateral skid
    slip: float  # longitudinal slip ratio s
    skid: float  # χ: wheel-speed difference needed per yaw rate, relative to the track
    band: tuple[float, float]  # Hz, where the vibration lies
    vibration: float  # m/s² (RMS, vertical) at a wheel speed of 1 m/s


#: C_rr grows from surface to surface while μ orders them differently, so a turn on one surface can draw
#: the current of straight driving on another; neighbouring vibration bands overlap.
SURFACES: dict[str, Surface] = {
    "asphalt": Surface(0.025, 0.55, 0.01, 1.60, (20.0, 32.0), 0.30),
    "carpet": Surface(0.050, 0.75, 0.02, 1.70, (4.0, 9.0), 0.25),
    "grass": Surface(0.140, 0.65, 0.07, 1.35, (7.0, 14.0), 0.50),
    "gravel": Surface(0.090, 0.50, 0.05, 1.45, (12.0, 24.0), 0.90),
    "snow": Surface(0.210, 0.30, 0.12, 1.20, (2.0, 6.0), 0.40),
}
ROBOT = Robot()


@dataclass(frozen=True)
class Conditions:
    """What differs between runs on one surface. The defaults are the nominal robot on level ground."""

    payload: float = 0.0  # kg
    tyre: float = 1.0  # scales C_rr and slip (soft tyres: more of both)
    vibration: float = 1.0  # scales the vibration amplitude
    roll: float = 0.0  # rad, slope of the ground
    pitch: float = 0.0  # rad
    gyro_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)  # rad/s


@dataclass(frozen=True)
class Segment:
    """A stretch of constant commands."""

    duration: float  # s
    speed: float  # m/s
    turn: float  # rad/s, counter-clockwise positive


@dataclass(frozen=True)
class Manoeuvre:
    """A kind of segment: its duration range and the presets its commands take."""

    duration: tuple[float, float]  # s
    speeds: tuple[float, ...]  # m/s
    turns: tuple[float, ...]  # rad/s, magnitude


#: the operator drives with a few speed and turn presets, the same on every surface
MANOEUVRES = {
    "straight": Manoeuvre((5.0, 12.0), (0.4, 0.7, 1.0), (0.0,)),
    "curve": Manoeuvre((4.0, 8.0), (0.5, 0.8), (0.3, 0.6)),
    "spin": Manoeuvre((3.0, 5.0), (0.0,), (0.6,)),
    "reverse": Manoeuvre((3.0, 5.0), (-0.4,), (0.0,)),
    "stop": Manoeuvre((1.0, 3.0), (0.0,), (0.0,)),
}
#: one lap of the course (about 40 s), driven in a random order: its two curves go one to each side
LAP = ("straight", "straight", "curve", "curve", "spin", "reverse", "stop")


def draw_conditions(rng: np.random.Generator) -> Conditions:
    """Random run conditions: payload 0–8 kg, tyres ±10 %, vibration ±15 %, slopes of about 1°."""
    return Conditions(
        payload=float(rng.uniform(0.0, 8.0)),
        tyre=float(rng.uniform(0.9, 1.1)),
        vibration=float(rng.uniform(0.85, 1.15)),
        roll=float(rng.normal(0.0, 0.02)),
        pitch=float(rng.normal(0.0, 0.02)),
        gyro_bias=tuple(float(b) for b in rng.normal(0.0, 0.005, size=3)),
    )


def drive_plan(rng: np.random.Generator, seconds: float) -> list[Segment]:
    """Laps of the course (`LAP`) covering `seconds`, after one second at rest."""
    plan = [Segment(1.0, 0.0, 0.0)]
    while sum(s.duration for s in plan) <= seconds:
        curve_sides = iter(rng.permutation([-1.0, 1.0]))
        for name in rng.permutation(LAP):
            kind = MANOEUVRES[name]
            side = next(curve_sides) if name == "curve" else rng.choice([-1.0, 1.0])
            duration = round(rng.uniform(*kind.duration) * IMU_RATE) / IMU_RATE  # whole simulation steps
            plan.append(Segment(duration, float(rng.choice(kind.speeds)), float(side * rng.choice(kind.turns))))
    return plan


def lowpass(values: NDArray, time_constant: float, rate: float = IMU_RATE) -> NDArray:
    """First-order lag y' = (x − y) / T along the first axis, discretised at `rate`, starting from zero."""
    alpha = 1.0 / (1.0 + time_constant * rate)
    from scipy.signal import lfilter  # local: keeps `import surfclass` light

    return lfilter([alpha], [1.0, alpha - 1.0], values, axis=0)


def ramp(values: NDArray, seconds: float, rate: float = IMU_RATE) -> NDArray:
    """Causal moving average over `seconds`: steps become linear ramps, starting from zero."""
    width = max(1, round(seconds * rate))
    return np.convolve(values, np.full(width, 1.0 / width))[: len(values)]


def band_noise(rng: np.random.Generator, count: int, band: tuple[float, float], rate: float = IMU_RATE) -> NDArray:
    """White noise kept only within `band` (Hz), scaled to unit variance on average."""
    spectrum = np.fft.rfft(rng.standard_normal(count))
    frequency = np.fft.rfftfreq(count, 1.0 / rate)
    kept = (frequency >= band[0]) & (frequency <= band[1])
    spectrum[~kept] = 0.0
    # share of the white noise's variance that the kept bins carry (inner bins count twice, Parseval)
    weight = np.where((frequency == 0) | (2 * np.arange(len(frequency)) == count), 1.0, 2.0)
    share = weight[kept].sum() / count
    if share == 0:
        raise ConfigError(f"no frequency of a {count}-sample signal at {rate:g} Hz lies in {band[0]:g}–{band[1]:g} Hz")
    return np.fft.irfft(spectrum, count) / np.sqrt(share)


def commands(plan: list[Segment], count: int) -> tuple[NDArray, NDArray]:
    """Commanded speed and yaw rate at each of `count` simulation steps."""
    steps = [round(s.duration * IMU_RATE) for s in plan]
    speed = np.repeat([s.speed for s in plan], steps)
    turn = np.repeat([s.turn for s in plan], steps)
    if len(speed) < count:
        raise ConfigError(f"the drive plan covers {len(speed)} simulation steps, fewer than the run's {count}")
    return speed[:count], turn[:count]


def side_currents(
    wheel: NDArray,
    speed: NDArray,
    turn: NDArray,
    rolling: NDArray,
    mass: float,
    shake: dict[str, NDArray],
    surface: Surface,
    robot: Robot,
) -> NDArray:
    """Signed motor current of each side (rows, 2): no-load current plus the torque for the side's force.

    `rolling` is C_rr at each step. The vibration (`shake`, m/s²) changes the normal force (vertical) and
    has to be pushed by the wheels (longitudinal).
    """
    dt = 1.0 / IMU_RATE
    load = mass * (GRAVITY + shake["az"])
    inertia = mass * (robot.track**2 + robot.wheelbase**2) / 12  # yaw inertia of a uniform box, kg·m²
    skid_moment = surface.turn_resistance * load * robot.wheelbase / 4 * np.tanh(turn / FRICTION_TURN)
    moment = skid_moment + inertia * np.gradient(turn, dt)
    push = mass * (np.gradient(speed, dt) + shake["ax"]) / 2
    rolling_force = (rolling * load / 2)[:, None] * np.tanh(wheel / FRICTION_SPEED)
    force = rolling_force + push[:, None] + np.stack([-moment, moment], axis=1) / robot.track
    shaft_speed = wheel / robot.wheel_radius * robot.gear_ratio
    torque = force * robot.wheel_radius / robot.gear_ratio
    return robot.no_load_current * np.tanh(shaft_speed / robot.no_load_speed) + torque / robot.torque_constant


def vibration(
    wheel_speed: NDArray, surface: Surface, conditions: Conditions, rng: np.random.Generator
) -> dict[str, NDArray]:
    """The surface's vibration on each IMU channel (`VIBRATION_AXES`), proportional to the wheel speed."""
    amplitude = surface.vibration * conditions.vibration * wheel_speed
    return {c: w * amplitude * band_noise(rng, len(wheel_speed), surface.band) for c, w in VIBRATION_AXES.items()}


def imu_log(
    time: NDArray,
    speed: NDArray,
    turn: NDArray,
    shake: dict[str, NDArray],
    conditions: Conditions,
    rng: np.random.Generator,
    robot: Robot,
) -> pd.DataFrame:
    """The IMU at every simulation step: body motion, gravity on the slope, vibration, noise and bias."""
    roll, pitch = conditions.roll, conditions.pitch
    motion = {
        "wx": conditions.gyro_bias[0],
        "wy": conditions.gyro_bias[1],
        "wz": turn + conditions.gyro_bias[2],
        "ax": np.gradient(speed, 1.0 / IMU_RATE) + GRAVITY * np.sin(pitch),
        "ay": speed * turn - GRAVITY * np.sin(roll) * np.cos(pitch),
        "az": GRAVITY * np.cos(roll) * np.cos(pitch),
    }
    columns = {"time": time}
    for channel, value in motion.items():
        noise = robot.gyro_noise if channel.startswith("w") else robot.accel_noise
        columns[channel] = value + shake.get(channel, 0.0) + rng.normal(0.0, noise, len(time))
    return pd.DataFrame(columns)


def simulate_run(
    surface: Surface,
    plan: list[Segment],
    conditions: Conditions,
    rng: np.random.Generator,
    seconds: float,
    robot: Robot = ROBOT,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """One run of `seconds`: the motor log (time, curL, curR, velL, velR) and the IMU log (time, wx … az)."""
    count = round(seconds * IMU_RATE) + 1
    speed_command, turn_command = commands(plan, count)
    speed = lowpass(ramp(speed_command, robot.ramp_time), robot.speed_lag)
    turn = lowpass(ramp(turn_command, robot.ramp_time), robot.speed_lag)
    slip = surface.slip * conditions.tyre
    half_turn = turn * surface.skid * robot.track / 2
    wheel = np.stack([speed - half_turn, speed + half_turn], axis=1) / (1.0 - slip)  # left, right (m/s)
    shake = vibration(np.abs(wheel).mean(axis=1), surface, conditions, rng)

    rolling = surface.rolling_resistance * conditions.tyre * (1.0 + 0.04 * band_noise(rng, count, (0.0, 0.1)))
    mass = robot.mass + conditions.payload
    current = side_currents(wheel, speed, turn, rolling, mass, shake, surface, robot)
    current = lowpass(current, robot.current_lag)
    current = np.abs(current + rng.normal(0.0, robot.current_noise, current.shape))
    encoders = wheel + rng.normal(0.0, robot.speed_noise, wheel.shape)
    time = np.arange(count) / IMU_RATE
    every = round(IMU_RATE / MOTOR_RATE)
    motors = pd.DataFrame(
        {
            "time": time[::every],
            "curL": current[::every, 0],
            "curR": current[::every, 1],
            "velL": encoders[::every, 0],
            "velR": encoders[::every, 1],
        }
    )
    return motors, imu_log(time, speed, turn, shake, conditions, rng, robot)


def write_csv(path: Path, frame: pd.DataFrame) -> None:
    """Write a log as CSV with values rounded to `DECIMALS` places, atomically."""
    table = pa.Table.from_pandas(frame.round(DECIMALS), preserve_index=False)
    with replacing(path, suffix=".csv") as tmp, open(tmp, "wb") as handle:
        handle.write((",".join(frame.columns) + "\n").encode())
        pa_csv.write_csv(table, handle, pa_csv.WriteOptions(include_header=False))


def write_demo_logs(folder: Path, seed: int = 0, runs_per_surface: int = 6, seconds: float = 45.0) -> list[Path]:
    """Simulate `runs_per_surface` runs of `seconds` on every surface and write their logs under `folder`.

    Layout: `<folder>/<surface>/motors_XX.csv` (20 Hz) and `imu_XX.csv` (100 Hz), XX the run index.
    Each run draws from its own generator, `default_rng([seed, surface, run])`, so the same seed gives
    byte-identical files and more runs leave the first ones unchanged. Returns the files written.
    """
    written = []
    for surface_index, (name, surface) in enumerate(SURFACES.items()):
        for run in range(runs_per_surface):
            rng = np.random.default_rng([seed, surface_index, run])
            conditions = draw_conditions(rng)
            plan = drive_plan(rng, seconds)
            motors, imu = simulate_run(surface, plan, conditions, rng, seconds)
            for stream, frame in (("motors", motors), ("imu", imu)):
                path = Path(folder) / name / f"{stream}_{run:02d}.csv"
                write_csv(path, frame)
                written.append(path)
    return written
