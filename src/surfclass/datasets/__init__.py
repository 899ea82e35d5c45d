"""Dataset registry: definitions (YAML data) and the loaders that read each source layout."""

from __future__ import annotations

from typing import Any

from surfclass.datasets.base import Loader, RunSource
from surfclass.datasets.definition import DatasetDefinition, FeatureSet, ViewSpec, builtin_definitions
from surfclass.datasets.sources.belyaev_kushnarev import BelyaevKushnarevLoader
from surfclass.datasets.sources.borealtc import BorealTCLoader
from surfclass.datasets.sources.demo import DemoLoader
from surfclass.datasets.sources.kedzierski_bags import KedzierskiLoader
from surfclass.datasets.spec.loader import LOADER as SPEC_LOADER
from surfclass.datasets.spec.loader import spec_plan
from surfclass.errors import ConfigError
from surfclass.features.plan import InputPlan

LOADERS: dict[str, Loader] = {
    "borealtc": BorealTCLoader(),
    "demo": DemoLoader(),
    "kedzierski": KedzierskiLoader(),  # the processed export or bagpy CSV folders, chosen per source folder
    "belyaev-kushnarev": BelyaevKushnarevLoader(),
}


def list_datasets() -> list[DatasetDefinition]:
    """All registered datasets, by name."""
    return list(builtin_definitions().values())


def get_dataset(name: str) -> DatasetDefinition:
    """The definition of a registered dataset; a clear error lists the known names."""
    definitions = builtin_definitions()
    if name not in definitions:
        raise ConfigError(f"unknown dataset {name!r}; registered: {', '.join(definitions)}")
    return definitions[name]


def get_loader(definition: DatasetDefinition) -> Loader:
    if definition.loader not in LOADERS:
        raise ConfigError(f"dataset {definition.name!r} names unknown loader {definition.loader!r}")
    return LOADERS[definition.loader]


def input_plan(
    definition: DatasetDefinition, view: str, features: tuple[str, ...], options: dict[str, Any]
) -> InputPlan:
    """How `features` of `view` are computed from raw input streams, as the dataset's loader declares it
    (`Loader.input_plan`); a spec dataset's plan follows from the spec its definition records (`spec_plan`)."""
    if definition.loader == SPEC_LOADER:
        return spec_plan(definition, view, features, options)
    if definition.loader not in LOADERS:
        raise ConfigError(
            f"raw-channel inference does not support loader {definition.loader!r}; "
            f"supported: {', '.join([*LOADERS, SPEC_LOADER])}"
        )
    return get_loader(definition).input_plan(definition, view, features, options)


__all__ = [
    "LOADERS",
    "DatasetDefinition",
    "FeatureSet",
    "Loader",
    "RunSource",
    "ViewSpec",
    "get_dataset",
    "get_loader",
    "input_plan",
    "list_datasets",
]
