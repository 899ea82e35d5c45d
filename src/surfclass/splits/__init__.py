"""Leakage-aware splits of a prepared view into train / validation / test (and a tuning proxy).

Protocols
- ``paper``: every run is cut into contiguous chunks of ``chunk_seconds``; chunks are assigned
  to test (``test_fraction``), then validation (``val_fraction`` of the rest) and train, stratified
  by class with a seeded shuffle. The tuning proxy is a stratified ``proxy_fraction`` of the
  non-test chunks, itself split into proxy_train / proxy_val (``proxy_val_fraction``).
- ``runs``: whole runs go to test, validation and train, stratified by class; no run is shared.
  The tuning proxy is the train / validation split itself.

- ``kfold`` / ``runs-kfold``: cross-validation. The chunks of every run (``kfold``) or the whole runs
  (``runs-kfold``) are cut into ``folds`` stratified folds; test is fold ``fold`` and validation a
  stratified ``val_fraction`` of the rest, so the ``folds`` splits of ``test_fold_configs`` test every
  chunk (or run) exactly once. The tuning proxy is drawn as in ``paper`` (chunks) or ``runs``.

Calibration chunks (``calibration_fraction`` > 0, any protocol): a stratified fraction of the non-test
chunks (or runs) is set aside before validation and train are drawn: no model trains or early-stops on
them, so the temperature and rejection threshold fitted on them see data as new as test.

Cross-fitting (``val_folds`` K > 0, any protocol): the non-test chunks (or runs) are cut into K
stratified folds; validation is fold ``val_fold`` and train the other K − 1, so the K splits of
``cross_fit_configs`` validate every non-test window once and share one test set.

Windows are built inside chunks only, so no window crosses a chunk boundary. An optional guard
gap drops the first ``gap_seconds`` of a chunk whose predecessor in the same run belongs to
another subset, so data of different subsets is at least that far apart in time.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from surfclass.datasets.store import PreparedDataset, View
from surfclass.errors import ConfigError, DataError
from surfclass.io import read_json, sha256_json, write_json_atomic

PROTOCOLS = ("paper", "runs", "kfold", "runs-kfold")
#: the cross-validation protocols: test is one of `folds` stratified folds
KFOLD_PROTOCOLS = ("kfold", "runs-kfold")
ROLES = ("train", "val", "test", "calibration", "proxy_train", "proxy_val")


@dataclass(frozen=True)
class SplitConfig:
    """Parameters of a split; identical configs on identical data give identical splits."""

    protocol: str = "paper"
    chunk_seconds: float = 10.0
    test_fraction: float = 0.2
    val_fraction: float = 0.2
    proxy_fraction: float = 0.4
    proxy_val_fraction: float = 0.2
    gap_seconds: float = 0.0
    seed: int = 69
    #: the share of the non-test chunks (or runs) set aside as calibration chunks; 0 = off (validation calibrates)
    calibration_fraction: float = 0.0
    #: cross-fitting: validation is fold `val_fold` of `val_folds` stratified folds of the non-test chunks
    #: (or runs) instead of a `val_fraction` of them; 0 = off
    val_folds: int = 0
    val_fold: int = 0
    #: kfold protocols: the number of folds and the one tested
    folds: int = 5
    fold: int = 0

    def __post_init__(self) -> None:
        if self.protocol not in PROTOCOLS:
            raise ConfigError(f"unknown protocol {self.protocol!r}; expected one of {', '.join(PROTOCOLS)}")
        if self.chunk_seconds <= 0:
            raise ConfigError(f"chunk_seconds must be > 0, got {self.chunk_seconds}")
        for name in ("test_fraction", "val_fraction", "proxy_val_fraction"):
            value = getattr(self, name)
            if not 0 < value < 1:
                raise ConfigError(f"{name} must be between 0 and 1 (exclusive), got {value}")
        if not 0 < self.proxy_fraction <= 1:
            raise ConfigError(f"proxy_fraction must be in (0, 1], got {self.proxy_fraction}")
        if self.gap_seconds < 0:
            raise ConfigError(f"gap_seconds must be >= 0, got {self.gap_seconds}")
        if not 0 <= self.calibration_fraction < 1:
            raise ConfigError(f"calibration_fraction must be in [0, 1), got {self.calibration_fraction}")
        if self.val_folds == 1 or self.val_folds < 0:
            raise ConfigError(f"val_folds must be 0 (off) or at least 2, got {self.val_folds}")
        if not 0 <= self.val_fold < max(self.val_folds, 1):
            raise ConfigError(f"val_fold must be in 0 … {max(self.val_folds - 1, 0)}, got {self.val_fold}")
        if self.folds < 2:
            raise ConfigError(f"folds must be at least 2, got {self.folds}")
        if not 0 <= self.fold < self.folds:
            raise ConfigError(f"fold must be in 0 … {self.folds - 1}, got {self.fold}")
        if self.protocol not in KFOLD_PROTOCOLS and (self.folds, self.fold) != (5, 0):
            raise ConfigError(
                f"folds and fold apply to the {' and '.join(KFOLD_PROTOCOLS)} protocols, not {self.protocol!r}"
            )

    @property
    def cross_validated(self) -> bool:
        """Whether the test set is one fold of a cross-validation (`kfold`, `runs-kfold`)."""
        return self.protocol in KFOLD_PROTOCOLS

    @property
    def by_runs(self) -> bool:
        """Whether whole runs (not chunks) are assigned to subsets."""
        return self.protocol in ("runs", "runs-kfold")

    @property
    def run_roles(self) -> tuple[str, ...]:
        """The roles a trained run has windows of: train, val, test, and calibration when set aside."""
        return ("train", "val", "test", "calibration") if self.calibration_fraction else ("train", "val", "test")

    @property
    def calibration_role(self) -> str:
        """The role whose windows fit the temperature and rejection threshold: `calibration` when set aside,
        else `val`."""
        return "calibration" if self.calibration_fraction else "val"

    def to_dict(self) -> dict[str, Any]:
        """The fields as a dict; the calibration, cross-fitting and k-fold fields only where they apply, so the
        keys of other splits stay as they were."""
        raw = asdict(self)
        if not self.calibration_fraction:
            del raw["calibration_fraction"]
        if not self.val_folds:
            del raw["val_folds"], raw["val_fold"]
        if not self.cross_validated:
            del raw["folds"], raw["fold"]
        return raw

    def test_fold_configs(self) -> list[SplitConfig]:
        """The `folds` splits of a cross-validation: each fold tested once."""
        if not self.cross_validated:
            raise ConfigError(f"protocol {self.protocol!r} has no test folds; use {' or '.join(KFOLD_PROTOCOLS)}")
        return [replace(self, fold=fold) for fold in range(self.folds)]

    def cross_fit_configs(self, folds: int) -> list[SplitConfig]:
        """The `folds` splits of a cross-fitted ensemble: the same test set, validation on each fold in turn."""
        return [replace(self, val_folds=folds, val_fold=fold) for fold in range(folds)]

    @property
    def tag(self) -> str:
        """'' for the default split of the protocol, else a short name of how it differs (e.g. `chunk2s`,
        `seed7`, plus a hash when other fields differ): what keeps studies and records of splits apart."""
        return self.name_tag(pooled=False)

    @property
    def pooled_tag(self) -> str:
        """The tag of a whole cross-validation (`cv5…`), its test fold left out: what names pooled results."""
        return self.name_tag(pooled=True)

    def name_tag(self, pooled: bool) -> str:
        default = SplitConfig(protocol=self.protocol)
        parts = []
        if self.cross_validated:
            parts.append(f"cv{self.folds}" if pooled else f"test{self.fold}of{self.folds}")
        if self.chunk_seconds != default.chunk_seconds:
            parts.append(f"chunk{self.chunk_seconds:g}s")
        if self.seed != default.seed:
            parts.append(f"seed{self.seed}")
        if self.val_folds:
            parts.append(f"fold{self.val_fold}of{self.val_folds}")
        plain = replace(
            self, chunk_seconds=default.chunk_seconds, seed=default.seed, val_folds=0, val_fold=0, fold=default.fold
        )
        if plain != default:
            parts.append(sha256_json(replace(self, fold=0).to_dict() if pooled else self.to_dict())[:8])
        return "-".join(parts)


@dataclass
class Split:
    """A split of one view: a table of chunks (row ranges) with their subset and proxy role."""

    dataset: str
    view: str
    rate: float
    data_fingerprint: str
    config: SplitConfig
    #: columns run, chunk, start, stop, label, subset ("train"/"val"/"test"/"calibration"),
    #: proxy ("proxy_train"/"proxy_val"/"")
    chunks: pd.DataFrame = field(repr=False)

    @property
    def roles(self) -> tuple[str, ...]:
        """The roles of this split (`calibration` only when it sets calibration chunks aside)."""
        return tuple(r for r in ROLES if r != "calibration" or self.config.calibration_fraction)

    @property
    def key(self) -> str:
        """Short content key of the split's inputs (data, view, config)."""
        return sha256_json({"data": self.data_fingerprint, "view": self.view, "config": self.config.to_dict()})[:12]

    @property
    def gap_rows(self) -> int:
        return round(self.config.gap_seconds * self.rate)

    def segments(self, role: str) -> np.ndarray:
        """Row ranges [start, stop) of one role, guard gaps applied, as an (n, 2) int64 array."""
        if role not in ROLES:
            raise ConfigError(f"unknown split role {role!r}; expected one of {', '.join(ROLES)}")
        column = "proxy" if role.startswith("proxy") else "subset"
        assignment = self.chunks[column].to_numpy()
        start = self.chunks["start"].to_numpy().copy()
        stop = self.chunks["stop"].to_numpy()
        if self.gap_rows:
            run = self.chunks["run"].to_numpy()
            previous_differs = np.zeros(len(start), dtype=bool)
            previous_differs[1:] = (run[1:] == run[:-1]) & (assignment[1:] != assignment[:-1]) & (assignment[:-1] != "")
            start[previous_differs] = np.minimum(start[previous_differs] + self.gap_rows, stop[previous_differs])
        keep = (assignment == role) & (stop > start)
        return np.stack([start[keep], stop[keep]], axis=1).astype(np.int64)

    def rows(self, role: str) -> np.ndarray:
        """Indices of the view rows that belong to a role."""
        segments = self.segments(role)
        if len(segments) == 0:
            return np.empty(0, dtype=np.int64)
        return np.concatenate([np.arange(a, b) for a, b in segments])

    def summary(self, classes: list[str], seq_len: int | None = None) -> dict[str, dict[str, dict[str, int]]]:
        """Chunks and rows per role and class; with `seq_len`, also the windows of that length and the chunks
        too short to hold one (`short`), which are counted among the chunks but give no window."""
        out: dict[str, dict[str, dict[str, int]]] = {}
        chunk_labels = self.chunks["label"].to_numpy()
        starts = self.chunks["start"].to_numpy()
        for role in self.roles:
            segments = self.segments(role)
            labels = chunk_labels[np.searchsorted(starts, segments[:, 0], side="right") - 1]
            lengths = segments[:, 1] - segments[:, 0]
            out[role] = {}
            for k, c in enumerate(classes):
                mine = lengths[labels == k]
                entry = {"chunks": len(mine), "rows": int(mine.sum())}
                if seq_len is not None:
                    entry["windows"] = int(np.maximum(mine - seq_len + 1, 0).sum())
                    entry["short"] = int((mine < seq_len).sum())
                out[role][c] = entry
        return out

    def to_dict(self) -> dict[str, Any]:
        return {
            "dataset": self.dataset,
            "view": self.view,
            "rate": self.rate,
            "data_fingerprint": self.data_fingerprint,
            "config": self.config.to_dict(),
            "chunks": {c: self.chunks[c].tolist() for c in self.chunks.columns},
        }

    @classmethod
    def from_dict(cls, raw: dict[str, Any]) -> Split:
        return cls(
            dataset=raw["dataset"],
            view=raw["view"],
            rate=float(raw["rate"]),
            data_fingerprint=raw["data_fingerprint"],
            config=SplitConfig(**raw["config"]),
            chunks=pd.DataFrame(raw["chunks"]),
        )


