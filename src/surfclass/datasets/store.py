"""Prepared data: `prepare` turns a source folder into Parquet views plus a manifest; `PreparedDataset` reads them.

Layout of `<workdir>/prepared/<dataset>/`:
  manifest.json        inputs (sha256), options, runs (rows and duration per view), class counts, missing files,
                       and the dataset definition the views were made with
  view-<name>.parquet  all runs of one view: run, label, time, channels (float32), runs contiguous in time order
  splits/              saved splits (see surfclass.splits)
"""

from __future__ import annotations

import datetime as dt
import os
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from surfclass import __version__
from surfclass.datasets import get_dataset, get_loader
from surfclass.datasets.base import Loader, require_regular_file
from surfclass.datasets.definition import DatasetDefinition, FeatureSet, parse_definition
from surfclass.datasets.simulator import write_demo_logs
from surfclass.datasets.spec.loader import open_spec
from surfclass.errors import ConfigError, DataError
from surfclass.io import (
    atomic_directory,
    read_json,
    remove_stale_staging,
    sha256_file,
    sha256_json,
    write_json_atomic,
)
from surfclass.locks import LOCKS_DIR, exclusive
from surfclass.paths import DATA_ENV, prepared_dir, resolve_source, resolve_workdir
from surfclass.progress import track

MANIFEST = "manifest.json"
DEFAULT_OPTIONS: dict[str, dict[str, Any]] = {"borealtc": {"imu_alignment": "hold"}, "demo": {"imu_alignment": "hold"}}


@dataclass
class PrepareResult:
    path: Path
    status: str  # "prepared", "up-to-date", or "updated" (the same data, only its feature sets or defaults changed)
    manifest: dict[str, Any]


def definition_record(definition: DatasetDefinition) -> dict[str, Any]:
    """A definition as JSON data that `parse_definition` reads back (loader and loader options included)."""
    return {**definition.to_dict(), "loader": definition.loader, "loader_options": definition.loader_options}


#: definition entries that select from or describe the prepared data without changing it: editing them keeps
#: the fingerprint, so saved splits, runs and bundles stay valid (default window lengths do enter it: a run or
#: study that takes the default records no length of its own)
NOT_DATA_KEYS = ("feature_sets", "title", "home", "licence")


def data_fingerprint(inputs: dict[str, Any], options: dict[str, Any], version: str, record: dict[str, Any]) -> str:
    """The identity of prepared data: its input files, options, the surfclass version and the definition's
    derivation (`record` from `definition_record`, less `NOT_DATA_KEYS`)."""
    derivation = {key: value for key, value in record.items() if key not in NOT_DATA_KEYS}
    return sha256_json({"inputs": inputs, "options": options, "version": version, "definition": derivation})


def check_feature_sets(definition: DatasetDefinition, views: dict[str, Any], where: Path) -> None:
    """Every feature set names a prepared view and channels of it (`views`: the manifest's view records)."""
    for feature_set in definition.feature_sets.values():
        channels = views.get(feature_set.view, {}).get("channels")
        if channels is None:
            raise ConfigError(
                f"{where}: feature set {feature_set.name!r} names view {feature_set.view!r}, not prepared"
            )
        unknown = [c for c in feature_set.columns if c not in channels]
        if unknown:
            raise ConfigError(
                f"{where}: feature set {feature_set.name!r} names column(s) {', '.join(map(repr, unknown))} that view "
                f"{feature_set.view!r} lacks; it has {', '.join(channels)}"
            )


