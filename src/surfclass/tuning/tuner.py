"""Optuna studies on the tuning proxy split (never the test data).

Stage `seq_len` tunes the window length of a model (default hyper-parameters, searched from half to
twice the dataset's default length, i.e. in seconds around the paper's lengths); stage `params` keeps
the window length fixed and tunes the model's search space plus the learning rate (log-uniform in
[1e-4, 1e-2]). Each trial trains on `proxy_train` and reports the validation loss on `proxy_val`
every epoch to a Hyperband pruner; the objective is the best validation loss of the trial.

Studies live in an Optuna storage: a SQLite file in the work directory by default, or any Optuna
storage URL (PostgreSQL/MySQL for many machines, `journal:FILE` for several local processes). A
study that was stopped continues: completed trials are kept and only the missing ones run.

In a database storage every running trial sends a heartbeat; a trial whose worker died (no heartbeat
for the grace period) is marked failed and queued again with its parameters, and the running trials of
live workers count towards the budget, so a study ends with exactly `trials` finished trials.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import socket
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager, nullcontext
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
import optuna
import torch

from surfclass.datasets.store import PreparedDataset
from surfclass.errors import ConfigError
from surfclass.io import write_json_atomic
from surfclass.locks import exclusive
from surfclass.models import canonical_name, create_model, default_params, sample_params, search_space
from surfclass.models.space import FloatParam, IntParam
from surfclass.paths import resolve_workdir
from surfclass.progress import STDERR
from surfclass.training.config import TrainConfig
from surfclass.training.data import scaled_data
from surfclass.training.fit import FitState, Fitter, fit, pick_device

STAGES = ("seq_len", "params")
#: how a study draws its first trials: `random` (TPE's seeded random start: with one tuning seed, every study
#: of a model is offered the same points) or `sobol` (a scrambled Sobol design seeded per study, then TPE)
DESIGNS = ("random", "sobol")
#: the trials a `sobol` study draws from its design before TPE takes over (TPE's own random start is as long)
DESIGN_TRIALS = 10
LR_RANGE = (1e-4, 1e-2)
RETRIES = 2  # how often a trial whose worker died is queued again
FINISHED = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)


#: a trial's epoch budget (Hyperband's max resource) unless told otherwise
TRIAL_EPOCHS = 20
#: the `TrainConfig` fields every trial takes at their defaults: `lr` and `params` are tuned per trial, and no study
#: varies the others (neither its name nor its identity records them)
DEFAULT_TRAINING = (
    "params",
    "lr",
    "weight_decay",
    "improving_window",
    "monitor",
    "label_smoothing",
    "augment_noise",
    "augment_scale",
    "ema_decay",
    "plateau_factor",
    "plateau_patience",
    "min_lr",
    "ensemble",
    "log",
)


@dataclass(frozen=True)
class TuneConfig:
    """One study: a (dataset, model, feature set, protocol, stage) cell with its budget.

    `train` is how each trial trains: on its split's proxy windows (`seq_len`, for stage params the fixed window
    length, None: the dataset's; `train_stride`, `resample_train`), `epochs` (the trial's budget, without extension
    or early stopping: Hyperband prunes), with seed `seed` + the trial's number (`seed` also seeds the samplers).
    A trial replaces its `seq_len`, `params` and `lr` by the sampled ones."""

    train: TrainConfig
    stage: str = "params"
    trials: int = 80
    #: the first trials' design, see `DESIGNS`
    design: str = "random"
    #: points (sampled parameter names → values) a new study tries first, e.g. the best of related studies
    warm_start: tuple[dict[str, Any], ...] = ()
    #: appended to the study name, so studies of several budgets can share one storage
    tag: str = ""
    #: database storages: seconds between two heartbeats of a running trial
    heartbeat_interval: int = 30
    #: database storages: seconds without a heartbeat after which a running trial counts as dead
    grace_period: int = 120

    def __post_init__(self) -> None:
        train = self.train
        if self.stage not in STAGES:
            raise ConfigError(f"unknown stage {self.stage!r}; expected one of {', '.join(STAGES)}")
        for name in ("trials", "heartbeat_interval"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.design not in DESIGNS:
            raise ConfigError(f"unknown design {self.design!r}; expected one of {', '.join(DESIGNS)}")
        if self.grace_period <= self.heartbeat_interval:
            raise ConfigError(
                f"grace_period ({self.grace_period} s) must be longer than heartbeat_interval "
                f"({self.heartbeat_interval} s), or live trials count as dead"
            )
        if train.extend_epochs or train.early_stopping < train.epochs:
            raise ConfigError(
                f"a trial trains its {train.epochs} epochs without extension or early stopping; got extend_epochs "
                f"{train.extend_epochs} and early_stopping {train.early_stopping} (give 0 and >= epochs)"
            )
        if len(self.warm_start) > self.trials:
            raise ConfigError(f"{len(self.warm_start)} warm-start points do not fit in a study of {self.trials} trials")
        for number, point in enumerate(self.warm_start, 1):
            try:
                check_point(point, train.model, self.stage)
            except ConfigError as exc:
                raise ConfigError(f"warm-start point {number}: {exc}") from None
        defaults = TrainConfig(train.dataset, train.model, train.features)
        changed = [name for name in DEFAULT_TRAINING if getattr(train, name) != getattr(defaults, name)]
        if changed:
            given = ", ".join(f"{name} {getattr(train, name)!r}" for name in changed)
            raise ConfigError(f"a study trains with the default {', '.join(changed)}, not {given}")

    @classmethod
    def from_options(cls, **options: Any) -> TuneConfig:
        """A study from a user's options, where None means "not given": the study's own fields, and the others
        those of `TrainConfig.from_options` for how each trial trains (`epochs` defaults to `TRIAL_EPOCHS`)."""
        own = {f.name for f in fields(cls)} - {"train"}
        given = {key: value for key, value in options.items() if value is not None}
        training = {"epochs": TRIAL_EPOCHS, **{key: value for key, value in given.items() if key not in own}}
        train = TrainConfig.from_options(**{"early_stopping": training["epochs"], **training})
        return cls(train, **{key: value for key, value in given.items() if key in own})

    @property
    def study_name(self) -> str:
        """Dataset, model, set, protocol and stage; a split other than the protocol's default adds its tag."""
        train = self.train
        name = f"{train.dataset}-{train.model}-{train.features}-{train.split.protocol}-{self.stage}"
        name += f"-{train.split.tag}" if train.split.tag else ""
        name += "-resampled" if train.resample_train else ""
        name += f"-clip{train.grad_clip:g}" if train.grad_clip is not None else ""
        name += f"-{self.design}" if self.design != "random" else ""
        name += f"-warm{len(self.warm_start)}" if self.warm_start else ""
        return f"{name}-{self.tag}" if self.tag else name

    def identity(self) -> dict[str, Any]:
        """What a study's trials are trained and scored on: a study continued under another identity would
        mix two searches. `trials` may grow (more trials continue the search) and `seed` may differ (each
        machine of a shared study samples with its own). `grad_clip` enters only when set, so studies from
        before that option keep their identity."""
        train = self.train.to_dict()
        data = ("split", "seq_len", "epochs", "batch_size", "train_stride", "resample_train")
        identity = {
            **{name: train[name] for name in ("dataset", "model", "features")},
            "stage": self.stage,
            **{name: train[name] for name in data},
        }
        if self.design != "random":
            identity["design"] = self.design
        if self.warm_start:
            identity["warm_start"] = list(self.warm_start)
        return identity if self.train.grad_clip is None else {**identity, "grad_clip": self.train.grad_clip}

    def to_dict(self) -> dict[str, Any]:
        return {**asdict(self), "train": self.train.to_dict()}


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
    folder = tuning_dir(workdir, config.train.dataset)
    folder.mkdir(parents=True, exist_ok=True)
    return f"sqlite:///{(folder / 'studies.db').resolve()}"


