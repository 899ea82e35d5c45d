"""Optuna studies on the tuning proxy split (never the test data).

Stage `seq_len` tunes the window length of a model (default hyper-parameters, searched from half to
twice the dataset's default length, i.e. in seconds around the paper's lengths); stage `params` keeps
the window length fixed and tunes the model's search space plus the learning rate (log-uniform in
[1e-4, 1e-2]). Each trial trains on `proxy_train` and reports the validation loss on `proxy_val`
every epoch to a Hyperband pruner; the objective is the best validation loss of the trial.

Studies live in an Optuna storage: a SQLite file in the work directory by default, or any Optuna
storage URL (PostgreSQL/MySQL for many machines, `journal:FILE` for several local processes). A
study that was stopped continues: completed trials are kept and only the missing ones run.
"""

from __future__ import annotations

import multiprocessing
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import optuna
import torch

from surfclass.datasets.store import PreparedDataset
from surfclass.errors import ConfigError
from surfclass.io import write_json_atomic
from surfclass.models import create_model, default_params, sample_params, search_space
from surfclass.paths import resolve_workdir
from surfclass.splits import SplitConfig
from surfclass.training.config import TrainConfig
from surfclass.training.data import scaled_data
from surfclass.training.fit import FitState, Fitter, fit, pick_device

STAGES = ("seq_len", "params")
LR_RANGE = (1e-4, 1e-2)


@dataclass(frozen=True)
class TuneConfig:
    """One study: a (dataset, model, feature set, protocol, stage) cell with its budget."""

    dataset: str
    model: str
    features: str
    stage: str = "params"
    split: SplitConfig = field(default_factory=SplitConfig)
    seq_len: int | None = None  # stage params: the fixed window length (default: the dataset's)
    trials: int = 80
    epochs: int = 20
    batch_size: int = 256
    train_stride: int = 1
    seed: int = 0
    threads: int | None = None
    device: str = "auto"
    #: appended to the study name, so studies of several budgets can share one storage
    tag: str = ""

    def __post_init__(self) -> None:
        if self.stage not in STAGES:
            raise ConfigError(f"unknown stage {self.stage!r}; expected one of {', '.join(STAGES)}")
        for name in ("trials", "epochs", "batch_size", "train_stride"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")

    @property
    def study_name(self) -> str:
        name = f"{self.dataset}-{self.model}-{self.features}-{self.split.protocol}-{self.stage}"
        return f"{name}-{self.tag}" if self.tag else name


@dataclass
class TuneResult:
    study_name: str
    storage: str
    best_params: dict[str, Any]
    best_value: float
    completed: int
    pruned: int
    best_path: Path


def tuning_dir(workdir: str | Path | None, dataset: str) -> Path:
    return resolve_workdir(workdir) / "tuning" / dataset


def default_storage(config: TuneConfig, workdir: str | Path | None) -> str:
    folder = tuning_dir(workdir, config.dataset)
    folder.mkdir(parents=True, exist_ok=True)
    return f"sqlite:///{(folder / 'studies.db').resolve()}"


def open_storage(url: str) -> optuna.storages.BaseStorage | str:
    """An Optuna storage: `journal:FILE` gives a journal file (safe for several local processes)."""
    if url.startswith("journal:"):
        path = url.removeprefix("journal:")
        return optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(path))
    return url


def seq_len_range(prepared: PreparedDataset, view: str, model: str) -> tuple[int, int]:
    """Window lengths searched in stage `seq_len`: half to twice the dataset's default (at least 2 rows)."""
    default = prepared.definition.default_seq_len(view, model)
    return max(2, round(default / 2)), max(3, 2 * default)