def cut_chunks(view: View, chunk_rows: int | None) -> pd.DataFrame:
    """Cut every run of a view into contiguous chunks of `chunk_rows` rows (None: one chunk per run)."""
    parts = []
    labels = view.run_labels()
    for (start, stop), run, label in zip(view.run_bounds, view.run_ids, labels, strict=True):
        step = (stop - start) if chunk_rows is None else chunk_rows
        starts = np.arange(start, stop, step)
        parts.append(
            pd.DataFrame(
                {
                    "run": np.int64(run),
                    "chunk": np.arange(len(starts)),
                    "start": starts,
                    "stop": np.minimum(starts + step, stop),
                    "label": np.int64(label),
                }
            )
        )
    return pd.concat(parts, ignore_index=True)


def stratified_pick(
    items: np.ndarray, labels: np.ndarray, fraction: float, seed: int, *, what: str, classes: list[str], view: str
) -> tuple[np.ndarray, np.ndarray]:
    """Split `items` into (rest, picked) with `fraction` picked, stratified by `labels`."""
    counts = np.bincount(labels, minlength=len(classes))
    for code, count in enumerate(counts):
        if 0 < count < 2:
            raise DataError(
                f"class {classes[code]!r} has only {count} {what} in view {view!r}; a stratified split needs "
                f"at least 2 per class (use shorter chunks, or another protocol)"
            )
    from sklearn.model_selection import train_test_split  # local: keeps `import surfclass` light

    try:
        rest, picked = train_test_split(items, test_size=fraction, stratify=labels, random_state=seed)
    except ValueError as exc:
        present = {classes[k]: int(n) for k, n in enumerate(counts) if n}
        raise DataError(
            f"cannot split {len(items)} {what} of view {view!r} stratified with fraction {fraction}: {exc} "
            f"(per class: {present})"
        ) from None
    return np.sort(rest), np.sort(picked)