@contextmanager
def _heartbeat_api() -> Iterator[None]:
    """Optuna's heartbeat API is marked experimental; its warnings are noise here."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        yield


def watches_workers(url: str) -> bool:
    """Whether running trials in this storage send heartbeats (databases do; a journal file does not)."""
    return not url.startswith("journal:")


def open_storage(url: str, heartbeat_interval: int, grace_period: int) -> optuna.storages.BaseStorage:
    """An Optuna storage: `journal:FILE` gives a journal file (safe for several local processes); any other
    URL a database whose running trials send heartbeats, so that a trial of a dead worker fails after
    `grace_period` seconds and is queued again. Processes opening one SQLite file take turns, so that two
    of them never create its tables at once."""
    if not watches_workers(url):
        path = url.removeprefix("journal:")
        return optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(path))
    sqlite_file = url.startswith("sqlite:///") and not url.endswith(":memory:")
    creation = exclusive(Path(f"{url.removeprefix('sqlite:///')}.lock")) if sqlite_file else nullcontext()
    with creation, _heartbeat_api():
        return optuna.storages.RDBStorage(
            url,
            heartbeat_interval=heartbeat_interval,
            grace_period=grace_period,
            heartbeat_stale_trial_callback=optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=RETRIES),
        )


def seq_len_range(prepared: PreparedDataset, view: str, model: str) -> tuple[int, int]:
    """Window lengths searched in stage `seq_len`: half to twice the dataset's default (at least 2 rows)."""
    default = prepared.definition.default_seq_len(view, model)
    return max(2, round(default / 2)), max(3, 2 * default)


