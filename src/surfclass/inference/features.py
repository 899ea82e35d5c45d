"""From raw input channels to a bundle's feature columns, through the loaders' own derivation functions.

A bundle records the dataset definition it was trained on (loader, constants, views, feature sets)
and the prepare options. `input_plan` turns that record into an `InputPlan`: the raw input streams
(`Source`) the bundle reads, the raw channels each must provide, and the derived channels
(`Derivation`) computed from them, keyed on `definition["loader"]`:

- borealtc: `derive_energy_features` (Ke1, movedir, powerL/R from curL/R, velL/R). The `pro` view
  reads one stream, `motors` (6.5 Hz); the `imu` view reads `imu` (100 Hz, the clock: one window row
  per sample) and `motors`, put onto the IMU times as in prepare (zero-order hold by default);
- demo: the same as borealtc, with the motor view called `motors` (20 Hz);
- kedzierski: `derive_wheel_features` (estimated_power.k, side means, robot_omega) on one `imu`
  stream holding the 100 Hz grid channels (IMU, wheel_load.k and wheel_angular_velocity.k);
- belyaev-kushnarev: the no-filter sets, with Ke1, m{i}vol and m{i}pow from the generic derived
  kinds (the same energy functions and constants as the loader); the Kalman `_corr` sets are refused;
- spec: the spec's own derived entries (`surfclass.datasets.generic.derive`); a view on a stream
  clock reads its streams separately (the clock stream, the others aligned onto it as the spec
  says); a view on a uniform grid reads one frame already on that grid.

Every derivation is row-wise, so a stream computes it one sample at a time and gets the same
numbers. Input times are seconds on one clock shared by a bundle's streams, in a column `time`.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from surfclass.datasets.belyaev_kushnarev import CURRENT as BK_CURRENT
from surfclass.datasets.belyaev_kushnarev import MOTORS as BK_MOTORS
from surfclass.datasets.belyaev_kushnarev import SPEED as BK_SPEED
from surfclass.datasets.borealtc import DERIVED_COLUMNS as BOREALTC_DERIVED
from surfclass.datasets.borealtc import IMU_COLUMNS as BOREALTC_IMU
from surfclass.datasets.borealtc import PRO_COLUMNS as BOREALTC_PRO
from surfclass.datasets.borealtc import derive_energy_features
from surfclass.datasets.definition import DatasetDefinition, parse_definition
from surfclass.datasets.generic import derive
from surfclass.datasets.kedzierski import IMU_COLUMNS as KEDZIERSKI_IMU
from surfclass.datasets.kedzierski import derive_wheel_features
from surfclass.datasets.spec import UNIFORM, Derived
from surfclass.errors import ConfigError
from surfclass.features.align import align

TIME = "time"

Columns = dict[str, NDArray]


@dataclass(frozen=True)
class Source:
    """One raw input stream of a bundle: its name, nominal rate (Hz) and the raw channels it must give."""

    name: str
    rate: float
    columns: tuple[str, ...]
    #: how its samples are put onto the clock stream's times: None for the clock itself, else hold|linear|spline
    align: str | None = None
    #: how long after its last sample (s) it still covers clock rows, as prepare keeps them
    tail: float = 0.0


@dataclass(frozen=True)
class Derivation:
    """A row-wise computation of derived channels (`outputs`) from other channels (`inputs`)."""

    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    compute: Callable[[Columns], Columns]


@dataclass(frozen=True)
class InputPlan:
    """How a bundle's feature columns are computed from raw input streams."""

    loader: str
    #: the clock stream first (one window row per sample), then the streams aligned onto it
    sources: tuple[Source, ...]
    derivations: tuple[Derivation, ...]
    features: tuple[str, ...]

    @property
    def clock(self) -> Source:
        return self.sources[0]

    @property
    def aligned(self) -> tuple[Source, ...]:
        return self.sources[1:]

    def source(self, name: str) -> Source:
        """The source called `name`; a ConfigError lists the known ones."""
        for source in self.sources:
            if source.name == name:
                return source
        raise ConfigError(f"this bundle reads no stream {name!r}; its streams: {self.describe()}")

    def describe(self) -> str:
        """The streams as text, e.g. `imu (100 Hz: wx, wy, …) and motors (6.5 Hz: curL, …)`."""
        parts = [f"{s.name} ({s.rate:g} Hz: {', '.join(s.columns) or 'time only'})" for s in self.sources]
        return " and ".join(parts)


