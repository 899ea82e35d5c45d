"""Dataset registry: definitions (YAML data) and the loaders that read each source layout."""

from __future__ import annotations

from surfclass.datasets.base import Loader, RunSource
from surfclass.datasets.belyaev_kushnarev import BelyaevKushnarevLoader
from surfclass.datasets.borealtc import BorealTCLoader
from surfclass.datasets.definition import DatasetDefinition, FeatureSet, ViewSpec, builtin_definitions
from surfclass.datasets.demo import DemoLoader
from surfclass.datasets.kedzierski_bags import KedzierskiLoader
from surfclass.errors import ConfigError

LOADERS: dict[str, Loader] = {
    "belyaev-kushnarev": BelyaevKushnarevLoader(),
    "borealtc": BorealTCLoader(),
    "demo": DemoLoader(),
    "kedzierski": KedzierskiLoader(),  # the processed export or bagpy CSV folders, chosen per source folder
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


__all__ = [
    "LOADERS",
    "DatasetDefinition",
    "FeatureSet",
    "Loader",
    "RunSource",
    "ViewSpec",
    "get_dataset",
    "get_loader",
    "list_datasets",
]