def check_point(point: Any, model: str, stage: str) -> None:
    """A point a study of `model` at `stage` can try: a mapping of sampled names to values inside their ranges
    (the model's search space and lr at stage params, seq_len at stage seq_len)."""
    if not isinstance(point, dict) or not point:
        raise ConfigError(f"expected a mapping of parameter names to values, got {point!r}")
    space = {"seq_len": IntParam(2, 1_000_000)} if stage == "seq_len" else dict(search_space(canonical_name(model)))
    if stage != "seq_len":
        space["lr"] = FloatParam(*LR_RANGE, log=True)
    unknown = [name for name in point if name not in space]
    if unknown:
        raise ConfigError(f"{', '.join(map(repr, unknown))} not in the {stage} space of {model} ({', '.join(space)})")
    for name, value in point.items():
        if not space[name].contains(value):
            raise ConfigError(f"{name} {value!r} is outside the search space ({space[name]})")


class SurplusTrial(Exception):
    """A trial the study does not need: enough trials before it finished or are running."""


def counted_states(storage: str) -> tuple[optuna.trial.TrialState, ...]:
    """Trial states that count towards the budget: running ones only where heartbeats tell live from dead."""
    return (*FINISHED, optuna.trial.TrialState.RUNNING) if watches_workers(storage) else FINISHED


def objective_factory(config: TuneConfig, workdir: str | Path | None, storage: str):
    """The objective of a study: the best proxy-validation loss of one trial's short training."""
    train = config.train
    prepared = PreparedDataset.open(train.dataset, workdir)
    view_name = prepared.definition.feature_set(train.features).view
    fixed_seq_len = train.seq_len or prepared.definition.default_seq_len(view_name, train.model)
    low, high = seq_len_range(prepared, view_name, train.model)
    rate = prepared.manifest["views"][view_name]["rate"]
    device = pick_device(train.device)
    scaled = scaled_data(prepared, train.features, train.split, fit_role="proxy_train")  # once per study
    counted = counted_states(storage)
    worker = f"{socket.gethostname()}:{os.getpid()}"

    def objective(trial: optuna.Trial) -> float:
        earlier = trial.study.get_trials(deepcopy=False, states=counted)
        if sum(t.number < trial.number for t in earlier) >= config.trials:  # another worker took the last one
            trial.set_user_attr("surplus", True)
            raise SurplusTrial(f"the study holds {config.trials} trials before trial {trial.number}")
        trial.set_user_attr("worker", worker)
        if train.threads:
            torch.set_num_threads(train.threads)
        if config.stage == "seq_len":
            tuned = {"seq_len": trial.suggest_int("seq_len", low, high), "params": default_params(train.model)}
        else:
            params = {**default_params(train.model), **sample_params(search_space(train.model), trial)}
            tuned = {"seq_len": fixed_seq_len, "params": params, "lr": trial.suggest_float("lr", *LR_RANGE, log=True)}
        trial_config = replace(train, **tuned, seed=train.seed + trial.number)
        seq_len = trial_config.seq_len
        trial.set_user_attr("seq_len", seq_len)
        trial.set_user_attr("seq_seconds", seq_len / rate)
        proxy_train = scaled.windows("proxy_train", seq_len, train.train_stride, train.resample_train)
        proxy_val = scaled.windows("proxy_val", seq_len, train.train_stride)
        torch.manual_seed(trial_config.seed)
        try:
            model = create_model(
                train.model, len(scaled.features.columns), len(prepared.classes), seq_len, **trial_config.params
            )
        except ConfigError as exc:  # e.g. a CNN too deep for the window: not a valid point of the space
            trial.set_user_attr("invalid", str(exc))
            raise optuna.TrialPruned(str(exc)) from None
        fitter = Fitter(model, trial_config, device)

        def report(record: dict[str, Any]) -> None:
            trial.report(record["val_loss"], record["epoch"])
            if trial.should_prune():
                raise optuna.TrialPruned(f"pruned at epoch {record['epoch']}")

        state = fit(fitter, proxy_train, proxy_val, FitState(max_epochs=train.epochs), report)
        return state.best_loss

    return objective


