"""The robot spec: a declarative YAML description of any robot's CSV logs, checked before any data is read.

Top-level keys (see `examples/my_robot.yaml` for an annotated example):

- `name` (required, becomes `<workdir>/prepared/<name>`), `title`, `licence`, `home`;
- `source`: default source folder, relative to the spec file (`--source` overrides it);
- `classes`: optional, alphabetical (label codes follow it); default: the labels found, sorted;
  `exclude`: labels whose runs are left out;
- `streams` (required): one CSV file per run and stream. `file` is a glob relative to the source
  folder with `*` where runs differ; the first stream's files define the runs (a run's name is its
  `*` values joined by `/`), every other stream has as many `*` and is found by the same values.
  `time` (column), `time_unit` (s | ms | us | ns), `rate` (Hz, at most `MAX_RATE`; declared or inferred
  from the median step, checked in every run within `rate_tolerance`), `columns` (canonical name: source column, or
  {column, scale}; a list keeps the names), `sep`, `optional` (a missing file leaves the run out of
  the views that need the stream instead of failing);
- `label` (required): `{from: folder, level}` (the folder at index `level`, from 0, of the first
  stream's `file`; it must have a `*`), `{from: column, stream, column}` (constant within a run)
  or `{from: mapping, file, run_column, label_column}` (a CSV in the source folder);
- `views` (required): `{clock: <stream> | uniform, rate (uniform only; at most `MAX_RATE` and
  `MAX_UNIFORM_ROWS` rows per run), align: {<stream>: hold | linear | spline}, description}`;
- `constants`: `{<name>: {value, unit, source}}`, as in the built-in definitions;
- `derived`: a list of `{name, kind, <inputs>, constants}`; kinds in `KINDS`, computed in every view
  that has their inputs, in list order (a later one may use an earlier one's output);
- `feature_sets` (required): `{<name>: {view, columns}}`.

Names of the dataset, streams, views and feature sets become file names: see `surfclass.names`.
Unknown keys are errors. Every error names the spec file and the key path, e.g.
`my_robot.yaml: streams.motors.time_unit: expected one of s, ms, us, ns; got 'sec'`.
"""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import yaml

from surfclass.datasets.definition import DEFAULT_WINDOW_SECONDS, Constant, FeatureSet, builtin_definitions
from surfclass.errors import ConfigError
from surfclass.features.align import ALIGN_METHODS
from surfclass.io import read_utf8
from surfclass.names import check_name

TICKS_PER_SECOND = {"s": 1, "ms": 1_000, "us": 1_000_000, "ns": 1_000_000_000}
UNIFORM = "uniform"
LABEL_SOURCES = ("folder", "column", "mapping")
RESERVED_COLUMNS = ("run", "label", "time")
SAFE_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")
DEFAULT_RATE_TOLERANCE = 0.05
#: the highest stream or view rate (Hz) a spec may declare
MAX_RATE = 100_000.0
#: the most rows one run may have in a uniform view (bounds the memory a high `rate` takes)
MAX_UNIFORM_ROWS = 20_000_000

#: Constants of the DC motor model U = I·R·sign(ω) + Ke·ω, needed where a kind gets `speeds`.
MOTOR_CONSTANTS = ("armature_resistance", "back_emf_constant")
#: Shaft speed ω = v / wheel_radius · gear_ratio; each factor applies only where that constant is defined.
SHAFT_CONSTANTS = ("wheel_radius", "gear_ratio")


@dataclass(frozen=True)
class Kind:
    """A derived-feature kind: its input roles, outputs and constants."""

    required: tuple[str, ...]
    #: exactly one of these roles must be given (e.g. speeds, or measured voltages)
    either: tuple[str, ...] = ()
    #: outputs: one per column of this role; None: one output
    per_column: str | None = None
    #: roles whose column lists must all have the same length
    paired: tuple[str, ...] = ()
    constants: tuple[str, ...] = ()