def objective_factory(config: TuneConfig, workdir: str | Path | None):
    """The objective of a study: the best proxy-validation loss of one trial's short training."""
    prepared = PreparedDataset.open(config.dataset, workdir)
    view_name = prepared.definition.feature_set(config.features).view
    fixed_seq_len = config.seq_len or prepared.definition.default_seq_len(view_name, config.model)
    low, high = seq_len_range(prepared, view_name, config.model)
    rate = prepared.manifest["views"][view_name]["rate"]
    device = pick_device(config.device)
    scaled = scaled_data(prepared, config.features, config.split, fit_role="proxy_train")  # once per study

    def objective(trial: optuna.Trial) -> float:
        if config.threads:
            torch.set_num_threads(config.threads)
        if config.stage == "seq_len":
            seq_len = trial.suggest_int("seq_len", low, high)
            params, lr = default_params(config.model), TrainConfig.lr
        else:
            seq_len = fixed_seq_len
            params = {**default_params(config.model), **sample_params(search_space(config.model), trial)}
            lr = trial.suggest_float("lr", *LR_RANGE, log=True)
        trial.set_user_attr("seq_len", seq_len)
        trial.set_user_attr("seq_seconds", seq_len / rate)
        proxy_train = scaled.windows("proxy_train", seq_len, config.train_stride)
        proxy_val = scaled.windows("proxy_val", seq_len, config.train_stride)
        torch.manual_seed(config.seed + trial.number)
        try:
            model = create_model(config.model, len(scaled.features.columns), len(prepared.classes), seq_len, **params)
        except ConfigError as exc:  # e.g. a CNN too deep for the window: not a valid point of the space
            trial.set_user_attr("invalid", str(exc))
            raise optuna.TrialPruned(str(exc)) from None
        train_config = TrainConfig(
            dataset=config.dataset,
            model=config.model,
            features=config.features,
            lr=lr,
            batch_size=config.batch_size,
            epochs=config.epochs,
            extend_epochs=0,
            early_stopping=config.epochs,
            seed=config.seed + trial.number,
        )
        fitter = Fitter(model, train_config, device)

        def report(record: dict[str, Any]) -> None:
            trial.report(record["val_loss"], record["epoch"])
            if trial.should_prune():
                raise optuna.TrialPruned(f"pruned at epoch {record['epoch']}")

        state = fit(fitter, proxy_train, proxy_val, FitState(max_epochs=config.epochs), report)
        return state.best_loss

    return objective


def create_study(config: TuneConfig, storage: str, worker: int = 0) -> optuna.Study:
    """Open (or create) the study; each worker samples with its own seed so workers do not repeat points."""
    return optuna.create_study(
        study_name=config.study_name,
        storage=open_storage(storage),
        direction="minimize",
        sampler=optuna.samplers.TPESampler(seed=config.seed + 1000 * worker),
        pruner=optuna.pruners.HyperbandPruner(min_resource=3, max_resource=config.epochs),
        load_if_exists=True,
    )


def finished(study: optuna.Study) -> int:
    done = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
    return sum(t.state in done for t in study.get_trials(deepcopy=False))


def run_worker(config: TuneConfig, storage: str, workdir: str | Path | None, worker: int = 0) -> None:
    """Add trials to the study until it holds `config.trials` finished (complete or pruned) ones."""
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = create_study(config, storage, worker)
    objective = objective_factory(config, workdir)

    def enough(study: optuna.Study, _trial: optuna.trial.FrozenTrial) -> None:
        if finished(study) >= config.trials:
            study.stop()

    if finished(study) < config.trials:
        study.optimize(objective, n_trials=config.trials - finished(study), callbacks=[enough])


def tune(
    config: TuneConfig, workdir: str | Path | None = None, storage: str | None = None, jobs: int = 1
) -> TuneResult:
    """Run (or continue) a study with `jobs` worker processes and write its best parameters as JSON."""
    storage = storage or default_storage(config, workdir)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    create_study(config, storage)  # create once before the workers race to it
    if jobs <= 1:
        run_worker(config, storage, workdir)
    else:
        context = multiprocessing.get_context("spawn")
        workers = [context.Process(target=run_worker, args=(config, storage, workdir, i)) for i in range(jobs)]
        for worker in workers:
            worker.start()
        for worker in workers:
            worker.join()
        failed = [w.exitcode for w in workers if w.exitcode]
        if failed:
            raise ConfigError(f"{len(failed)} tuning worker(s) failed (exit codes {failed}); see their output")
    study = create_study(config, storage)
    states = [t.state for t in study.get_trials(deepcopy=False)]
    if optuna.trial.TrialState.COMPLETE not in states:
        raise ConfigError(f"study {config.study_name} has no completed trial (all {len(states)} pruned or failed)")
    best = study.best_trial
    params = dict(best.params)
    result = {
        "study": config.study_name,
        "storage": storage,
        "config": asdict(config),
        "best_value": best.value,
        "best_trial": best.number,
        "seq_len": best.user_attrs["seq_len"],
        "seq_seconds": best.user_attrs["seq_seconds"],
        "params": params,
        "completed": states.count(optuna.trial.TrialState.COMPLETE),
        "pruned": states.count(optuna.trial.TrialState.PRUNED),
    }
    path = tuning_dir(workdir, config.dataset) / f"{config.study_name}.best.json"
    write_json_atomic(path, result)
    return TuneResult(config.study_name, storage, params, best.value, result["completed"], result["pruned"], path)
