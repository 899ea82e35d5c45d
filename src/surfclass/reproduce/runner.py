"""`surfclass reproduce`: tune, train and evaluate every cell of a paper table; resumable.

For each protocol, stage 1 tunes the window length of each deep model on the representative
feature set of each view; stage 2 tunes the model's hyper-parameters and learning rate per feature
set with that length fixed; the final model is then trained with `seeds` seeds and evaluated once
on the test windows. Classical baselines skip both stages. Every finished step leaves a JSON
record under `<workdir>/reproduce/<dataset>/<budget key>/<protocol>/` (`<protocol>-<split tag>/` for a
split other than the default, e.g. `paper-chunk2s`), the tuning steps under the key of the budget
without its training monitor and ensemble (`Budget.for_tuning`); a record that exists is not
computed again (a cell's record also needs a run of every seed asked for: one of fewer seeds trains the
missing seeds), so a killed reproduction continues where it stopped. The steps form independent
chains, one per protocol, model and view: `workers` processes compute different chains at once.
"""

from __future__ import annotations

import multiprocessing
import os
import statistics
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, wait
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, NamedTuple

import optuna

from surfclass.datasets.store import PreparedDataset
from surfclass.errors import ConfigError, DataError
from surfclass.evaluation.metrics import paired_accuracy_difference
from surfclass.io import read_json, write_json_atomic
from surfclass.models import BASELINES, baseline_module, canonical_name, is_baseline, list_models
from surfclass.paths import resolve_workdir
from surfclass.reproduce.budgets import Budget
from surfclass.reproduce.provenance import stamp
from surfclass.reproduce.reference import Reference, reference_for
from surfclass.splits import KFOLD_PROTOCOLS, PROTOCOLS, SplitConfig
from surfclass.training.config import TrainConfig
from surfclass.training.crossval import pool_folds
from surfclass.training.trainer import RunResult, screen, train
from surfclass.tuning import TuneConfig, finished_trial_seconds, tune

#: the paper's four deep models, in its column order
DEEP_MODELS = ("rnn", "cnn", "mamba", "transformer")
#: the deep models by their cost per cell under the `fast` budget, the slowest first
SLOWEST_FIRST = ("transformer", "mamba", "rnn", "cnn")


@dataclass(frozen=True)
class ReproduceConfig:
    """What to reproduce: a dataset's table under some protocols, with a budget and a number of seeds."""

    dataset: str
    budget: Budget
    protocols: tuple[str, ...] = ("paper",)
    seeds: int = 1
    models: tuple[str, ...] = DEEP_MODELS
    feature_sets: tuple[str, ...] | None = None  # default: the paper table's rows, else every feature set
    chunk_seconds: float = 10.0
    split_seed: int = 69
    gap_seconds: float = 0.0
    folds: int = 5  # kfold protocols: test folds; each fold is tuned on its own non-test part (nested)
    threads: int | None = None
    jobs: int = 1  # tuning worker processes per study
    workers: int = 1  # processes computing different chains (protocol, model, view) at once

    def __post_init__(self) -> None:
        if self.seeds < 1:
            raise ConfigError(f"seeds must be >= 1, got {self.seeds}")
        if self.workers < 1:
            raise ConfigError(f"workers must be >= 1, got {self.workers}")
        unknown = [p for p in self.protocols if p not in PROTOCOLS]
        if unknown or not self.protocols:
            raise ConfigError(f"unknown protocol(s) {unknown}; expected some of {', '.join(PROTOCOLS)}")
        for protocol in self.protocols:
            self.split(protocol)  # folds out of range are named here

    def split(self, protocol: str, fold: int = 0) -> SplitConfig:
        """The split of `protocol`; of its test fold `fold` for the cross-validation protocols."""
        folds = {"folds": self.folds, "fold": fold} if protocol in KFOLD_PROTOCOLS else {}
        return SplitConfig(
            protocol=protocol,
            chunk_seconds=self.chunk_seconds,
            seed=self.split_seed,
            gap_seconds=self.gap_seconds,
            **folds,
        )

    def folds_of(self, protocol: str) -> list[int | None]:
        """The test folds tuned and trained one by one: each fold of a cross-validation, else one (None)."""
        return list(range(self.folds)) if protocol in KFOLD_PROTOCOLS else [None]