def finished_trial_seconds(study: optuna.Study) -> float:
    """Compute time of the study's complete and pruned trials, summed over workers (it survives a resume).

    Failed trials are left out: a dead worker's trial fails when its death is noticed, often in a later
    session, so its span measures the downtime, not compute."""
    trials = study.get_trials(deepcopy=False, states=FINISHED)
    return sum((t.datetime_complete - t.datetime_start).total_seconds() for t in trials)


#: the study attribute holding the `TuneConfig.identity` it was created with
IDENTITY_ATTR = "surfclass_identity"


def sampler_seed(seed: int, worker: int, held: int) -> int:
    """The TPE seed of a worker: `seed + 1000 * worker` on a new study; on a study that already holds `held`
    trials, one drawn from all three, so a continued search does not draw its first points again."""
    if held == 0:
        return seed + 1000 * worker
    return int(np.random.SeedSequence([seed, worker, held]).generate_state(1)[0])


class SobolThenTPE(optuna.samplers.BaseSampler):
    """The first `design_trials` trials from a scrambled Sobol sequence (space-filling: no two early trials
    alike), then TPE. Optuna's QMCSampler draws the very first trial at random to learn the search space."""

    def __init__(self, seed: int, design_trials: int = DESIGN_TRIALS) -> None:
        self.design_trials = design_trials
        with warnings.catch_warnings():  # Optuna marks QMCSampler experimental; its interface is pinned by tests
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            self.design = optuna.samplers.QMCSampler(
                qmc_type="sobol",
                scramble=True,
                seed=seed,
                warn_independent_sampling=False,
                warn_asynchronous_seeding=False,
            )
        self.tpe = optuna.samplers.TPESampler(seed=seed, n_startup_trials=design_trials)

    def _sampler(self, trial: optuna.trial.FrozenTrial) -> optuna.samplers.BaseSampler:
        return self.design if trial.number < self.design_trials else self.tpe

    def infer_relative_search_space(self, study: optuna.Study, trial: optuna.trial.FrozenTrial) -> dict[str, Any]:
        return self._sampler(trial).infer_relative_search_space(study, trial)

    def sample_relative(
        self, study: optuna.Study, trial: optuna.trial.FrozenTrial, search_space: dict[str, Any]
    ) -> dict[str, Any]:
        return self._sampler(trial).sample_relative(study, trial, search_space)

    def sample_independent(
        self, study: optuna.Study, trial: optuna.trial.FrozenTrial, name: str, distribution: Any
    ) -> Any:
        return self._sampler(trial).sample_independent(study, trial, name, distribution)

    def before_trial(self, study: optuna.Study, trial: optuna.trial.FrozenTrial) -> None:
        self._sampler(trial).before_trial(study, trial)

    def after_trial(self, study: optuna.Study, trial: optuna.trial.FrozenTrial, state: Any, values: Any) -> None:
        self._sampler(trial).after_trial(study, trial, state, values)

    def reseed_rng(self) -> None:
        self.design.reseed_rng()
        self.tpe.reseed_rng()


def study_sampler(config: TuneConfig, worker: int, held: int) -> optuna.samplers.BaseSampler:
    """The sampler of one worker on a study: seeded TPE (`random` design), or a Sobol design then TPE seeded
    from the study's own name as well, so that studies of one model start from different points."""
    if config.design == "random":
        return optuna.samplers.TPESampler(seed=sampler_seed(config.train.seed, worker, held))
    name = int.from_bytes(hashlib.sha256(config.study_name.encode()).digest()[:8], "little")
    return SobolThenTPE(
        sampler_seed(int(np.random.SeedSequence([config.train.seed, name]).generate_state(1)[0]), worker, held)
    )