KINDS = {
    # Ke = Σ|U·I| / (I_nl·Σ|U|) (paper eq. 1)
    "ke1": Kind(
        ("currents",),
        either=("speeds", "voltages"),
        paired=("currents", "speeds", "voltages"),
        constants=("no_load_current",),
    ),
    # U = I·R·sign(ω) + Ke·ω per motor
    "motor_voltage": Kind(("currents", "speeds"), per_column="currents", paired=("currents", "speeds")),
    # |U|·|I| per motor
    "electrical_power": Kind(
        ("currents",), either=("speeds", "voltages"), per_column="currents", paired=("currents", "speeds", "voltages")
    ),
    # P = τ·ω per wheel (paper eq. 2)
    "mechanical_power": Kind(("torque", "speed"), per_column="torque", paired=("torque", "speed")),
    # row-wise mean of the columns
    "side_mean": Kind(("columns",)),
    # (mean right − mean left speed) / track
    "yaw_rate": Kind(("left", "right"), constants=("track",)),
}


@dataclass(frozen=True)
class Column:
    """A source column and the factor that converts it to the canonical unit."""

    source: str
    scale: float


@dataclass(frozen=True)
class Stream:
    """One CSV file per run, with its own clock."""

    name: str
    file: str
    time: str
    time_unit: str
    rate: float | None
    rate_tolerance: float
    columns: dict[str, Column]
    sep: str
    optional: bool

    @property
    def regex(self) -> re.Pattern[str]:
        """Matches a path relative to the source folder; groups are the `*` values."""
        return re.compile("([^/]*)".join(re.escape(part) for part in self.file.split("*")))

    def path_for(self, key: tuple[str, ...]) -> str:
        """The file of the run whose `*` values are `key`."""
        parts = self.file.split("*")
        return parts[0] + "".join(value + part for value, part in zip(key, parts[1:], strict=True))


@dataclass(frozen=True)
class Label:
    """Where a run's label comes from: `kind` is folder, column or mapping."""

    kind: str
    level: int = 0
    stream: str = ""
    column: str = ""
    file: str = ""
    run_column: str = "run"
    label_column: str = "label"


@dataclass(frozen=True)
class ViewPlan:
    """A view: rows at a stream's own timestamps (`clock`) or on a uniform grid, other streams aligned onto them."""

    name: str
    clock: str
    rate: float | None
    align: dict[str, str]
    description: str
    #: its columns in order (clock stream, aligned streams, derived)
    columns: tuple[str, ...]
    #: indices into RobotSpec.derived of the entries computed in this view
    derived: tuple[int, ...]
    #: the default window of every model on this view, in seconds
    window_seconds: float = DEFAULT_WINDOW_SECONDS

    @property
    def streams(self) -> tuple[str, ...]:
        """Streams this view needs, clock first."""
        return tuple(self.align) if self.clock == UNIFORM else (self.clock, *self.align)


@dataclass(frozen=True)
class Derived:
    """One derived-feature entry: outputs, input columns by role and constants by parameter."""

    kind: str
    names: tuple[str, ...]
    inputs: dict[str, tuple[str, ...]]
    #: parameter → name of the constant used for it (only those that apply)
    constants: dict[str, str]


@dataclass(frozen=True)
class RobotSpec:
    """A checked spec: everything needed to discover and read the runs."""

    path: Path
    name: str
    title: str
    licence: str
    home: str
    source: str | None
    classes: tuple[str, ...] | None
    exclude: tuple[str, ...]
    label: Label
    streams: dict[str, Stream]
    views: dict[str, ViewPlan]
    constants: dict[str, Constant]
    derived: tuple[Derived, ...]
    feature_sets: dict[str, FeatureSet]

    @property
    def primary(self) -> Stream:
        """The first stream: its files define the runs."""
        return next(iter(self.streams.values()))

    def record(self) -> dict[str, Any]:
        """The spec as plain data (JSON-able): kept in the definition, hence in the manifest and fingerprint."""
        return {
            "label": vars(self.label),
            "streams": {
                s.name: {
                    "file": s.file,
                    "time": s.time,
                    "time_unit": s.time_unit,
                    "rate": s.rate,
                    "rate_tolerance": s.rate_tolerance,
                    "columns": {k: vars(c) for k, c in s.columns.items()},
                    "sep": s.sep,
                    "optional": s.optional,
                }
                for s in self.streams.values()
            },
            "views": {v.name: {"clock": v.clock, "rate": v.rate, "align": v.align} for v in self.views.values()},
            "derived": [
                {"kind": d.kind, "names": list(d.names), "inputs": d.inputs, "constants": d.constants}
                for d in self.derived
            ],
        }