def read_record(path: Path, *keys: str) -> dict[str, Any]:
    """A step record holding `keys`; a broken one is a DataError that names it (deleting it recomputes the step)."""
    try:
        record = read_json(path)
    except ValueError as error:
        raise DataError(f"not a JSON step record ({error}); delete it to compute the step again", file=path) from None
    missing = [key for key in keys if not isinstance(record, dict) or key not in record]
    if missing:
        raise DataError(f"the step record lacks {', '.join(missing)}; delete it to compute the step again", file=path)
    return record


class Chain(NamedTuple):
    """Steps that depend on each other: a model's stage 1 on a view, then its cells of that view's sets.
    Different chains share nothing, so `workers` processes compute them at once."""

    protocol: str
    model: str
    view: str


@dataclass
class Plan:
    """The resolved table: feature sets (rows), models (columns) and stage-1 studies per view."""

    sets: list[str]
    models: list[str]
    representative: dict[str, str]  # view -> feature set tuned in stage 1 (any of the dataset's sets)
    views: dict[str, str] = field(default_factory=dict)  # feature set -> view, every set of the dataset


def reproduce_dir(workdir: str | Path | None, dataset: str, budget: Budget) -> Path:
    return resolve_workdir(workdir) / "reproduce" / dataset / budget.key


def known_models() -> list[str]:
    """Deep models from the registry plus the classical baselines."""
    return [*list_models(), *BASELINES]


def is_deep(model: str) -> bool:
    return model in list_models()


def cell_train_config(budget: Budget, cell: TrainConfig, rate: float) -> TrainConfig:
    """A cell's training (its model, set, split, tuned length, parameters, lr and seed) on `budget`'s schedule,
    stride and options; the deep models' options (resampling, clipping, ensembles, weight averaging) leave the
    baselines alone."""
    deep = is_deep(cell.model)
    return replace(
        cell,
        batch_size=budget.batch_size,
        train_stride=budget.stride(rate),
        resample_train=(budget.resample_train or budget.resample_final) and deep,
        epochs=budget.epochs,
        extend_epochs=budget.extend_epochs,
        early_stopping=budget.early_stopping,
        improving_window=budget.improving_window,
        monitor=budget.monitor,
        grad_clip=budget.grad_clip if deep else None,
        ensemble=budget.ensemble if deep else 1,
        ema_decay=budget.ema_decay if deep else 0.0,
    )


def table_cell_config(
    table: dict[str, Any], prepared: PreparedDataset, model: str, features: str, protocol: str = "paper"
) -> TrainConfig:
    """The training of one tuned cell of a reproduction table (`table.json`): its window length, hyper-parameters
    and learning rate (tuned on the proxy split only) on the table's budget schedule, split seed and chunks."""
    records = {(r["protocol"], r["model"], r["features"]): r for r in table["records"] if "features" in r}
    key = (protocol, canonical_name(model), features)
    if key not in records:
        raise ConfigError(f"the {table['dataset']} table has no {protocol}-protocol {model} cell of {features}")
    record = records[key]
    split = SplitConfig(protocol=protocol, chunk_seconds=table["chunk_seconds"], seed=table["split_seed"])
    cell = TrainConfig(
        dataset=table["dataset"],
        model=key[1],
        features=features,
        split=split,
        seq_len=record["seq_len"],
        params=record["params"],
        lr=record["lr"],
        threads=1,
    )
    return cell_train_config(Budget(**table["budget"]), cell, prepared.view(record["view"]).rate)