def _needed(features: Sequence[str], derivations: Sequence[Derivation]) -> tuple[list[Derivation], set[str]]:
    """The derivations the features need (in order) and the raw channels they and the features read."""
    wanted = set(features)
    kept: list[Derivation] = []
    for derivation in reversed(derivations):
        if wanted & set(derivation.outputs):
            kept.insert(0, derivation)
            wanted |= set(derivation.inputs)
    produced = {c for d in kept for c in d.outputs}
    return kept, wanted - produced


def _ordered(known: Sequence[str], wanted: set[str]) -> tuple[str, ...]:
    return tuple(c for c in known if c in wanted)


def _check_known(features: Sequence[str], known: set[str], dataset: str) -> None:
    unknown = [c for c in features if c not in known]
    if unknown:
        raise ConfigError(f"{dataset}: no known raw or derived channel {', '.join(unknown)}")


def _borealtc_plan(
    definition: DatasetDefinition, view: str, features: tuple[str, ...], options: dict, motor_view: str = "pro"
) -> InputPlan:
    derivation = Derivation(
        inputs=tuple(BOREALTC_PRO),
        outputs=tuple(BOREALTC_DERIVED),
        compute=lambda columns: derive_energy_features(columns, definition),
    )
    _check_known(features, {*BOREALTC_PRO, *BOREALTC_IMU, *BOREALTC_DERIVED}, definition.name)
    derivations, raw = _needed(features, [derivation])
    motors = Source("motors", definition.views[motor_view].rate, _ordered(BOREALTC_PRO, raw))
    if view == motor_view:
        sources: tuple[Source, ...] = (motors,)
    else:
        method = options.get("imu_alignment", "hold")
        imu = Source("imu", definition.views["imu"].rate, _ordered(BOREALTC_IMU, raw))
        # prepare keeps IMU rows up to one motor period after the last motor sample, for every alignment method
        sources = (imu, Source(motors.name, motors.rate, motors.columns, align=method, tail=1.0 / motors.rate))
    return InputPlan(definition.loader, sources, tuple(derivations), features)


def _kedzierski_plan(definition: DatasetDefinition, view: str, features: tuple[str, ...], options: dict) -> InputPlan:
    wheels = range(1, definition.loader_options["wheels"] + 1)
    servo = [f"wheel_load.{k}" for k in wheels] + [f"wheel_angular_velocity.{k}" for k in wheels]
    outputs = [f"estimated_power.{k}" for k in wheels] + ["mean_power_left", "mean_power_right", "robot_omega"]
    derivation = Derivation(
        inputs=tuple(servo),
        outputs=tuple(outputs),
        compute=lambda columns: derive_wheel_features(columns, definition),
    )
    _check_known(features, {*KEDZIERSKI_IMU, *servo, *outputs}, definition.name)
    derivations, raw = _needed(features, [derivation])
    source = Source(view, definition.views[view].rate, _ordered([*KEDZIERSKI_IMU, *servo], raw))
    return InputPlan(definition.loader, (source,), tuple(derivations), features)


def _spec_derivation(entry: Derived, definition: DatasetDefinition) -> Derivation:
    inputs = tuple(dict.fromkeys(c for columns in entry.inputs.values() for c in columns))
    return Derivation(inputs, entry.names, lambda columns: derive(entry, columns, definition))