class _UniqueKeyLoader(yaml.SafeLoader):
    """A safe YAML loader that rejects a key given twice in one mapping (PyYAML keeps the last one silently)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"key {key!r} appears twice in one mapping", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


class Checker:
    """Reads the raw YAML data of one spec; every error names the spec file and the key path."""

    def __init__(self, origin: str) -> None:
        self.origin = origin

    def fail(self, path: str, problem: str) -> NoReturn:
        raise ConfigError(f"{self.origin}: {path}: {problem}" if path else f"{self.origin}: {problem}")

    def expected(self, path: str, what: str, value: Any) -> NoReturn:
        self.fail(path, f"expected {what}; got {value!r}")

    def mapping(
        self, value: Any, path: str, required: tuple[str, ...] = (), optional: tuple[str, ...] = ()
    ) -> dict[str, Any]:
        """A mapping with string keys; with key lists given, unknown and missing keys are errors."""
        if not isinstance(value, dict):
            self.expected(path, "a mapping (key: value)", value)
        for key in value:
            if not isinstance(key, str):
                self.expected(path, "string keys", key)
        if required or optional:
            allowed = (*required, *optional)
            for key in value:
                if key not in allowed:
                    close = difflib.get_close_matches(key, allowed, n=1)
                    hint = f" (did you mean {close[0]!r}?)" if close else ""
                    self.fail(path, f"unknown key {key!r}{hint}; expected one of {', '.join(allowed)}")
            for key in required:
                if key not in value:
                    self.fail(path, f"missing key {key!r}")
        return value

    def string(self, value: Any, path: str) -> str:
        if not isinstance(value, str) or not value:
            self.expected(path, "a non-empty string", value)
        return value

    def name(self, value: Any, path: str, kind: str) -> str:
        """A `kind` name that is also safe as a file name (`check_name`; letters, digits, `.`, `_`, `-`)."""
        try:
            check_name(kind, value)
        except ConfigError as exc:
            self.fail(path, str(exc))
        if not SAFE_NAME.match(value):
            self.expected(path, "a name of letters, digits, '.', '_' or '-' (not starting with '.', '_' or '-')", value)
        return value

    def number(self, value: Any, path: str, *, minimum: float | None = None, positive: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            self.expected(path, "a positive number" if positive else "a number", value)
        if positive and value <= 0:
            self.expected(path, "a positive number", value)
        if minimum is not None and value < minimum:
            self.expected(path, f"a number >= {minimum:g}", value)
        return float(value)

    def rate(self, value: Any, path: str) -> float:
        """A rate in Hz: positive and at most `MAX_RATE`."""
        rate = self.number(value, path, positive=True)
        if rate > MAX_RATE:
            self.expected(path, f"a rate of at most {MAX_RATE:g} Hz", value)
        return rate

    def integer(self, value: Any, path: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            self.expected(path, "an integer", value)
        return value

    def boolean(self, value: Any, path: str) -> bool:
        if not isinstance(value, bool):
            self.expected(path, "true or false", value)
        return value

    def choice(self, value: Any, path: str, choices: tuple[str, ...] | list[str]) -> str:
        if value not in choices:
            self.expected(path, f"one of {', '.join(choices)}", value)
        return value

    def strings(self, value: Any, path: str, noun: str = "column") -> tuple[str, ...]:
        """A string or a non-empty list of distinct strings."""
        items = [value] if isinstance(value, str) else value
        if not isinstance(items, list) or not items:
            self.expected(path, f"a {noun} name or a list of {noun} names", value)
        for index, item in enumerate(items):
            self.string(item, f"{path}[{index}]")
        if len(set(items)) != len(items):
            self.expected(path, "distinct names", value)
        return tuple(items)


def read_yaml(path: Path) -> Any:
    """The YAML data of a spec file; a missing file, bad YAML or a repeated key is a ConfigError, a file that
    is not UTF-8 a DataError."""
    try:
        text = read_utf8(path)
    except OSError as exc:
        raise ConfigError(f"cannot read spec file {path} ({exc.strerror or exc})") from None
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)  # a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({exc})".replace("\n", " ")) from None


def load_spec(path: str | Path) -> RobotSpec:
    """Read and check a spec file (no data is read); raise ConfigError naming the wrong key."""
    path = Path(path)
    check = Checker(str(path))
    raw = check.mapping(
        read_yaml(path),
        "",
        required=("name", "label", "streams", "views", "feature_sets"),
        optional=("title", "licence", "home", "source", "classes", "exclude", "constants", "derived"),
    )
    name = check.name(raw["name"], "name", "dataset")
    if name in builtin_definitions():
        check.fail("name", f"{name!r} is a registered dataset; choose another name")
    classes = None
    if "classes" in raw:
        classes = check.strings(raw["classes"], "classes", "class")
        if list(classes) != sorted(classes):
            check.fail("classes", f"must be in alphabetical order (label codes follow it): write {sorted(classes)}")
    exclude = check.strings(raw["exclude"], "exclude", "class") if "exclude" in raw else ()
    for label in sorted(set(exclude) & set(classes or ())):
        check.fail("exclude", f"{label!r} is also listed in classes")
    streams = _streams(check, raw["streams"])
    label = _label(check, raw["label"], streams)
    constants = _constants(check, raw.get("constants", {}))
    derived = _derived(check, raw.get("derived", []), streams, constants)
    views = _views(check, raw["views"], streams, derived)
    used = {s for v in views.values() for s in v.streams} | ({label.stream} if label.kind == "column" else set())
    for stream in streams:
        if stream not in used:
            check.fail(f"streams.{stream}", "not used by any view (nor by the label)")
    for index, entry in enumerate(derived):
        if not any(index in v.derived for v in views.values()):
            check.fail(f"derived[{index}]", f"no view has all of its input columns ({', '.join(_inputs(entry))})")
    return RobotSpec(
        path=path,
        name=name,
        title=check.string(raw.get("title", name), "title"),
        licence=check.string(raw["licence"], "licence") if "licence" in raw else "",
        home=check.string(raw["home"], "home") if "home" in raw else "",
        source=check.string(raw["source"], "source") if "source" in raw else None,
        classes=classes,
        exclude=exclude,
        label=label,
        streams=streams,
        views=views,
        constants=constants,
        derived=derived,
        feature_sets=_feature_sets(check, raw["feature_sets"], views),
    )


def _file_pattern(check: Checker, value: Any, path: str) -> str:
    pattern = check.string(value, path)
    parts = pattern.split("/")
    if pattern.startswith("/") or ".." in parts or "**" in pattern or any(c in pattern for c in "?[]"):
        check.expected(path, "a path relative to the source folder with * wildcards (no /, .., **, ?, [ ])", pattern)
    if "*" not in pattern:
        check.expected(path, "a pattern with * where runs differ (e.g. '*/*/motors.csv')", pattern)
    return pattern


def _streams(check: Checker, raw: Any) -> dict[str, Stream]:
    streams: dict[str, Stream] = {}
    for name, spec in check.mapping(raw, "streams").items():
        path = f"streams.{name}"
        check.name(name, path, "stream")
        spec = check.mapping(
            spec,
            path,
            required=("file", "columns"),
            optional=("time", "time_unit", "rate", "rate_tolerance", "sep", "optional"),
        )
        pattern = _file_pattern(check, spec["file"], f"{path}.file")
        if streams:
            first = next(iter(streams.values()))
            if pattern.count("*") != first.file.count("*"):
                check.expected(
                    f"{path}.file",
                    f"as many * as streams.{first.name}.file ({first.file.count('*')}): the same parts differ per run",
                    pattern,
                )
        optional = check.boolean(spec.get("optional", False), f"{path}.optional")
        if optional and not streams:
            check.fail(f"{path}.optional", "the first stream defines the runs and cannot be optional")
        streams[name] = Stream(
            name=name,
            file=pattern,
            time=check.string(spec.get("time", "time"), f"{path}.time"),
            time_unit=check.choice(spec.get("time_unit", "s"), f"{path}.time_unit", list(TICKS_PER_SECOND)),
            rate=check.rate(spec["rate"], f"{path}.rate") if "rate" in spec else None,
            rate_tolerance=check.number(
                spec.get("rate_tolerance", DEFAULT_RATE_TOLERANCE), f"{path}.rate_tolerance", positive=True
            ),
            columns=_columns(check, spec["columns"], f"{path}.columns"),
            sep=check.string(spec.get("sep", ","), f"{path}.sep"),
            optional=optional,
        )
    if not streams:
        check.fail("streams", "expected at least one stream")
    return streams


def _columns(check: Checker, raw: Any, path: str) -> dict[str, Column]:
    """`{canonical: source}` or `{canonical: {column, scale}}`; a list keeps the source names."""
    if isinstance(raw, list):
        raw = {name: name for name in check.strings(raw, path)}
    columns = {}
    for canonical, spec in check.mapping(raw, path).items():
        if canonical in RESERVED_COLUMNS:
            check.fail(f"{path}.{canonical}", f"{', '.join(RESERVED_COLUMNS)} are reserved column names")
        if isinstance(spec, dict):
            spec = check.mapping(spec, f"{path}.{canonical}", required=("column",), optional=("scale",))
            columns[canonical] = Column(
                source=check.string(spec["column"], f"{path}.{canonical}.column"),
                scale=check.number(spec.get("scale", 1.0), f"{path}.{canonical}.scale"),
            )
        else:
            columns[canonical] = Column(source=check.string(spec, f"{path}.{canonical}"), scale=1.0)
    if not columns:
        check.fail(path, "expected at least one column")
    return columns


def _label(check: Checker, raw: Any, streams: dict[str, Stream]) -> Label:
    if "from" not in check.mapping(raw, "label"):
        check.fail("label", f"missing key 'from' ({', '.join(LABEL_SOURCES)})")
    kind = check.choice(raw["from"], "label.from", LABEL_SOURCES)
    if kind == "folder":
        spec = check.mapping(raw, "label", required=("from",), optional=("level",))
        return Label(kind, level=_folder_level(check, spec.get("level", 0), next(iter(streams.values()))))
    if kind == "column":
        spec = check.mapping(raw, "label", required=("from", "column"), optional=("stream",))
        stream = spec.get("stream", next(iter(streams)))
        if stream not in streams:
            check.expected("label.stream", f"one of the streams {', '.join(streams)}", stream)
        return Label(kind, stream=stream, column=check.string(spec["column"], "label.column"))
    spec = check.mapping(raw, "label", required=("from", "file"), optional=("run_column", "label_column"))
    return Label(
        kind,
        file=_mapping_file(check, spec["file"]),
        run_column=check.string(spec.get("run_column", "run"), "label.run_column"),
        label_column=check.string(spec.get("label_column", "label"), "label.label_column"),
    )


def _folder_level(check: Checker, value: Any, primary: Stream) -> int:
    """`label.level`: the index (from 0) of a folder of the first stream's pattern that has a `*`."""
    level = check.integer(value, "label.level")
    folders = primary.file.split("/")[:-1]
    varying = [index for index, folder in enumerate(folders) if "*" in folder]
    if level not in varying:
        where = f"streams.{primary.name}.file {primary.file!r}"
        if not varying:
            check.fail("label.level", f"{where} has no folder with a * to take the label from")
        check.expected(
            "label.level", f"the index of a folder with a * in {where}: {', '.join(map(str, varying))}", level
        )
    return level