def create_study(config: TuneConfig, storage: str, worker: int = 0, held: int | None = None) -> optuna.Study:
    """Open (or create) the study; each worker samples with its own seed so workers do not repeat points,
    and a continued study (`held` trials, counted here when not given) with a seed of its own.

    A new study records the config's identity; an existing one must have been created with the same
    (a ConfigError names what differs). A study from before identities were recorded takes this one."""
    study = optuna.create_study(
        study_name=config.study_name,
        storage=open_storage(storage, config.heartbeat_interval, config.grace_period),
        direction="minimize",
        pruner=optuna.pruners.HyperbandPruner(min_resource=3, max_resource=config.train.epochs),
        load_if_exists=True,
    )
    held = len(study.get_trials(deepcopy=False)) if held is None else held
    study.sampler = study_sampler(config, worker, held)
    identity = json.loads(json.dumps(config.identity()))  # as stored: tuples become lists
    recorded = study.user_attrs.get(IDENTITY_ATTR)
    if recorded is None:
        study.set_user_attr(IDENTITY_ATTR, identity)
    elif recorded != identity:
        differ = ", ".join(
            f"{key} {recorded.get(key)!r} (asked: {identity.get(key)!r})"
            for key in sorted(set(recorded) | set(identity))
            if recorded.get(key) != identity.get(key)
        )
        raise ConfigError(
            f"study {config.study_name} in {storage} was created with {differ}; give another --storage, "
            f"or delete the study to start it again"
        )
    return study


def trial_reporter(config: TuneConfig, worker: int) -> Callable[[optuna.Study, optuna.trial.FrozenTrial], None]:
    """An Optuna callback printing one line on stderr per finished trial: its state, the study's count and best."""

    def report(study: optuna.Study, trial: optuna.trial.FrozenTrial) -> None:
        finished = [t for t in study.get_trials(deepcopy=False) if t.state.is_finished()]
        state = trial.state.name.lower()
        if trial.state == optuna.trial.TrialState.PRUNED:
            state += f" at epoch {trial.last_step}"
        elif trial.value is not None:
            state += f", proxy_val loss {trial.value:.4f}"
        complete = [t for t in finished if t.state == optuna.trial.TrialState.COMPLETE]
        best = f"; best {min(t.value for t in complete):.4f}" if complete else ""
        who = f"worker {worker}: " if worker else ""
        line = f"{who}trial {trial.number} {state} ({len(finished)}/{config.trials} finished{best})"
        STDERR.print(line, markup=False, highlight=False, soft_wrap=True)

    return report


def run_worker(
    config: TuneConfig,
    storage: str,
    workdir: str | Path | None,
    worker: int = 0,
    held: int | None = None,
    progress: bool = False,
) -> None:
    """Add trials to the study until it holds `config.trials` finished (complete or pruned) ones, counting
    the running trials of live workers; trials of dead workers fail and are queued again first. `held`:
    the trials the study held when this search started (see `create_study`); `progress`: a line per trial."""
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = create_study(config, storage, worker, held)
    objective = None  # scales the data: built only once a trial is to run
    counted = counted_states(storage)
    while True:
        with _heartbeat_api():
            optuna.storages.fail_stale_trials(study)
        if len(study.get_trials(deepcopy=False, states=counted)) >= config.trials:
            return
        objective = objective or objective_factory(config, workdir, storage)
        callbacks = [trial_reporter(config, worker)] if progress else None
        study.optimize(objective, n_trials=1, catch=(SurplusTrial,), callbacks=callbacks)


def heartbeat_age(url: str, config: TuneConfig, number: int) -> float | None:
    """Seconds since trial `number` of the study last sent a heartbeat, on the database's clock (None: it sent none)."""
    import sqlalchemy

    rdb = open_storage(url, config.heartbeat_interval, config.grace_period)
    assert isinstance(rdb, optuna.storages.RDBStorage)
    trial_id = rdb.get_trial_id_from_study_id_trial_number(rdb.get_study_id_from_name(config.study_name), number)
    beats = sqlalchemy.table(
        "trial_heartbeats", sqlalchemy.column("trial_id"), sqlalchemy.column("heartbeat", sqlalchemy.DateTime)
    )
    try:
        with rdb.engine.connect() as connection:
            now = connection.execute(sqlalchemy.select(sqlalchemy.func.now())).scalar_one()
            beat = connection.execute(
                sqlalchemy.select(beats.c.heartbeat).where(beats.c.trial_id == trial_id)
            ).scalar_one_or_none()
    finally:
        rdb.engine.dispose()
    if beat is None:
        return None
    return max(0.0, (now.replace(tzinfo=None) - beat.replace(tzinfo=None)).total_seconds())