def _bk_plan(definition: DatasetDefinition, view: str, features: tuple[str, ...], options: dict) -> InputPlan:
    filtered = [c for c in features if c.endswith("_corr")]
    if filtered:
        raise ConfigError(
            f"{definition.name}: the feature(s) {', '.join(filtered)} come from the per-motor Kalman filter, which "
            f"prepare runs over whole source files (state carried across runs); inference on raw channels supports "
            f"the no-filter feature sets only (set_1, set_2, set_3, set_4_extra)"
        )
    motor = {"armature_resistance": "armature_resistance", "back_emf_constant": "back_emf_constant"}
    inputs = {"currents": tuple(BK_CURRENT), "speeds": tuple(BK_SPEED)}
    entries = [
        Derived("motor_voltage", tuple(f"m{i}vol" for i in BK_MOTORS), inputs, motor),
        Derived("ke1", ("Ke1",), inputs, {**motor, "no_load_current": "no_load_current"}),
        Derived("electrical_power", tuple(f"m{i}pow" for i in BK_MOTORS), inputs, motor),
    ]
    derivations_all = [_spec_derivation(e, definition) for e in entries]
    raw_known = [*BK_CURRENT, *BK_SPEED, "movedir"]
    _check_known(features, {*raw_known, *(c for d in derivations_all for c in d.outputs)}, definition.name)
    derivations, raw = _needed(features, derivations_all)
    source = Source(view, definition.views[view].rate, _ordered(raw_known, raw))
    return InputPlan(definition.loader, (source,), tuple(derivations), features)


def _spec_plan(definition: DatasetDefinition, view: str, features: tuple[str, ...], options: dict) -> InputPlan:
    record = definition.loader_options
    plan = record["views"][view]
    streams = list(plan["align"]) if plan["clock"] == UNIFORM else [plan["clock"], *plan["align"]]
    stream_columns = {name: list(record["streams"][name]["columns"]) for name in streams}
    available = {c for columns in stream_columns.values() for c in columns}
    entries = []
    for raw_entry in record["derived"]:  # the entries prepare computes in this view: inputs available, in order
        entry = Derived(
            kind=raw_entry["kind"],
            names=tuple(raw_entry["names"]),
            inputs={role: tuple(columns) for role, columns in raw_entry["inputs"].items()},
            constants=dict(raw_entry["constants"]),
        )
        if all(c in available for columns in entry.inputs.values() for c in columns):
            entries.append(_spec_derivation(entry, definition))
            available.update(entry.names)
    _check_known(features, available, definition.name)
    derivations, raw = _needed(features, entries)
    if plan["clock"] == UNIFORM:
        every = [c for name in streams for c in stream_columns[name]]
        sources: tuple[Source, ...] = (Source(view, definition.views[view].rate, _ordered(every, raw)),)
    else:
        rates = record["rates"]
        sources = tuple(
            Source(
                name,
                float(rates[name]["rate"]),
                _ordered(stream_columns[name], raw),
                align=None if name == plan["clock"] else plan["align"][name],
                tail=1.0 / float(rates[name]["rate"]) if plan["align"].get(name) == "hold" else 0.0,
            )
            for name in streams
        )
    return InputPlan(definition.loader, sources, tuple(derivations), features)


PLANS: dict[str, Callable[[DatasetDefinition, str, tuple[str, ...], dict], InputPlan]] = {
    "borealtc": _borealtc_plan,
    "demo": partial(_borealtc_plan, motor_view="motors"),  # the simulator logs BorealTC's channels
    "kedzierski": _kedzierski_plan,
    "belyaev-kushnarev": _bk_plan,
    "spec": _spec_plan,
}