def make_plan(config: ReproduceConfig, prepared: PreparedDataset, reference: Reference | None) -> Plan:
    """Rows, columns and stage-1 sets; unknown names are a ConfigError that lists the valid ones."""
    definition = prepared.definition
    sets = list(config.feature_sets or (reference.sets if reference else definition.feature_sets))
    for name in sets:
        definition.feature_set(name)  # raises with the valid names
    unknown = [m for m in config.models if m not in known_models()]
    if unknown:
        raise ConfigError(f"unknown model(s) {unknown}; expected some of {', '.join(known_models())}")
    for model in filter(is_baseline, config.models):
        baseline_module(model)  # a missing extra is named before any work starts
    views = {name: feature_set.view for name, feature_set in definition.feature_sets.items()}
    # stage 1 of a view runs on the paper's set for it, else the view's widest set, chosen among all the
    # dataset's sets rather than the requested ones: a table of a few sets shares its stage 1 with the whole table
    representative = {}
    for view in dict.fromkeys(views[name] for name in sets):
        chosen = reference.representative.get(view) if reference else None
        if chosen not in views:
            chosen = max((s for s in views if views[s] == view), key=lambda s: len(definition.feature_set(s).columns))
        representative[view] = chosen
    return Plan(sets, list(config.models), representative, views)