def _mapping_file(check: Checker, value: Any) -> str:
    file = check.string(value, "label.file")
    if file.startswith("/") or ".." in file.split("/"):
        check.expected("label.file", "a path inside the source folder", file)
    return file


def _constants(check: Checker, raw: Any) -> dict[str, Constant]:
    constants = {}
    for name, spec in check.mapping(raw, "constants").items():
        path = f"constants.{name}"
        spec = check.mapping(spec, path, required=("value", "unit", "source"))
        constants[name] = Constant(
            value=spec["value"],
            unit=check.string(spec["unit"], f"{path}.unit"),
            source=check.string(spec["source"], f"{path}.source"),
        )
    return constants


def _inputs(entry: Derived) -> list[str]:
    return [column for columns in entry.inputs.values() for column in columns]


def _derived(
    check: Checker, raw: Any, streams: dict[str, Stream], constants: dict[str, Constant]
) -> tuple[Derived, ...]:
    if not isinstance(raw, list):
        check.expected("derived", "a list of derived features", raw)
    known = {column for stream in streams.values() for column in stream.columns}
    entries = []
    for index, spec in enumerate(raw):
        path = f"derived[{index}]"
        if "kind" not in check.mapping(spec, path):
            check.fail(path, f"missing key 'kind' ({', '.join(KINDS)})")
        kind_name = check.choice(spec["kind"], f"{path}.kind", list(KINDS))
        kind = KINDS[kind_name]
        roles = (*kind.required, *kind.either)
        spec = check.mapping(
            spec, path, required=("name", "kind", *kind.required), optional=(*kind.either, "constants")
        )
        inputs = {role: check.strings(spec[role], f"{path}.{role}") for role in roles if role in spec}
        given = [role for role in kind.either if role in inputs]
        if kind.either and len(given) != 1:
            check.fail(path, f"give exactly one of {' or '.join(kind.either)}")
        lengths = {role: len(inputs[role]) for role in kind.paired if role in inputs}
        if len(set(lengths.values())) > 1:
            check.fail(path, f"{' and '.join(lengths)} must list as many columns ({lengths})")
        for role, columns in inputs.items():
            for column in columns:
                if column not in known:
                    check.fail(
                        f"{path}.{role}",
                        f"unknown column {column!r}; streams and earlier entries give {', '.join(sorted(known))}",
                    )
        names = check.strings(spec["name"], f"{path}.name")
        outputs = len(inputs[kind.per_column]) if kind.per_column else 1
        if len(names) != outputs:
            check.expected(f"{path}.name", f"{outputs} name(s), one per output", spec["name"])
        for output in names:
            if output in known or output in RESERVED_COLUMNS:
                check.fail(f"{path}.name", f"column {output!r} exists already; choose another name")
        known.update(names)
        entries.append(
            Derived(
                kind=kind_name,
                names=names,
                inputs=inputs,
                constants=_derived_constants(check, spec.get("constants", {}), path, kind, inputs, constants),
            )
        )
    return tuple(entries)