def input_plan(meta: dict[str, Any]) -> InputPlan:
    """The input plan of a bundle's metadata (bundle.json): streams, raw channels and derivations."""
    if "definition" not in meta:
        raise ConfigError(
            "this bundle records no dataset definition (trained by an older surfclass): it classifies feature "
            "windows only (predict_windows); train it again to predict from raw channels"
        )
    definition = parse_definition(meta["definition"], "bundle.json definition")
    if definition.loader not in PLANS:
        raise ConfigError(
            f"raw-channel inference does not support loader {definition.loader!r}; supported: {', '.join(PLANS)}"
        )
    features = tuple(meta["features"]["columns"])
    return PLANS[definition.loader](definition, meta["view"]["name"], features, meta.get("prepare_options") or {})


# --- reading input frames -------------------------------------------------------------------------------------


def is_numeric(dtype: Any) -> bool:
    """Integer or float (NumPy or pandas extension dtype); not bool, complex, text or time."""
    types = pd.api.types
    return types.is_numeric_dtype(dtype) and not types.is_bool_dtype(dtype) and not types.is_complex_dtype(dtype)


def _as_frame(data: Any, columns: Sequence[str] | None, source: Source) -> pd.DataFrame:
    """A DataFrame view of a frame, a structured array or a 2-D array with `columns`."""
    if isinstance(data, pd.DataFrame):
        if columns is not None:
            raise ConfigError(f"{source.name}: columns= is for arrays; a DataFrame has its own column names")
        return data
    array = np.asarray(data)
    if array.dtype.names is not None:
        if columns is not None:
            raise ConfigError(f"{source.name}: columns= is for plain arrays; a structured array names its fields")
        return pd.DataFrame({name: array[name] for name in array.dtype.names})
    if columns is None:
        raise ConfigError(
            f"{source.name}: a plain array needs columns= naming its {array.shape[-1] if array.ndim else 0} columns "
            f"(e.g. {', '.join([TIME, *source.columns])})"
        )
    columns = list(columns)
    if array.ndim != 2 or array.shape[1] != len(columns):
        raise ConfigError(
            f"{source.name}: expected a 2-D array with {len(columns)} columns (one per name in columns=), "
            f"got shape {array.shape}"
        )
    return pd.DataFrame(array, columns=columns)


def _missing_message(
    source: Source, missing: list[str], present: list[str], required: list[str], derived: Sequence[str]
) -> str:
    unused = [p for p in present if p not in required]
    hints = []
    for name in missing:
        same = [p for p in unused if p.lower() == name.lower()]
        close = difflib.get_close_matches(name, unused, n=1, cutoff=0.75)
        if same:
            hints.append(f"{name!r} (found {same[0]!r}: names are case-sensitive)")
        elif close:
            hints.append(f"{name!r} (is {close[0]!r} misnamed?)")
        else:
            hints.append(repr(name))
    expected = ", ".join([TIME, *source.columns] if TIME in missing else source.columns)
    text = f"{source.name} input lacks column(s) {', '.join(hints)}; the bundle reads the raw channels {expected}"
    if derived:
        text += f" (it computes {', '.join(derived)} from them)"
    return f"{text}; found {', '.join(present) or 'no columns'}"


@dataclass
class SourceData:
    """One stream's checked input: raw channels as float64 arrays, times (s) if given, and its row count."""

    columns: Columns
    time: NDArray | None
    length: int