def stratified_folds(
    items: np.ndarray, labels: np.ndarray, folds: int, seed: int, *, what: str, classes: list[str], view: str
) -> np.ndarray:
    """The fold (0 … folds − 1) of each of `items`, stratified by `labels` with a seeded shuffle."""
    counts = np.bincount(labels, minlength=len(classes))
    for code, count in enumerate(counts):
        if 0 < count < folds:
            raise DataError(
                f"class {classes[code]!r} has only {count} {what} in view {view!r}; {folds} stratified "
                f"folds need at least {folds} per class (use fewer folds or shorter chunks)"
            )
    from sklearn.model_selection import StratifiedKFold  # local: keeps `import surfclass` light

    fold_of = np.empty(len(items), dtype=np.int64)
    splitter = StratifiedKFold(n_splits=folds, shuffle=True, random_state=seed)
    for fold, (_, held_out) in enumerate(splitter.split(np.zeros(len(items)), labels)):
        fold_of[held_out] = fold
    return fold_of


def make_split(prepared: PreparedDataset, view_name: str, config: SplitConfig) -> Split:
    """Compute a split of one view of a prepared dataset."""
    view = prepared.view(view_name)
    classes = prepared.classes
    common = {"classes": classes, "view": view_name}
    if not config.by_runs:
        chunk_rows = round(config.chunk_seconds * view.rate)
        if chunk_rows < 1:
            raise ConfigError(f"chunk_seconds {config.chunk_seconds} is shorter than one row at {view.rate:g} Hz")
        chunks = cut_chunks(view, chunk_rows)
        units, unit_labels, what = np.arange(len(chunks)), chunks["label"].to_numpy(), "chunks"
    else:
        chunks = cut_chunks(view, None)
        units, unit_labels, what = chunks["run"].to_numpy(), chunks["label"].to_numpy(), "runs"
    label_of = dict(zip(units, unit_labels, strict=True))

    def pick(items: np.ndarray, fraction: float) -> tuple[np.ndarray, np.ndarray]:
        labels = np.array([label_of[i] for i in items], dtype=np.int64)
        return stratified_pick(items, labels, fraction, config.seed, what=what, **common)

    def fold(items: np.ndarray, folds: int, index: int, kind: str) -> tuple[np.ndarray, np.ndarray]:
        labels = np.array([label_of[i] for i in items], dtype=np.int64)
        fold_of = stratified_folds(items, labels, folds, config.seed, what=kind, **common)
        return items[fold_of != index], items[fold_of == index]

    if config.cross_validated:
        development, test = fold(units, config.folds, config.fold, what)
    else:
        development, test = pick(units, config.test_fraction)
    calibration = units[:0]
    if config.calibration_fraction:
        development, calibration = pick(development, config.calibration_fraction)
    if config.val_folds:
        train, val = fold(development, config.val_folds, config.val_fold, f"non-test {what}")
    else:
        train, val = pick(development, config.val_fraction)
    if not config.by_runs:
        proxy = development if config.proxy_fraction >= 1 else pick(development, config.proxy_fraction)[1]
        proxy_train, proxy_val = pick(proxy, config.proxy_val_fraction)
    else:
        proxy_train, proxy_val = train, val

    key = units if not config.by_runs else chunks["run"].to_numpy()
    subset = np.full(len(chunks), "", dtype=object)
    for name, members in (("train", train), ("val", val), ("test", test), ("calibration", calibration)):
        subset[np.isin(key, members)] = name
    proxy_role = np.full(len(chunks), "", dtype=object)
    for name, members in (("proxy_train", proxy_train), ("proxy_val", proxy_val)):
        proxy_role[np.isin(key, members)] = name
    chunks["subset"] = subset.astype(str)
    chunks["proxy"] = proxy_role.astype(str)
    return Split(
        dataset=prepared.name,
        view=view_name,
        rate=view.rate,
        data_fingerprint=prepared.fingerprint,
        config=config,
        chunks=chunks,
    )


def split_path(prepared: PreparedDataset, split: Split) -> Path:
    return prepared.path / "splits" / split.view / f"{split.config.protocol}-{split.key}.json"


def get_split(prepared: PreparedDataset, view_name: str, config: SplitConfig, save: bool = True) -> Split:
    """The split for (view, config): loaded from the prepared folder when saved there, else made and saved.

    Every model of a comparison therefore trains and tests on the very same chunks.
    """
    split = make_split(prepared, view_name, config)
    path = split_path(prepared, split)
    if path.is_file():
        saved = Split.from_dict(read_json(path))
        if saved.chunks.equals(split.chunks):
            return saved
    if save:
        write_json_atomic(path, split.to_dict())
    return split