def _derived_constants(
    check: Checker, raw: Any, path: str, kind: Kind, inputs: dict[str, tuple[str, ...]], constants: dict[str, Constant]
) -> dict[str, str]:
    """Parameter → constant name. Parameters default to constants of the same name; `raw` renames them."""
    required = list(kind.constants) + (list(MOTOR_CONSTANTS) if "speeds" in inputs else [])
    optional = list(SHAFT_CONSTANTS) if "speeds" in inputs else []
    overrides = check.mapping(raw, f"{path}.constants")
    for parameter, constant in overrides.items():
        if parameter not in (*required, *optional):
            check.fail(
                f"{path}.constants",
                f"unknown parameter {parameter!r}; expected one of {', '.join(required + optional)}",
            )
        if constant not in constants:
            check.expected(f"{path}.constants.{parameter}", f"one of the constants {', '.join(constants)}", constant)
    resolved = {}
    for parameter in [*required, *optional]:
        constant = overrides.get(parameter, parameter)
        if constant not in constants:
            if parameter in optional:
                continue
            check.fail(path, f"needs constant {parameter!r}: add it under constants (value, unit, source)")
        value = constants[constant].value
        if parameter == "armature_resistance":
            check.number(value, f"constants.{constant}.value", minimum=0.0)
        else:
            check.number(value, f"constants.{constant}.value", positive=True)
        resolved[parameter] = constant
    return resolved