def prepare(
    name: str | None = None,
    source: str | Path | None = None,
    workdir: str | Path | None = None,
    options: dict[str, Any] | None = None,
    progress: bool = True,
    force: bool = False,
    *,
    spec: str | Path | None = None,
) -> PrepareResult:
    """Prepare a registered dataset by `name`, or your own robot's logs described by a `spec` file.

    A spec dataset is read from `source`, else the spec's `source:` (relative to the spec file), and is
    prepared under its spec `name`; its options live in the spec, so `options` must be empty. A simulated
    dataset without a source is simulated first (`source_folder`). See `prepare_definition`.
    """
    if (name is None) == (spec is None):
        raise ConfigError("give either a registered dataset name or a spec file")
    if spec is not None:
        if options:
            raise ConfigError(f"options {', '.join(options)} do not apply to a spec dataset; set them in {spec}")
        definition, loader, source_dir = open_spec(spec, source)
        return prepare_definition(definition, loader, source_dir, workdir, {}, progress, force)
    definition = get_dataset(name)
    options = {**DEFAULT_OPTIONS.get(definition.loader, {}), **(options or {})}
    source_dir = source_folder(definition, source, workdir)
    return prepare_definition(definition, get_loader(definition), source_dir, workdir, options, progress, force)


def source_folder(definition: DatasetDefinition, source: str | Path | None, workdir: str | Path | None) -> Path:
    """Where a registered dataset's files are: `source`, else `$SURFCLASS_DATA/<folder>`.

    A simulated dataset (its definition has `generate`) without either is simulated into
    `<workdir>/sources/<folder>` first; the simulator is deterministic, so unchanged files stay up to date.
    """
    configured = os.environ.get(DATA_ENV) and (Path(os.environ[DATA_ENV]) / definition.folder).is_dir()
    if source is None and definition.generate and not configured:
        folder = resolve_workdir(workdir) / "sources" / definition.folder
        write_demo_logs(folder, **definition.generate)
        return folder
    return resolve_source(definition.folder, source)


def prepare_definition(
    definition: DatasetDefinition,
    loader: Loader,
    source_dir: Path,
    workdir: str | Path | None = None,
    options: dict[str, Any] | None = None,
    progress: bool = True,
    force: bool = False,
) -> PrepareResult:
    """Validate a dataset's source files and write its views as Parquet with a manifest.

    Does nothing when the inputs (by sha256), options, definition and package version are unchanged,
    unless `force`. The output folder is replaced whole and only after every run was read, so a failure
    leaves the previous state untouched.
    """
    root = resolve_workdir(workdir)
    target = prepared_dir(root, definition.name)
    busy = f"dataset {definition.name} is being prepared in {target.parent}"
    with exclusive(root / LOCKS_DIR / f"prepare-{definition.name}.lock", busy, "wait for it to finish"):
        return prepare_locked(definition, loader, source_dir, target, options or {}, progress, force)