def check_complete(study: optuna.Study, config: TuneConfig, storage: str) -> None:
    """Refuse to report a study that is not done: a trial still running in another process (or a worker that
    died less than the grace period ago), or fewer finished trials than asked."""
    running = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,))
    if running and watches_workers(storage):  # a journal file cannot tell live trials from dead ones
        number = running[0].number
        age = heartbeat_age(storage, config, number)
        if age is None:  # started outside `optimize` (e.g. `study.ask()` by hand): Optuna never times it out
            raise ConfigError(
                f"trial {number} of study {config.study_name} is running without heartbeats, so it never times out; "
                f"finish it, or mark it failed (optuna: study.tell({number}, state=TrialState.FAIL))"
            )
        raise ConfigError(
            f"trial {number} of study {config.study_name} is still running in another process (last heartbeat "
            f"{age:.0f}s ago); wait for it, or rerun after the grace period of {config.grace_period}s"
        )
    finished = len(study.get_trials(deepcopy=False, states=FINISHED))
    if finished < config.trials:
        raise ConfigError(
            f"study {config.study_name} holds {finished} finished trials of the {config.trials} asked; run tune again"
        )


def tune(
    config: TuneConfig,
    workdir: str | Path | None = None,
    storage: str | None = None,
    jobs: int = 1,
    progress: bool = False,
    wait: bool = False,
) -> TuneResult:
    """Run (or continue) a study with `jobs` worker processes and write its best parameters as JSON;
    `progress` prints a line per finished trial on stderr.

    One `tune` process at a time works on a study of a work directory (it holds the study's lock,
    `surfclass.locks`; its worker processes do not): another is refused at once, or with `wait` waits until the
    first lets go and then continues the study (finding it complete when the first finished it). A study with
    trials still running elsewhere is refused (`check_complete`) rather than reported short.
    """
    storage = storage or default_storage(config, workdir)
    lock = tuning_dir(workdir, config.train.dataset) / f".{config.study_name}.lock"
    busy = None if wait else f"study {config.study_name} is being tuned"
    with exclusive(lock, busy, "wait for it or use another work directory"):
        return tune_locked(config, workdir, storage, jobs, progress)


def tune_locked(
    config: TuneConfig, workdir: str | Path | None, storage: str, jobs: int, progress: bool = False
) -> TuneResult:
    """`tune` once this process holds the study's lock."""
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = create_study(config, storage)  # created once, before the workers race to it
    held = len(study.get_trials(deepcopy=False))
    if not held:
        for point in config.warm_start:
            study.enqueue_trial(point)
    if jobs <= 1:
        run_worker(config, storage, workdir, held=held, progress=progress)
    else:
        context = multiprocessing.get_context("spawn")
        workers = [
            context.Process(target=run_worker, args=(config, storage, workdir, i, held, progress)) for i in range(jobs)
        ]
        for worker in workers:
            worker.start()
        for worker in workers:
            worker.join()
        failed = [w.exitcode for w in workers if w.exitcode]
        if failed:
            raise ConfigError(f"{len(failed)} tuning worker(s) failed (exit codes {failed}); see their output")
    study = create_study(config, storage)
    check_complete(study, config, storage)
    states = [t.state for t in study.get_trials(deepcopy=False)]
    if optuna.trial.TrialState.COMPLETE not in states:
        raise ConfigError(f"study {config.study_name} has no completed trial (all {len(states)} pruned or failed)")
    best = study.best_trial
    params = dict(best.params)
    result = {
        "study": config.study_name,
        "storage": storage,
        "config": config.to_dict(),
        "best_value": best.value,
        "best_trial": best.number,
        "seq_len": best.user_attrs["seq_len"],
        "seq_seconds": best.user_attrs["seq_seconds"],
        "params": params,
        "completed": states.count(optuna.trial.TrialState.COMPLETE),
        "pruned": states.count(optuna.trial.TrialState.PRUNED),
    }
    path = tuning_dir(workdir, config.train.dataset) / f"{config.study_name}.best.json"
    write_json_atomic(path, result)
    return TuneResult(config.study_name, storage, params, best.value, result["completed"], result["pruned"], path)