def _views(check: Checker, raw: Any, streams: dict[str, Stream], derived: tuple[Derived, ...]) -> dict[str, ViewPlan]:
    views = {}
    for name, spec in check.mapping(raw, "views").items():
        path = f"views.{name}"
        check.name(name, path, "view")
        spec = check.mapping(
            spec, path, required=("clock",), optional=("rate", "align", "description", "window_seconds")
        )
        clock = spec["clock"]
        if clock != UNIFORM and clock not in streams:
            check.expected(f"{path}.clock", f"{UNIFORM} or one of the streams {', '.join(streams)}", clock)
        align = {}
        for stream, method in check.mapping(spec.get("align", {}), f"{path}.align").items():
            if stream not in streams:
                check.fail(f"{path}.align", f"unknown stream {stream!r}; streams: {', '.join(streams)}")
            if stream == clock:
                check.fail(f"{path}.align.{stream}", "is the view's clock; list only the streams aligned onto it")
            align[stream] = check.choice(method, f"{path}.align.{stream}", ALIGN_METHODS)
        rate = None
        if clock == UNIFORM:
            if "rate" not in spec:
                check.fail(path, "a uniform clock needs a rate (Hz)")
            rate = check.rate(spec["rate"], f"{path}.rate")
            if not align:
                check.fail(f"{path}.align", "a uniform clock needs at least one stream aligned onto it")
        elif "rate" in spec:
            check.fail(f"{path}.rate", f"only for clock: {UNIFORM} (this view runs at the rate of stream {clock!r})")
        sources = [clock, *align] if clock != UNIFORM else list(align)
        columns: dict[str, str] = {}
        for stream in sources:
            for column in streams[stream].columns:
                if column in columns:
                    check.fail(path, f"column {column!r} comes from both stream {columns[column]!r} and {stream!r}")
                columns[column] = stream
        computed = []
        for index, entry in enumerate(derived):
            if all(column in columns for column in _inputs(entry)):
                columns.update(dict.fromkeys(entry.names, "derived"))
                computed.append(index)
        default = f"{clock} clock" if clock != UNIFORM else f"uniform {rate:g} Hz grid"
        if align:
            default += "; " + ", ".join(f"{s} by {m}" for s, m in align.items())
        views[name] = ViewPlan(
            name=name,
            clock=clock,
            rate=rate,
            align=align,
            description=check.string(spec.get("description", default), f"{path}.description"),
            columns=tuple(columns),
            derived=tuple(computed),
            window_seconds=check.number(
                spec.get("window_seconds", DEFAULT_WINDOW_SECONDS), f"{path}.window_seconds", positive=True
            ),
        )
    if not views:
        check.fail("views", "expected at least one view")
    return views


def _feature_sets(check: Checker, raw: Any, views: dict[str, ViewPlan]) -> dict[str, FeatureSet]:
    feature_sets = {}
    for name, spec in check.mapping(raw, "feature_sets").items():
        path = f"feature_sets.{name}"
        check.name(name, path, "feature set")
        spec = check.mapping(spec, path, required=("view", "columns"))
        view = spec["view"]
        if view not in views:
            check.expected(f"{path}.view", f"one of the views {', '.join(views)}", view)
        columns = check.strings(spec["columns"], f"{path}.columns")
        for column in columns:
            if column not in views[view].columns:
                check.fail(
                    f"{path}.columns",
                    f"view {view!r} has no column {column!r}; it has {', '.join(views[view].columns)}",
                )
        feature_sets[name] = FeatureSet(name=name, view=view, columns=columns)
    return feature_sets