def prepare_locked(
    definition: DatasetDefinition,
    loader: Loader,
    source_dir: Path,
    target: Path,
    options: dict[str, Any],
    progress: bool,
    force: bool,
) -> PrepareResult:
    """`prepare_definition` once this process holds the prepared dataset's lock (one `prepare` at a time)."""
    name = definition.name
    remove_stale_staging(target)  # left by a killed prepare
    stored_definition = definition_record(definition)
    runs = loader.discover(definition, source_dir)
    owners: list[tuple[Path, str | None]] = [(p, None) for p in loader.index_files(definition, source_dir)]
    owners += [(p, r.name) for r in runs for p in r.files.values()]
    for path, run_name in owners:
        require_regular_file(path, run_name)  # before hashing opens it (a FIFO would block)
    # each file once: runs may share a file (Belyaev–Kushnarev cuts files into runs)
    files = list(dict.fromkeys(path for path, _ in owners))
    inputs = {
        str(p.relative_to(source_dir)): {"sha256": sha256_file(p), "bytes": p.stat().st_size}
        for p in track(files, "hashing inputs", enabled=progress)
    }
    fingerprint = data_fingerprint(inputs, options, __version__, stored_definition)
    manifest_path = target / MANIFEST
    if not force and manifest_path.is_file():
        existing = read_json(manifest_path)
        recorded = [existing.get(key) for key in ("inputs", "options", "surfclass_version")]
        if (
            data_fingerprint(*recorded, existing.get("definition") or {}) == fingerprint
        ):  # the same data: it keeps the fingerprint it was built with
            if sha256_json(existing["definition"]) == sha256_json(stored_definition):  # JSON lists vs tuples
                return PrepareResult(target, "up-to-date", existing)
            # new feature sets or descriptions over the same views
            updated = {**existing, "definition": stored_definition, "title": definition.title}
            check_feature_sets(definition, updated["views"], manifest_path)
            write_json_atomic(manifest_path, updated)
            return PrepareResult(target, "updated", updated)

    tables: dict[str, list[pd.DataFrame]] = {view: [] for view in definition.views}
    run_records = []
    for run_id, run in enumerate(track(runs, f"preparing {name}", enabled=progress)):
        views = loader.load_run(definition, run, options)
        record = {
            "id": run_id,
            "name": run.name,
            "label": run.label,
            "files": {k: str(p.relative_to(source_dir)) for k, p in run.files.items()},
            "missing": {k: str(p.relative_to(source_dir)) for k, p in run.missing.items()},
            "views": {},
        }
        for view, frame in views.items():
            frame.insert(0, "label", np.int16(definition.classes.index(run.label)))
            frame.insert(0, "run", np.int32(run_id))
            tables[view].append(frame)
            time = frame["time"].to_numpy()
            record["views"][view] = {"rows": len(frame), "duration_s": float(time[-1] - time[0])}
        run_records.append(record)

    view_records = {}
    with atomic_directory(target) as staging:
        for view, frames in tables.items():
            if not frames:
                raise DataError(f"no run provides view {view!r}", file=source_dir)
            frame = pd.concat(frames, ignore_index=True)
            channels = [c for c in frame.columns if c not in ("run", "label", "time")]
            frame[channels] = frame[channels].astype(np.float32)
            file_name = f"view-{view}.parquet"
            frame.to_parquet(staging / file_name, index=False)
            view_records[view] = {
                "rate": definition.views[view].rate,
                "file": file_name,
                "sha256": sha256_file(staging / file_name),
                "rows": len(frame),
                "runs": len(frames),
                "channels": channels,
            }
        check_feature_sets(definition, view_records, source_dir)
        manifest = {
            "dataset": name,
            "title": definition.title,
            "surfclass_version": __version__,
            "created": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
            "source": str(source_dir),
            "options": options,
            "fingerprint": fingerprint,
            "classes": list(definition.classes),
            "views": view_records,
            "runs": run_records,
            "missing_files": [
                {"run": r["name"], "file": f, "views": [v]} for r in run_records for v, f in r["missing"].items()
            ],
            "inputs": inputs,
            "definition": stored_definition,
        }
        write_json_atomic(staging / MANIFEST, manifest)
    return PrepareResult(target, "prepared", manifest)


class View:
    """One prepared view: a table of all runs at one rate, runs stored contiguously."""

    def __init__(self, dataset: PreparedDataset, name: str, frame: pd.DataFrame) -> None:
        self.dataset = dataset
        self.name = name
        self.rate = float(dataset.manifest["views"][name]["rate"])
        self.frame = frame
        self.run = frame["run"].to_numpy()
        self.labels = frame["label"].to_numpy().astype(np.int64)
        starts = np.flatnonzero(np.r_[True, self.run[1:] != self.run[:-1]])
        self.run_ids = self.run[starts]
        #: (runs, 2) array of [start, stop) row ranges, one per run of this view
        self.run_bounds = np.stack([starts, np.r_[starts[1:], len(self.run)]], axis=1)

    @property
    def channels(self) -> list[str]:
        return list(self.dataset.manifest["views"][self.name]["channels"])

    def array(self, columns: list[str] | tuple[str, ...]) -> np.ndarray:
        """The named channels as one C-contiguous float32 array of shape (rows, len(columns))."""
        unknown = [c for c in columns if c not in self.channels]
        if unknown:
            raise ConfigError(
                f"view {self.name!r} of {self.dataset.name!r} has no column(s) {', '.join(unknown)}; "
                f"available: {', '.join(self.channels)}"
            )
        return np.ascontiguousarray(self.frame[list(columns)].to_numpy(dtype=np.float32))

    def run_labels(self) -> np.ndarray:
        """Class code of each run of this view (same order as `run_ids`)."""
        return self.labels[self.run_bounds[:, 0]]


