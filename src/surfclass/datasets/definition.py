"""Dataset definitions: classes, views, feature sets and constants, read from YAML data files."""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from typing import Any

import yaml

from surfclass.errors import ConfigError
from surfclass.names import check_name


@dataclass(frozen=True)
class ViewSpec:
    """A table of one dataset at one sampling rate."""

    name: str
    rate: float
    description: str


@dataclass(frozen=True)
class FeatureSet:
    """Named input columns of one view."""

    name: str
    view: str
    columns: tuple[str, ...]


@dataclass(frozen=True)
class Constant:
    value: Any
    unit: str
    source: str


#: a view's default window, in seconds, for the models its dataset gives no window length
DEFAULT_WINDOW_SECONDS = 1.0


@dataclass(frozen=True)
class DatasetDefinition:
    """Everything a loader and the downstream pipeline need to know about a dataset."""

    name: str
    title: str
    folder: str
    loader: str
    licence: str
    home: str
    classes: tuple[str, ...]
    excluded_classes: tuple[str, ...]
    views: dict[str, ViewSpec]
    feature_sets: dict[str, FeatureSet]
    constants: dict[str, Constant] = field(default_factory=dict)
    loader_options: dict[str, Any] = field(default_factory=dict)
    #: default window length in rows, by view and model name
    seq_len: dict[str, dict[str, int]] = field(default_factory=dict)
    #: default window length in seconds, by view, for the models `seq_len` does not list (else
    #: `DEFAULT_WINDOW_SECONDS`)
    window_seconds: dict[str, float] = field(default_factory=dict)
    #: where and how `surfclass fetch` downloads the source files (see surfclass.datasets.fetch)
    fetch: dict[str, Any] = field(default_factory=dict)
    #: a simulated dataset: keyword arguments of `surfclass.datasets.simulator.write_demo_logs`, which writes
    #: the source files when none are given (see surfclass.datasets.store.source_folder)
    generate: dict[str, Any] = field(default_factory=dict)

    def constant(self, name: str) -> Any:
        return self.constants[name].value

    def feature_set(self, name: str) -> FeatureSet:
        check_name("feature set", name)
        if name not in self.feature_sets:
            raise ConfigError(
                f"dataset {self.name!r} has no feature set {name!r}; known: {', '.join(self.feature_sets)}"
            )
        return self.feature_sets[name]

    def default_seq_len(self, view: str, model: str) -> int:
        """The dataset's default window length (rows) for a model on a view: the paper's value (`seq_len`), else
        the view's `window_seconds` (default 1 s) at its rate, at least one row."""
        if model in self.seq_len.get(view, {}):
            return int(self.seq_len[view][model])
        return max(1, round(self.window_seconds.get(view, DEFAULT_WINDOW_SECONDS) * self.views[view].rate))

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "title": self.title,
            "folder": self.folder,
            "licence": self.licence,
            "home": self.home,
            "classes": list(self.classes),
            "excluded_classes": list(self.excluded_classes),
            "views": {v.name: {"rate": v.rate, "description": v.description} for v in self.views.values()},
            "feature_sets": {f.name: {"view": f.view, "columns": list(f.columns)} for f in self.feature_sets.values()},
            "constants": {k: {"value": c.value, "unit": c.unit, "source": c.source} for k, c in self.constants.items()},
            "seq_len": self.seq_len,
            **({"window_seconds": self.window_seconds} if self.window_seconds else {}),
        }


def checked_name(origin: str, kind: str, value: str) -> str:
    """`check_name`, its error prefixed with the file that defines the name."""
    try:
        return check_name(kind, value)
    except ConfigError as exc:
        raise ConfigError(f"{origin}: {exc}") from None


def parse_definition(raw: dict[str, Any], origin: str) -> DatasetDefinition:
    """Build a definition from its YAML mapping; `origin` names the file in error messages."""
    required = ("name", "folder", "loader", "classes", "views", "feature_sets")
    for key in required:
        if key not in raw:
            raise ConfigError(f"{origin}: missing key {key!r}")
    checked_name(origin, "dataset", raw["name"])
    checked_name(origin, "dataset folder", raw["folder"])
    classes = tuple(raw["classes"])
    if list(classes) != sorted(classes):
        raise ConfigError(f"{origin}: classes must be listed in alphabetical order (label codes follow it)")
    views = {
        checked_name(origin, "view", name): ViewSpec(
            name=name, rate=float(spec["rate"]), description=spec.get("description", "")
        )
        for name, spec in raw["views"].items()
    }
    feature_sets = {}
    for name, spec in raw["feature_sets"].items():
        checked_name(origin, "feature set", name)
        if spec["view"] not in views:
            raise ConfigError(f"{origin}: feature set {name!r} names unknown view {spec['view']!r}")
        feature_sets[name] = FeatureSet(name=name, view=spec["view"], columns=tuple(spec["columns"]))
    constants = {
        name: Constant(value=spec["value"], unit=str(spec.get("unit", "")), source=str(spec.get("source", "")))
        for name, spec in (raw.get("constants") or {}).items()
    }
    return DatasetDefinition(
        name=raw["name"],
        title=raw.get("title", raw["name"]),
        folder=raw["folder"],
        loader=raw["loader"],
        licence=raw.get("licence", ""),
        home=raw.get("home", ""),
        classes=classes,
        excluded_classes=tuple(raw.get("excluded_classes") or ()),
        views=views,
        feature_sets=feature_sets,
        constants=constants,
        loader_options=dict(raw.get("loader_options") or {}),
        seq_len={
            view: {m: int(n) for m, n in per_model.items()} for view, per_model in (raw.get("seq_len") or {}).items()
        },
        window_seconds=window_seconds(raw.get("window_seconds"), views, origin),
        fetch=dict(raw.get("fetch") or {}),
        generate=dict(raw.get("generate") or {}),
    )


def window_seconds(raw: Any, views: dict[str, ViewSpec], origin: str) -> dict[str, float]:
    """A definition's `window_seconds`: positive seconds by known view."""
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise ConfigError(f"{origin}: window_seconds must map views to seconds, got {raw!r}")
    for view, seconds in raw.items():
        if view not in views:
            raise ConfigError(f"{origin}: window_seconds names unknown view {view!r}; views: {', '.join(views)}")
        if isinstance(seconds, bool) or not isinstance(seconds, int | float) or not 0 < seconds < float("inf"):
            raise ConfigError(f"{origin}: window_seconds.{view} must be a positive number of seconds, got {seconds!r}")
    return {view: float(seconds) for view, seconds in raw.items()}


def builtin_definitions() -> dict[str, DatasetDefinition]:
    """The definitions shipped in `surfclass/datasets/definitions/*.yaml`, by name."""
    folder = resources.files("surfclass.datasets") / "definitions"
    found = {}
    for entry in sorted(folder.iterdir(), key=lambda p: p.name):
        if entry.name.endswith(".yaml"):
            definition = parse_definition(yaml.safe_load(entry.read_text()), entry.name)
            found[definition.name] = definition
    return found