class Reproduction:
    """The steps of one reproduction and their records; `run()` computes what is missing."""

    def __init__(
        self,
        config: ReproduceConfig,
        workdir: str | Path | None = None,
        on_step: Callable[[str, dict[str, Any]], None] | None = None,
    ) -> None:
        self.config = config
        self.workdir = workdir
        self.prepared = PreparedDataset.open(config.dataset, workdir)
        self.reference = reference_for(config.dataset)
        self.plan = make_plan(config, self.prepared, self.reference)
        self.folder = reproduce_dir(workdir, config.dataset, config.budget)
        # budgets that differ in the training's monitor or ensemble alone share their studies and window lengths
        self.tuning_folder = reproduce_dir(workdir, config.dataset, config.budget.for_tuning())
        # the baselines neither resample nor monitor: budgets that differ in those alone share their cells
        self.baseline_folder = reproduce_dir(workdir, config.dataset, config.budget.for_baselines())
        self.on_step = on_step or (lambda _label, _record: None)
        # the commit of the code this process loaded: the checkout may move on while the steps compute
        self.provenance = stamp()

    # -- layout ---------------------------------------------------------------------------------
    def protocol_folder(self, folder: Path, protocol: str, fold: int | None = None) -> Path:
        """The records of a protocol; a split other than its default (chunk length, seed) has its own. A
        cross-validation keeps each test fold's tuning apart (`fold`) and its pooled cells together (None)."""
        split = self.config.split(protocol, fold or 0)
        tag = split.tag if fold is not None else split.pooled_tag
        return folder / (f"{protocol}-{tag}" if tag else protocol)

    def stage1_path(self, protocol: str, model: str, view: str, fold: int | None = None) -> Path:
        return self.protocol_folder(self.tuning_folder, protocol, fold) / "seq_len" / f"{model}-{view}.json"

    def cell_path(self, protocol: str, model: str, features: str) -> Path:
        folder = self.folder if is_deep(model) else self.baseline_folder
        return self.protocol_folder(folder, protocol) / "cells" / f"{model}-{features}.json"

    def storage(self, protocol: str, fold: int | None = None) -> str:
        path = self.protocol_folder(self.tuning_folder, protocol, fold) / "studies.db"
        path.parent.mkdir(parents=True, exist_ok=True)
        return f"sqlite:///{path.resolve()}"

    def steps(self) -> Iterator[tuple[str, Chain, Path, Callable[[], dict[str, Any]]]]:
        """Every step in order as (label, chain, record path, compute function)."""
        for protocol in self.config.protocols:
            for view, features in self.plan.representative.items():
                for model in filter(is_deep, self.plan.models):
                    for fold in self.config.folds_of(protocol):
                        yield (
                            f"{protocol}{fold_text(fold)} {model} window length on {features}",
                            Chain(protocol, model, view),
                            self.stage1_path(protocol, model, view, fold),
                            lambda p=protocol, m=model, v=view, f=features, k=fold: self.tune_seq_len(p, m, v, f, k),
                        )
            for features in self.plan.sets:
                for model in self.plan.models:
                    yield (
                        f"{protocol} {features} {model}",
                        Chain(protocol, model, self.plan.views[features]),
                        self.cell_path(protocol, model, features),
                        lambda p=protocol, m=model, f=features: self.run_cell(p, m, f),
                    )

    def run(self) -> list[dict[str, Any]]:
        """Compute every missing step (complete ones are read back) and return the cell records."""
        chains = list(dict.fromkeys(chain for _, chain, path, _ in self.steps() if not self.is_done(path)))
        if self.config.workers > 1 and len(chains) > 1:
            self.run_in_workers(sorted(chains, key=self.chain_priority))
            return self.cell_records()
        for label, _, path, compute in self.steps():
            if self.is_done(path):
                continue
            started = time.perf_counter()
            record = compute()
            # wall time of this computation (a step resumed after a kill counts its last session only)
            record["wall_seconds"] = time.perf_counter() - started
            record.update(self.provenance)
            write_json_atomic(path, record)
            self.on_step(label, record)
        return self.cell_records()

    def run_in_workers(self, chains: list[Chain]) -> None:
        """Compute the chains in `workers` processes at once, each chain in one; report steps as they land.

        Each process gets `threads` CPU threads, by default the machine's CPUs shared out among the workers.
        A chain that fails does not stop the others: the first error is raised once every chain is done.
        """
        threads = self.config.threads or max(1, (os.cpu_count() or 1) // self.config.workers)
        unreported = [(label, path) for label, _, path, _ in self.steps() if not self.is_done(path)]

        def report_landed() -> None:
            for label, path in list(unreported):
                if self.is_done(path):
                    unreported.remove((label, path))
                    self.on_step(label, read_record(path))

        for protocol in self.config.protocols:  # the workers would race to create the tables of a new storage
            for fold in self.config.folds_of(protocol):
                optuna.storages.RDBStorage(self.storage(protocol, fold))
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(min(self.config.workers, len(chains)), mp_context=context) as pool:
            futures = [pool.submit(run_chain, self.chain_config(chain, threads), self.workdir) for chain in chains]
            running = futures
            while running:
                _, running = wait(running, timeout=1.0)
                report_landed()
        errors = [f.exception() for f in futures if f.exception() is not None]
        if errors:
            raise errors[0]

    def chain_priority(self, chain: Chain) -> tuple[bool, float, int]:
        """Workers start the costly chains first: deep models on the views of the highest rate (longest windows),
        the slowest model first within a view (Transformer, then Mamba, GRU and CNN, as measured on BorealTC)."""
        cost_rank = SLOWEST_FIRST.index(chain.model) if chain.model in SLOWEST_FIRST else len(SLOWEST_FIRST)
        return not is_deep(chain.model), -self.prepared.view(chain.view).rate, cost_rank

    def chain_config(self, chain: Chain, threads: int) -> ReproduceConfig:
        """The reproduction of one chain alone, in one process with `threads` threads."""
        sets = tuple(s for s in self.plan.sets if self.plan.views[s] == chain.view)
        return replace(
            self.config,
            protocols=(chain.protocol,),
            models=(chain.model,),
            feature_sets=sets,
            threads=threads,
            workers=1,
        )

    def is_done(self, path: Path) -> bool:
        """A step is done when its record exists; a cell's when it also holds a run of every seed asked for."""
        return self.finished_cell(path) is not None if path.parent.name == "cells" else path.is_file()

    def finished_cell(self, path: Path) -> dict[str, Any] | None:
        """A cell's record when it holds a run of every seed asked for, else None: one computed with fewer seeds
        is continued (its finished trainings are found, the missing seeds train)."""
        if not path.is_file():
            return None
        record = read_record(path, "runs")
        return record if len(record["runs"]) >= self.config.seeds else None

    def pending(self) -> int:
        return sum(not self.is_done(path) for _, _, path, _ in self.steps())

    def cell_records(self) -> list[dict[str, Any]]:
        """The records of the finished cells of every protocol (in table order), each with the runs of the seeds
        asked for (a record of more seeds gives its first ones)."""
        records = []
        for protocol in PROTOCOLS:
            for features in self.plan.sets:
                for model in self.plan.models:
                    record = self.finished_cell(self.cell_path(protocol, model, features))
                    if record is not None:
                        records.append({**record, "runs": record["runs"][: self.config.seeds]})
        return records

    def stage1_records(self) -> list[dict[str, Any]]:
        """The stage-1 records of the table's deep models and views, of every protocol found."""
        records = []
        for protocol in PROTOCOLS:
            for fold in self.config.folds_of(protocol):
                folder = self.protocol_folder(self.tuning_folder, protocol, fold) / "seq_len"
                for path in sorted(folder.glob("*.json")):
                    record = read_record(path, "seq_len")
                    if record.get("model") in self.plan.models and record.get("view") in self.plan.representative:
                        records.append(record)
        return records

    def import_table(self, path: str | Path) -> tuple[int, int]:
        """Take the finished steps of a reproduction's `table.json` into this work directory.

        The table must come from the same prepared data (fingerprint), split and budget. A table of a budget
        that differs in `monitor` alone gives its window lengths and baseline cells; one that differs in
        `resample_train` gives its baseline cells only: those are what the two budgets share. A table of another
        number of seeds gives its window lengths only (stage 1 trains no seeds).
        A record already here is kept. Returns how many records were written and how many were here.
        """
        path = Path(path)
        try:
            table = read_json(path)
        except (OSError, ValueError) as error:
            raise DataError(f"cannot read the reproduction table ({error})", file=path) from None
        needed = ("dataset", "budget", "seeds", "split_seed", "chunk_seconds", "data_fingerprint", "records", "stage1")
        missing = [key for key in needed if not isinstance(table, dict) or key not in table]
        if missing:
            raise DataError(f"not a reproduction table.json: it lacks {', '.join(missing)}", file=path)
        config = self.config
        if table["dataset"] != config.dataset:
            raise ConfigError(f"{path} is a table of {table['dataset']!r}, not of {config.dataset!r}")
        if table["data_fingerprint"] != self.prepared.fingerprint:
            raise DataError(
                f"computed on other data (fingerprint {table['data_fingerprint'][:12]}, the prepared "
                f"{config.dataset} has {self.prepared.fingerprint[:12]}); prepare the same source and options (data "
                "prepared by an older surfclass keeps its older fingerprint until `prepare --force`)",
                file=path,
            )
        ours = (config.split_seed, config.chunk_seconds, config.gap_seconds, config.folds)
        theirs = (
            table["split_seed"],
            table["chunk_seconds"],
            table.get("gap_seconds", 0.0),
            table.get("folds", config.folds),
        )
        if theirs != ours:
            raise ConfigError(
                f"{path} has split seed, chunk and gap seconds, folds {theirs}; this reproduction uses {ours}"
            )
        try:
            budget = Budget(**table["budget"])
        except TypeError as error:
            raise DataError(f"the table's budget is not a budget ({error})", file=path) from None
        same_budget = budget == config.budget
        same_seeds = table["seeds"] == config.seeds
        if budget.for_baselines() != config.budget.for_baselines():
            raise ConfigError(
                f"{path} was computed under the {budget.key} budget; this reproduction uses {config.budget.key}"
            )
        try:  # every target first: a broken record stops the import before anything is written
            steps = [
                (self.cell_path(r["protocol"], r["model"], r["features"]), r)
                for r in table["records"]
                if same_seeds and (same_budget or not is_deep(r["model"]))
            ]
            if budget.for_tuning() == config.budget.for_tuning():
                steps += [(self.stage1_path(r["protocol"], r["model"], r["view"]), r) for r in table["stage1"]]
        except KeyError as error:
            raise DataError(f"a step record of the table lacks {error}", file=path) from None
        except TypeError:
            raise DataError("a step record of the table is not a JSON object", file=path) from None
        written = present = 0
        for target, record in steps:
            if target.is_file():
                present += 1
                continue
            write_json_atomic(target, record)
            written += 1
        return written, present

    # -- steps ----------------------------------------------------------------------------------
    def tune_config(
        self, protocol: str, model: str, features: str, stage: str, seq_len: int | None, fold: int | None = None
    ) -> TuneConfig:
        budget = self.config.budget
        view = self.plan.views[features]
        return TuneConfig.from_options(
            dataset=self.config.dataset,
            model=model,
            features=features,
            stage=stage,
            split=self.config.split(protocol, fold or 0),
            seq_len=seq_len,
            trials=budget.seq_len_trials if stage == "seq_len" else budget.params_trials,
            epochs=budget.seq_len_epochs if stage == "seq_len" else budget.params_epochs,
            batch_size=budget.batch_size,
            train_stride=budget.stride(self.prepared.view(view).rate),
            resample_train=budget.resample_train,
            grad_clip=budget.grad_clip,
            design=budget.tuning_design,
            warm_start=self.warm_points(protocol, model, features, fold) if stage == "params" else (),
            threads=self.config.threads,
            tag=budget.for_tuning().key,
        )

    def warm_points(self, protocol: str, model: str, features: str, fold: int | None) -> tuple[dict[str, Any], ...]:
        """With the budget's `warm_start`: the best stage-2 points (hyper-parameters and lr) of the sets before
        `features` on its view among this reproduction's sets, same protocol, model and test fold. The sets of a
        view are one chain, computed in table order, so a reproduction of the same sets always starts a set from
        the same points (one of fewer sets may find a set's cell already computed from fewer)."""
        if not self.config.budget.warm_start:
            return ()
        view = self.plan.views[features]
        earlier = [s for s in self.plan.sets[: self.plan.sets.index(features)] if self.plan.views[s] == view]
        points = []
        for other in earlier:
            path = self.cell_path(protocol, model, other)
            if not path.is_file():
                continue
            record = read_record(path, "params", "lr")
            if fold is not None:
                entries = [
                    f for f in read_record(path, "folds")["folds"] if isinstance(f, dict) and f.get("fold") == fold
                ]
                if not entries or not {"params", "lr"} <= set(entries[0]):
                    raise DataError(f"cell record has no tuned parameters of test fold {fold}", file=path)
                record = entries[0]
            points.append({**record["params"], "lr": record["lr"]})
        return tuple(points)

    def run_study(self, tune_config: TuneConfig, protocol: str, fold: int | None = None) -> dict[str, Any]:
        storage = self.storage(protocol, fold)
        # another reproduction may be tuning the same study (a stage 1, a transfer's other set): wait for it
        result = tune(tune_config, workdir=self.workdir, storage=storage, jobs=self.config.jobs, wait=True)
        study = optuna.load_study(study_name=result.study_name, storage=storage)
        return {
            "study": result.study_name,
            "storage": storage,
            "best_value": result.best_value,
            "best_params": result.best_params,
            "completed": result.completed,
            "pruned": result.pruned,
            "seconds": finished_trial_seconds(study),
        }

    def tune_seq_len(
        self, protocol: str, model: str, view: str, features: str, fold: int | None = None
    ) -> dict[str, Any]:
        study = self.run_study(self.tune_config(protocol, model, features, "seq_len", None, fold), protocol, fold)
        seq_len = int(study["best_params"]["seq_len"])
        rate = self.prepared.view(view).rate
        return {
            "protocol": protocol,
            **({"fold": fold} if fold is not None else {}),
            "model": model,
            "view": view,
            "features": features,
            "seq_len": seq_len,
            "seq_seconds": seq_len / rate,
            "default_seq_len": self.prepared.definition.default_seq_len(view, model),
            "tuning": study,
        }

    def tune_cell(self, protocol: str, model: str, features: str, fold: int | None) -> CellTuning:
        """A deep model's stage-2 study on one set (with its stage-1 length); a baseline's defaults."""
        if not is_deep(model):
            return CellTuning(None, {}, TrainConfig.lr, None)
        view = self.plan.views[features]
        seq_len = read_record(self.stage1_path(protocol, model, view, fold), "seq_len")["seq_len"]
        study = self.run_study(self.tune_config(protocol, model, features, "params", seq_len, fold), protocol, fold)
        params = dict(study["best_params"])
        return CellTuning(seq_len, params, params.pop("lr"), study)

    def fold_config(
        self, protocol: str, model: str, features: str, fold: int | None, tuned: CellTuning, seed: int
    ) -> TrainConfig:
        """The final training of one seed of a cell (on one test fold of a cross-validation) under the budget."""
        rate = self.prepared.view(self.plan.views[features]).rate
        return cell_train_config(
            self.config.budget,
            TrainConfig(
                dataset=self.config.dataset,
                model=model,
                features=features,
                split=self.config.split(protocol, fold or 0),
                seq_len=tuned.seq_len,
                params=tuned.params,
                lr=tuned.lr,
                seed=seed,
                threads=self.config.threads,
            ),
            rate,
        )

    def view_sets(self, view: str) -> list[str]:
        """The sets of the whole table on `view`, whatever sets this reproduction asks for."""
        table = self.reference.sets if self.reference else list(self.prepared.definition.feature_sets)
        return [name for name in table if self.plan.views[name] == view]

    def transfer(self, protocol: str, model: str, features: str, own: CellTuning) -> tuple[CellTuning, list[dict]]:
        """The budget's `transfer`: the cell's own tuned point and the distinct best points of the other sets of
        its view (their stage-2 studies, computed here when missing), each screened on the final schedule with
        seed 0 (`screen`). Of the points whose validation accuracy beats the own one's by more than the budget's
        `transfer_margin` standard errors of the paired difference, the highest wins; none: the own point."""
        points = [(features, own)]
        for other in self.view_sets(self.plan.views[features]):
            tuned = own if other == features else self.tune_cell(protocol, model, other, None)
            if all((tuned.params, tuned.lr) != (p.params, p.lr) for _, p in points):
                points.append((other, tuned))
        screened = [screen(self.fold_config(protocol, model, features, None, t, 0), self.workdir) for _, t in points]
        own_correct = screened[0]["val_correct"]
        screening = []
        for (source, tuned), result in zip(points, screened, strict=True):
            correct, chunks = result.pop("val_correct"), result.pop("val_chunk")
            difference, error = paired_accuracy_difference(correct, own_correct, chunks)
            screening.append(
                {"from": source, "params": tuned.params, "lr": tuned.lr, **result}
                | {"difference": difference, "standard_error": error}
            )
        margin = self.config.budget.transfer_margin
        eligible = [0] + [
            i
            for i, entry in enumerate(screening[1:], 1)
            if entry["difference"] > (margin * entry["standard_error"] if margin else 0.0)
        ]
        best = max(eligible, key=lambda i: (screening[i]["val_accuracy"], -i))
        chosen = points[best][1]
        return CellTuning(own.seq_len, chosen.params, chosen.lr, own.study), [
            {**entry, "chosen": i == best} for i, entry in enumerate(screening)
        ]

    def train_fold(
        self, protocol: str, model: str, features: str, fold: int | None, tuned: CellTuning, seed: int
    ) -> tuple[TrainConfig, RunResult, dict[str, Any]]:
        """Train one seed of a cell (on one test fold of a cross-validation): its config, result and record entry."""
        config = self.fold_config(protocol, model, features, fold, tuned, seed)
        started = time.perf_counter()
        result = train(config, self.workdir, resume=True, progress=False)
        metrics = result.metrics
        seconds = metrics["training"]["seconds_total"]  # sum of epoch times: survives a resume
        if result.status != "complete":  # plus this session's windowing and final evaluation
            seconds += time.perf_counter() - started - metrics["training"]["seconds_this_session"]
        run = {
            "seed": seed,
            "run": result.path.relative_to(resolve_workdir(self.workdir)).as_posix(),
            "val_accuracy": metrics["val"]["accuracy"],
            "test_accuracy": metrics["test"]["accuracy"],
            "test_macro_f1": metrics["test"]["macro"]["f1"],
            "test_interval": metrics["test"].get("intervals", {}).get("accuracy"),
            "test_windows": metrics["test"]["windows"],
            "test_confusion": metrics["test"]["confusion"],
            "seq_len": read_json(result.path / "bundle.json")["seq_len"],
            "epochs": metrics["training"]["epochs"],
            "seconds": seconds,
        }
        return config, result, run

    def run_cell(self, protocol: str, model: str, features: str) -> dict[str, Any]:
        """Tune and train a cell; under a cross-validation protocol each test fold is tuned on its own non-test
        part and trained, and each seed's entry pools the folds' test predictions (every window tested once)."""
        view = self.plan.views[features]
        folds = self.config.folds_of(protocol)
        tuned = [self.tune_cell(protocol, model, features, fold) for fold in folds]
        screening = []
        if self.config.budget.transfer and is_deep(model) and folds == [None]:
            chosen, screening = self.transfer(protocol, model, features, tuned[0])
            tuned = [chosen]
        runs = []
        for seed in range(self.config.seeds):
            trained = [
                self.train_fold(protocol, model, features, f, t, seed) for f, t in zip(folds, tuned, strict=True)
            ]
            entries = [entry for _, _, entry in trained]
            if folds == [None]:
                runs.append(entries[0])
                continue
            pooled = pool_folds([c for c, _, _ in trained], [r for _, r, _ in trained], self.workdir)
            runs.append(
                {
                    "seed": seed,
                    "run": entries[0]["run"],
                    "val_accuracy": pooled["fold_mean"]["val_accuracy"],
                    "test_accuracy": pooled["pooled"]["accuracy"],
                    "test_macro_f1": pooled["pooled"]["macro"]["f1"],
                    "test_interval": pooled["pooled"]["intervals"]["accuracy"],
                    "test_windows": sum(e["test_windows"] for e in entries),
                    "test_confusion": pooled["pooled"]["confusion"],
                    "chunk_vote_accuracy": pooled["pooled"]["voting"]["chunk"]["mean_probability"],
                    "fold_accuracy_mean": pooled["fold_mean"]["test_accuracy"],
                    "fold_accuracy_std": pooled["fold_std"]["test_accuracy"],
                    "seq_len": int(statistics.median(e["seq_len"] for e in entries)),
                    "epochs": [e["epochs"] for e in entries],
                    "seconds": sum(e["seconds"] for e in entries),
                    "folds": [{"fold": f, **e} for f, e in zip(folds, entries, strict=True)],
                }
            )
        studies = [t.study for t in tuned if t.study is not None]
        seconds = sum(r["seconds"] for r in runs) + sum(study["seconds"] for study in studies)
        seconds += sum(entry["seconds"] for entry in screening if not entry["chosen"])  # the chosen one trains on
        rate = self.prepared.view(view).rate
        record = {
            "protocol": protocol,
            "model": model,
            "features": features,
            "view": view,
            "seq_len": runs[0]["seq_len"],
            "seq_seconds": runs[0]["seq_len"] / rate,
            "params": tuned[0].params,
            "lr": tuned[0].lr,
            "tuning": tuned[0].study,
            "runs": runs,
            "seconds": seconds,
            **({"screening": screening} if screening else {}),
        }
        if folds != [None]:  # each fold has its own tuning: the record's length is the median over the folds
            record.update(
                params=None,
                lr=statistics.median(t.lr for t in tuned),
                tuning={"seconds": sum(study["seconds"] for study in studies), "folds": studies} if studies else None,
                folds=[
                    {"fold": f, "seq_len": t.seq_len, "params": t.params, "lr": t.lr}
                    for f, t in zip(folds, tuned, strict=True)
                ],
            )
        return record


class CellTuning(NamedTuple):
    """What a cell trains with: its window length, hyper-parameters and lr, and the study that chose them."""

    seq_len: int | None
    params: dict[str, Any]
    lr: float
    study: dict[str, Any] | None


def fold_text(fold: int | None) -> str:
    return "" if fold is None else f" fold {fold}"


def run_chain(config: ReproduceConfig, workdir: str | Path | None) -> None:
    """Compute a reproduction's missing steps in this process (the target of `run_in_workers`)."""
    Reproduction(config, workdir).run()


def reproduce(
    config: ReproduceConfig,
    workdir: str | Path | None = None,
    on_step: Callable[[str, dict[str, Any]], None] | None = None,
) -> Reproduction:
    """Run (or continue) a reproduction; returns it with every step complete."""
    reproduction = Reproduction(config, workdir, on_step)
    reproduction.run()
    return reproduction