class PreparedDataset:
    """Read access to a prepared dataset folder."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        manifest_path = self.path / MANIFEST
        if not manifest_path.is_file():
            raise ConfigError(f"{self.path} holds no prepared dataset (no {MANIFEST}); run `surfclass prepare` first")
        self.manifest: dict[str, Any] = read_json(manifest_path)
        self._views: dict[str, View] = {}

    @classmethod
    def open(cls, name: str, workdir: str | Path | None = None) -> PreparedDataset:
        path = prepared_dir(resolve_workdir(workdir), name)
        if not (path / MANIFEST).is_file():
            elsewhere = "or pass --workdir (or set $SURFCLASS_WORKDIR) to the work directory that holds it"
            try:
                get_dataset(name)  # an unknown name gets the registry's error
            except ConfigError as exc:
                raise ConfigError(
                    f"{exc}; a spec dataset is known once prepared (prepare --spec), and none named {name!r} is "
                    f"prepared in {path.parent}: prepare it, {elsewhere}"
                ) from None
            raise ConfigError(
                f"dataset {name!r} is not prepared in {path.parent}; run `surfclass prepare {name}`, {elsewhere}"
            )
        return cls(path)

    @property
    def name(self) -> str:
        return self.manifest["dataset"]

    @cached_property
    def definition(self) -> DatasetDefinition:
        """The definition the views were prepared with (kept in the manifest; spec datasets have no other)."""
        if "definition" not in self.manifest:
            raise ConfigError(f"{self.path} was prepared by an older surfclass; run `surfclass prepare` again")
        return parse_definition(self.manifest["definition"], str(self.path / MANIFEST))

    @property
    def classes(self) -> list[str]:
        return list(self.manifest["classes"])

    @property
    def fingerprint(self) -> str:
        return self.manifest["fingerprint"]

    def view(self, name: str) -> View:
        if name not in self.manifest["views"]:
            raise ConfigError(f"dataset {self.name!r} has no view {name!r}; views: {', '.join(self.manifest['views'])}")
        if name not in self._views:
            frame = pd.read_parquet(self.path / self.manifest["views"][name]["file"])
            self._views[name] = View(self, name, frame)
        return self._views[name]

    def feature_view(self, feature_set: str) -> tuple[View, FeatureSet]:
        """The view a feature set lives in, with the feature set itself."""
        spec = self.definition.feature_set(feature_set)
        return self.view(spec.view), spec

    def run_name(self, run_id: int) -> str:
        return self.manifest["runs"][run_id]["name"]


def dataset_info(prepared: PreparedDataset) -> dict[str, Any]:
    """Classes, runs, rows and minutes per class and view, and feature sets of a prepared dataset."""
    manifest = prepared.manifest
    views = {}
    for view, record in manifest["views"].items():
        per_class = {c: {"runs": 0, "rows": 0, "minutes": 0.0} for c in manifest["classes"]}
        for run in manifest["runs"]:
            if view in run["views"]:
                entry = per_class[run["label"]]
                entry["runs"] += 1
                entry["rows"] += run["views"][view]["rows"]
                entry["minutes"] += run["views"][view]["duration_s"] / 60
        for entry in per_class.values():
            entry["minutes"] = round(entry["minutes"], 2)
        views[view] = {"rate": record["rate"], "runs": record["runs"], "rows": record["rows"], "classes": per_class}
    return {
        "dataset": manifest["dataset"],
        "title": manifest["title"],
        "classes": manifest["classes"],
        "runs": len(manifest["runs"]),
        "views": views,
        "feature_sets": {
            f.name: {"view": f.view, "columns": list(f.columns)} for f in prepared.definition.feature_sets.values()
        },
        "missing_files": manifest["missing_files"],
        "prepared": {
            "path": str(prepared.path),
            "created": manifest["created"],
            "fingerprint": manifest["fingerprint"],
            "options": manifest["options"],
        },
    }