def read_source(
    data: Any, source: Source, *, columns: Sequence[str] | None = None, need_time: bool, derived: Sequence[str] = ()
) -> SourceData:
    """Check one stream's input and return its raw channels and times.

    Rejects missing (or misnamed) columns, non-numeric dtypes, NaN or infinite values, and times that do
    not increase; `derived` names the channels computed from these, for the messages.
    """
    frame = _as_frame(data, columns, source)
    present = [str(c) for c in frame.columns]
    required = [*source.columns, TIME] if need_time else list(source.columns)
    missing = [c for c in required if c not in present]
    if missing:
        raise ConfigError(_missing_message(source, missing, present, required, derived))
    has_time = TIME in present
    read = [*source.columns, TIME] if has_time else list(source.columns)
    wrong = [f"{c} ({frame[c].dtype})" for c in read if not is_numeric(frame[c].dtype)]
    if wrong:
        raise ConfigError(
            f"{source.name} input: column(s) {', '.join(wrong)} are not numeric; expected integer or float values "
            f"(parse text and booleans to numbers first)"
        )
    out = {c: frame[c].to_numpy(np.float64, na_value=np.nan) for c in read}
    for name, values in out.items():
        bad = np.flatnonzero(~np.isfinite(values))
        if len(bad):
            row = int(bad[0])
            raise ConfigError(f"{source.name} input: column {name!r} holds {float(values[row])} at row {row}")
    time = out.pop(TIME) if has_time else None
    if time is not None:
        backwards = np.flatnonzero(np.diff(time) <= 0)
        if len(backwards):
            row = int(backwards[0]) + 1
            raise ConfigError(
                f"{source.name} input: time must increase; row {row} has {float(time[row])!r} after "
                f"{float(time[row - 1])!r}"
            )
    return SourceData(out, time, len(frame))


@dataclass
class FeatureFrame:
    """A bundle's feature channels for the rows of its clock stream that have data from every stream."""

    #: (rows, features) float32, in the bundle's column order: what the model's windows are cut from
    values: NDArray
    #: index of each row in the clock stream's input
    rows: NDArray
    #: time of each row (s), or None when the single input stream had no time column
    time: NDArray | None


def _derived_outputs(plan: InputPlan, source: Source) -> list[str]:
    columns = set(source.columns)
    return [c for d in plan.derivations if set(d.inputs) & columns for c in d.outputs]


def compute_features(plan: InputPlan, inputs: Mapping[str, Any], columns: Mapping[str, Sequence[str]]) -> FeatureFrame:
    """The feature channels of raw input streams (by source name), aligned and derived as prepare does.

    With several streams, the rows are those of the clock stream from the latest first sample of any
    stream to the earliest end of an aligned one (its last sample plus its `tail`).
    """
    unknown = sorted(set(inputs) - {s.name for s in plan.sources})
    absent = [s.name for s in plan.sources if s.name not in inputs]
    if unknown or absent:
        problem = f"unknown stream(s) {', '.join(unknown)}" if unknown else f"no input for {', '.join(absent)}"
        raise ConfigError(f"{problem}; this bundle reads {plan.describe()}")
    multi = len(plan.sources) > 1
    read = {
        s.name: read_source(
            inputs[s.name], s, columns=columns.get(s.name), need_time=multi, derived=_derived_outputs(plan, s)
        )
        for s in plan.sources
    }
    clock = read[plan.clock.name]
    table, time, rows = dict(clock.columns), clock.time, np.arange(clock.length)
    if multi:
        assert time is not None
        start = max(data.time[0] if data.length else np.inf for data in read.values())
        end = min(read[s.name].time[-1] + s.tail if read[s.name].length else -np.inf for s in plan.aligned)
        keep = (time >= start) & (time <= end)
        if clock.length and not keep.any():
            raise ConfigError(
                f"the input streams do not overlap in time; this bundle reads {plan.describe()}, with times in "
                f"seconds on one clock"
            )
        rows, time = rows[keep], time[keep]
        table = {c: v[keep] for c, v in table.items()}
        for source in plan.aligned:
            if source.columns:
                data = read[source.name]
                stacked = np.column_stack([data.columns[c] for c in source.columns])
                table.update(zip(source.columns, align(source.align, data.time, stacked, time).T, strict=True))
    for derivation in plan.derivations:
        if len(rows):
            table.update(derivation.compute({c: table[c] for c in derivation.inputs}))
        else:
            table.update({c: np.empty(0) for c in derivation.outputs})
    values = np.empty((len(rows), len(plan.features)), dtype=np.float32)
    for j, name in enumerate(plan.features):
        values[:, j] = table[name]
    return FeatureFrame(values=values, rows=rows, time=time)
