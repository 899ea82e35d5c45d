"""Command line interface: a thin layer over the library API."""

from __future__ import annotations

import json
import os
import sys
import tempfile
import traceback
from collections.abc import Callable
from dataclasses import replace
from functools import wraps
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer
from rich.console import Console
from rich.table import Table

from surfclass import __version__
from surfclass.datasets import list_datasets
from surfclass.datasets.store import PreparedDataset, dataset_info, prepare
from surfclass.errors import ConfigError, SurfclassError
from surfclass.io import read_mapping
from surfclass.models import BASELINES, MAX_PROBABILITY
from surfclass.paths import resolve_workdir
from surfclass.progress import STDERR
from surfclass.splits import PROTOCOLS, ROLES, SplitConfig, get_split, split_path

app = typer.Typer(add_completion=False, no_args_is_help=True, help="Surface classification from energy signals.")
bench_app = typer.Typer(no_args_is_help=True, help="Benchmarks that print figures.")
app.add_typer(bench_app, name="bench")
console = Console()
F = TypeVar("F", bound=Callable[..., Any])


def choices(*names: str) -> str:
    """The metavar that lists an option's accepted values in `--help`."""
    return "{" + "|".join(names) + "}"


#: the deep models by the names users give them (`gru` is registered as `rnn`)
DEEP_NAMES = ("gru", "cnn", "transformer", "mamba")
DEEP_CHOICES = choices(*DEEP_NAMES)
#: values of library constants that live beside PyTorch (`training.config.MONITORS`, `tuning.tuner.STAGES`
#: and `DESIGNS`), repeated here so that `--help` imports no PyTorch; a test keeps them equal
MONITOR_CHOICES = choices("val_loss", "val_accuracy")
STAGE_CHOICES = choices("seq_len", "params")
DESIGN_CHOICES = choices("random", "sobol")
#: the named budgets of `reproduce.budgets.BUDGETS`, or a file
BUDGET_CHOICES = choices("paper", "fast", "smoke", "recipe", "FILE")
JsonOption = Annotated[bool, typer.Option("--json", help="Machine-readable output on stdout.")]
PreparedArgument = Annotated[str, typer.Argument(help="A prepared dataset.")]
ModelOption = Annotated[str, typer.Option(metavar=DEEP_CHOICES, help="The model (gru is also called rnn).")]
TrainModelOption = Annotated[
    str,
    typer.Option(
        metavar=choices(*DEEP_NAMES, *BASELINES),
        help="A deep model (gru is also called rnn) or a classical baseline.",
    ),
]
FeaturesOption = Annotated[str, typer.Option(help="Feature set (see `surfclass info`).")]
ProtocolOption = Annotated[str, typer.Option(metavar=choices(*PROTOCOLS), help="Split protocol.")]
ChunkSecondsOption = Annotated[float, typer.Option(help="Chunk duration of the paper protocol (s).")]
SplitSeedOption = Annotated[int, typer.Option(help="Seed of the split.")]
FoldsOption = Annotated[int, typer.Option(help="kfold and runs-kfold protocols: the number of test folds.")]
FoldOption = Annotated[int, typer.Option(help="kfold and runs-kfold protocols: the test fold (0 … folds-1).")]
CalibrationFractionOption = Annotated[
    float,
    typer.Option(
        help="Set this share of the non-test chunks (or runs) aside to fit the temperature and rejection "
        "threshold: no model trains or early-stops on them (0: validation calibrates)."
    ),
]
GapSecondsOption = Annotated[
    float, typer.Option(help="Guard gap: drop the first seconds of a chunk that follows one of another subset.")
]
GradClipOption = Annotated[
    float | None, typer.Option(help="Rescale each step's gradients to at most this L2 norm (default: no clipping).")
]
WorkdirOption = Annotated[
    Path | None, typer.Option(help="Work directory (default: $SURFCLASS_WORKDIR or ./surfclass-work).")
]


#: `--verbose` of the current invocation (set by `global_options`)
verbose = False
#: the environment variable that, set to anything but 0, prints tracebacks as `--verbose` does
DEBUG_ENV = "SURFCLASS_DEBUG"
TRACEBACK_HINT = f"run with --verbose or {DEBUG_ENV}=1 for the traceback"
#: what typer itself reports (usage errors, --help, explicit exits): never turned into an error line here
TYPER_EXITS = (typer.Exit, typer.Abort, typer.TyperException)


def print_version(value: bool) -> None:
    if value:
        print(f"surfclass {__version__}")
        raise typer.Exit()


@app.callback()
def global_options(
    verbose_option: Annotated[
        bool, typer.Option("--verbose", help=f"On an error, print its traceback too (as {DEBUG_ENV}=1 does).")
    ] = False,
    quiet: Annotated[
        bool, typer.Option("--quiet", help="No progress bars or notices on stderr (results and errors still).")
    ] = False,
    version: Annotated[
        bool,
        typer.Option("--version", is_eager=True, callback=print_version, help="Print the version and exit."),
    ] = False,
) -> None:
    """Surface classification from energy signals."""
    global verbose
    verbose = verbose_option
    STDERR.quiet = quiet


def debugging() -> bool:
    return verbose or os.environ.get(DEBUG_ENV, "") not in ("", "0")


#: the modules of the `train` extra: a command that imports one of them needs it installed
TRAINING_MODULES = {"torch", "safetensors", "scipy", "sklearn", "matplotlib", "optuna"}


def report_error(exc: BaseException, as_json: bool = False) -> int:
    """Print an error on stderr as one line (with its traceback under --verbose or SURFCLASS_DEBUG=1); its exit code.

    A SurfclassError (bad input or arguments, named in its message) exits 2, an interrupt 130, any other
    exception (a bug, or a library's error) 1, with the hint to rerun for the traceback. Under `--json` the
    error is also printed on stdout as `{"error": …, "exit_code": …}`.
    """
    if debugging():
        traceback.print_exception(exc, file=sys.stderr)
    if isinstance(exc, KeyboardInterrupt):
        message, code = "interrupted", 130
    elif isinstance(exc, SurfclassError):
        message, code = str(exc), 2
    elif isinstance(exc, ModuleNotFoundError) and (exc.name or "").split(".")[0] in TRAINING_MODULES:
        message, code = (
            (
                f"this needs the training toolkit, which is not installed (no module {exc.name!r}): "
                "pip install torch==2.13.0 'surfclass[train]' (an exported model.onnx runs without it)"
            ),
            2,
        )
    else:
        message, code = f"{type(exc).__name__}" + (f": {exc}" if str(exc) else ""), 1
    print(message if code == 130 else f"error: {message}", file=sys.stderr)
    if code == 1 and not debugging():
        print(TRACEBACK_HINT, file=sys.stderr)
    if as_json:
        print(json.dumps({"error": message, "exit_code": code}))
    return code


def reports_errors(command: F) -> F:
    """Turn any error of a command into one clear line on stderr and an exit code (`report_error`)."""

    @wraps(command)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return command(*args, **kwargs)
        except TYPER_EXITS:
            raise
        except (Exception, KeyboardInterrupt) as exc:
            raise typer.Exit(report_error(exc, as_json=bool(kwargs.get("as_json")))) from None

    return wrapper  # type: ignore[return-value]


def print_json(obj: Any) -> None:
    print(json.dumps(obj, indent=2))


@app.command("datasets")
@reports_errors
def datasets_command(as_json: JsonOption = False) -> None:
    """List the registered datasets with their classes, views and feature sets."""
    definitions = list_datasets()
    if as_json:
        print_json([d.to_dict() for d in definitions])
        return
    table = Table("dataset", "classes", "views", "feature sets", "source folder", title="registered datasets")
    for d in definitions:
        views = ", ".join(f"{v.name} ({v.rate:g} Hz)" for v in d.views.values())
        table.add_row(d.name, str(len(d.classes)), views, ", ".join(d.feature_sets), d.folder)
    console.print(table)


@app.command("prepare")
@reports_errors
def prepare_command(
    dataset: Annotated[
        str | None, typer.Argument(help="Registered dataset name (see `surfclass datasets`); omit with --spec.")
    ] = None,
    spec: Annotated[Path | None, typer.Option(help="YAML spec of your own robot's logs (instead of DATASET).")] = None,
    source: Annotated[Path | None, typer.Option(help="Source folder (default: $SURFCLASS_DATA/<folder>).")] = None,
    workdir: WorkdirOption = None,
    imu_alignment: Annotated[
        str | None,
        typer.Option(metavar=choices("hold", "spline"), help="BorealTC: how motor data is put on the IMU clock."),
    ] = None,
    force: Annotated[bool, typer.Option(help="Rebuild even when inputs are unchanged.")] = False,
    as_json: JsonOption = False,
) -> None:
    """Validate a dataset's files and write its views (Parquet) and manifest to the work directory."""
    options = {"imu_alignment": imu_alignment} if imu_alignment else None
    result = prepare(
        dataset, source=source, workdir=workdir, options=options, progress=not as_json, force=force, spec=spec
    )
    dataset = result.manifest["dataset"]
    summary = {
        "dataset": dataset,
        "status": result.status,
        "path": str(result.path),
        "runs": len(result.manifest["runs"]),
        "views": {v: {"runs": r["runs"], "rows": r["rows"]} for v, r in result.manifest["views"].items()},
        "missing_files": result.manifest["missing_files"],
    }
    if as_json:
        print_json(summary)
        return
    console.print(f"{dataset}: {result.status} in {result.path}")
    for view, record in summary["views"].items():
        console.print(f"  view {view}: {record['runs']} runs, {record['rows']} rows")
    for missing in summary["missing_files"]:
        console.print(f"  missing: {missing['file']} (run {missing['run']} left out of view(s) {missing['views']})")


@app.command("info")
@reports_errors
def info_command(
    dataset: PreparedArgument,
    workdir: WorkdirOption = None,
    as_json: JsonOption = False,
) -> None:
    """Classes, runs, rows and minutes per class and view, and feature sets of a prepared dataset."""
    info = dataset_info(PreparedDataset.open(dataset, workdir))
    if as_json:
        print_json(info)
        return
    console.print(f"[bold]{info['dataset']}[/bold] — {info['title']}")
    console.print(f"{len(info['classes'])} classes, {info['runs']} runs; prepared {info['prepared']['created']}")
    for view, record in info["views"].items():
        table = Table("class", "runs", "rows", "minutes", title=f"view {view} ({record['rate']:g} Hz)")
        for name, entry in record["classes"].items():
            table.add_row(name, str(entry["runs"]), str(entry["rows"]), f"{entry['minutes']:.1f}")
        table.add_row(
            "[bold]total",
            str(record["runs"]),
            str(record["rows"]),
            f"{sum(e['minutes'] for e in record['classes'].values()):.1f}",
        )
        console.print(table)
    table = Table("feature set", "view", "columns", title="feature sets")
    for name, spec in info["feature_sets"].items():
        table.add_row(name, spec["view"], " ".join(spec["columns"]))
    console.print(table)
    for missing in info["missing_files"]:
        console.print(f"missing: {missing['file']} (left out of view(s) {', '.join(missing['views'])})")


@app.command("split")
@reports_errors
def split_command(
    dataset: PreparedArgument,
    view: Annotated[str | None, typer.Option(help="View to split (default: the view of --features).")] = None,
    features: Annotated[str | None, typer.Option(help="Feature set whose view is split.")] = None,
    protocol: ProtocolOption = "paper",
    chunk_seconds: ChunkSecondsOption = 10.0,
    test_fraction: float = 0.2,
    val_fraction: Annotated[float, typer.Option(help="Validation share of the non-test part.")] = 0.2,
    proxy_fraction: Annotated[float, typer.Option(help="Tuning proxy share of the non-test part (paper).")] = 0.4,
    gap_seconds: GapSecondsOption = 0.0,
    calibration_fraction: CalibrationFractionOption = 0.0,
    seed: int = 69,
    folds: FoldsOption = 5,
    fold: FoldOption = 0,
    seq_len: Annotated[
        int | None, typer.Option(help="Also count the windows of this length and the chunks too short for one.")
    ] = None,
    workdir: WorkdirOption = None,
    as_json: JsonOption = False,
) -> None:
    """Make (or load) a split and save it with the prepared data; print chunks and rows per subset."""
    prepared = PreparedDataset.open(dataset, workdir)
    if view is None:
        view = prepared.feature_view(features)[0].name if features else next(iter(prepared.manifest["views"]))
    config = SplitConfig(
        protocol=protocol,
        chunk_seconds=chunk_seconds,
        test_fraction=test_fraction,
        val_fraction=val_fraction,
        proxy_fraction=proxy_fraction,
        gap_seconds=gap_seconds,
        calibration_fraction=calibration_fraction,
        seed=seed,
        folds=folds,
        fold=fold,
    )
    split = get_split(prepared, view, config)
    summary = split.summary(prepared.classes, seq_len)
    if as_json:
        print_json(
            {
                "path": str(split_path(prepared, split)),
                "key": split.key,
                "view": view,
                "config": split.to_dict()["config"],
                "subsets": summary,
            }
        )
        return
    console.print(f"split {split.key} of {dataset}/{view} saved in {split_path(prepared, split)}")
    what = "chunks (rows)" if seq_len is None else f"chunks (rows) / windows of {seq_len} rows, chunks too short"
    table = Table("subset", *prepared.classes, title=f"{protocol} protocol: {what} per class")
    for role, per_class in summary.items():
        cells = [f"{e['chunks']} ({e['rows']})" for e in per_class.values()]
        if seq_len is not None:
            cells = [f"{c} / {e['windows']}, {e['short']}" for c, e in zip(cells, per_class.values(), strict=True)]
        table.add_row(role, *cells)
    console.print(table)
    short = sum(e.get("short", 0) for per_class in summary.values() for e in per_class.values())
    if short:
        console.print(
            f"{short} chunk(s) hold no window of {seq_len} rows: they are split but never trained or tested on"
        )


def read_params(path: Path | None, window: bool = True) -> dict[str, Any]:
    """Hyper-parameters from JSON/YAML: a plain mapping, or a tuning result (`<study>.best.json`: its sampled
    `params`, plus with `window` the `seq_len` it was tuned with).

    Besides model parameters it may hold lr, weight_decay, batch_size and seq_len.
    """
    if path is None:
        return {}
    raw = read_mapping(path, "parameters", "expected a mapping of parameter names to values")
    if not isinstance(raw.get("params"), dict):
        return raw
    return {**raw["params"], **({"seq_len": raw["seq_len"]} if window and "seq_len" in raw else {})}


def read_point(path: Path, model: str, stage: str) -> dict[str, Any]:
    """A warm-start point of a study from a parameter file (see `read_params`), checked for the study."""
    from surfclass.tuning.tuner import check_point

    point = read_params(path, window=False)
    try:
        check_point(point, model, stage)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    return point


@app.command("train")
@reports_errors
def train_command(
    dataset: PreparedArgument,
    model: TrainModelOption,
    features: FeaturesOption,
    protocol: ProtocolOption = "paper",
    chunk_seconds: ChunkSecondsOption = 10.0,
    split_seed: SplitSeedOption = 69,
    gap_seconds: GapSecondsOption = 0.0,
    calibration_fraction: CalibrationFractionOption = 0.0,
    seq_len: Annotated[int | None, typer.Option(help="Window length in rows (default: the dataset's).")] = None,
    params: Annotated[Path | None, typer.Option(help="JSON/YAML file of hyper-parameters.")] = None,
    epochs: Annotated[int | None, typer.Option(help="First round of epochs \\[default: 150].")] = None,
    extend_epochs: Annotated[
        int | None,
        typer.Option(
            help="Extra epochs when still improving at the end \\[default: 150 with the default --epochs, else 0]."
        ),
    ] = None,
    early_stopping: Annotated[int, typer.Option(help="Stop after this many epochs without a better monitor.")] = 20,
    batch_size: int | None = None,
    lr: float | None = None,
    train_stride: Annotated[int, typer.Option(help="Use every n-th train/validation window.")] = 1,
    resample_train: Annotated[
        bool, typer.Option(help="Draw the strided training windows from a fresh random phase each epoch.")
    ] = False,
    monitor: Annotated[
        str, typer.Option(metavar=MONITOR_CHOICES, help="Validation metric that keeps the weights and stops early.")
    ] = "val_loss",
    grad_clip: GradClipOption = None,
    label_smoothing: Annotated[
        float, typer.Option(help="Label smoothing of the training loss (validation and test are not smoothed).")
    ] = 0.0,
    augment_noise: Annotated[
        float, typer.Option(help="Std of Gaussian noise added to the standardised training windows (0: off).")
    ] = 0.0,
    augment_scale: Annotated[
        float, typer.Option(help="Std of a random gain around 1 for each channel of a training window (0: off).")
    ] = 0.0,
    ema_decay: Annotated[
        float, typer.Option(help="> 0: validate and keep a moving average of the weights with this decay per step.")
    ] = 0.0,
    seed: Annotated[int, typer.Option(help="Seed of initialisation and shuffling.")] = 0,
    ensemble: Annotated[
        int, typer.Option(help="K > 1: a cross-fitted ensemble of K members, each validated on its own fold.")
    ] = 1,
    rejection: Annotated[
        str,
        typer.Option(
            metavar=choices("max_probability", "mahalanobis"),
            help="The score below whose threshold a window is `unknown`: the top calibrated probability, or (deep "
            "models) minus the Mahalanobis distance of the penultimate layer to the nearest class mean.",
        ),
    ] = "max_probability",
    folds: FoldsOption = 5,
    threads: Annotated[int | None, typer.Option(help="PyTorch CPU threads.")] = None,
    device: Annotated[str, typer.Option(metavar=choices("auto", "cpu", "cuda"), help="Where to compute.")] = "auto",
    log: Annotated[
        str | None,
        typer.Option(metavar=choices("tensorboard"), help="Also log each epoch for TensorBoard (<run>/tensorboard/)."),
    ] = None,
    resume: Annotated[bool, typer.Option(help="Continue an unfinished run from its last epoch.")] = False,
    force: Annotated[bool, typer.Option(help="Train again even when the run exists.")] = False,
    workdir: WorkdirOption = None,
    as_json: JsonOption = False,
) -> None:
    """Train one model on one feature set; print the run directory (a bundle) and its metrics."""
    from surfclass.training import TrainConfig, train

    config = TrainConfig.from_options(
        read_params(params),
        dataset=dataset,
        model=model,
        features=features,
        split=SplitConfig(
            protocol=protocol,
            chunk_seconds=chunk_seconds,
            seed=split_seed,
            folds=folds,
            gap_seconds=gap_seconds,
            calibration_fraction=calibration_fraction,
        ),
        seq_len=seq_len,
        lr=lr,
        batch_size=batch_size,
        epochs=epochs,
        extend_epochs=extend_epochs,
        early_stopping=early_stopping,
        seed=seed,
        train_stride=train_stride,
        resample_train=resample_train,
        monitor=monitor,
        grad_clip=grad_clip,
        label_smoothing=label_smoothing,
        augment_noise=augment_noise,
        augment_scale=augment_scale,
        ema_decay=ema_decay,
        ensemble=ensemble,
        rejection=rejection,
        threads=threads,
        device=device,
        log=log,
    )
    if config.split.cross_validated:
        from surfclass.training.crossval import cross_validate

        crossval = cross_validate(config, workdir=workdir, resume=resume, force=force, progress=not as_json)
        print_crossval(crossval.path, crossval.result, as_json)
        return
    result = train(config, workdir=workdir, resume=resume, force=force, progress=not as_json)
    test = result.metrics["test"]
    if as_json:
        print_json({"run": str(result.path), "status": result.status, "metrics": result.metrics})
        return
    console.print(f"run {result.path} ({result.status})")
    console.print(
        f"test accuracy {test['accuracy']:.4f}, macro F1 {test['macro']['f1']:.4f} on {test['windows']} windows "
        f"({protocol} protocol, split seed {split_seed}, seed {seed}); validation accuracy "
        f"{result.metrics['val']['accuracy']:.4f}" + (f" (out of fold, {ensemble} members)" if ensemble > 1 else "")
    )


def print_crossval(path: Path, result: dict[str, Any], as_json: bool) -> None:
    """The pooled figures of a cross-validation: accuracy with its interval, macro F1, folds and votes."""
    if as_json:
        print_json({"crossval": str(path), **result})
        return
    pooled, mean, spread = result["pooled"], result["fold_mean"], result["fold_std"]
    low, high = pooled["intervals"]["accuracy"]
    console.print(f"cross-validation {path} ({result['protocol']}, {result['folds']} folds)")
    console.print(
        f"pooled test accuracy {pooled['accuracy']:.4f} (95 % interval over chunks {low:.4f} … {high:.4f}), macro F1"
        f" {pooled['macro']['f1']:.4f} on {pooled['windows']} windows; per fold {mean['test_accuracy']:.4f}"
        f" ± {spread['test_accuracy']:.4f}"
    )
    votes = pooled["voting"]
    spans = ", ".join(
        f"{name} {span['accuracy']:.4f}" if span["windows"] else f"{name} – (chunks too short)"
        for name, span in votes["span"].items()
    )
    console.print(
        f"chunk votes: majority {votes['chunk']['majority']:.4f}, mean probability"
        f" {votes['chunk']['mean_probability']:.4f} ({votes['chunk']['chunks']} chunks); spans: {spans}"
    )


@app.command("tune")
@reports_errors
def tune_command(
    dataset: PreparedArgument,
    model: ModelOption,
    features: FeaturesOption,
    stage: Annotated[
        str, typer.Option(metavar=STAGE_CHOICES, help="seq_len: the window length; params: hyper-parameters and lr.")
    ] = "params",
    seq_len: Annotated[int | None, typer.Option(help="Fixed window length for stage params.")] = None,
    protocol: ProtocolOption = "paper",
    chunk_seconds: ChunkSecondsOption = 10.0,
    split_seed: SplitSeedOption = 69,
    gap_seconds: GapSecondsOption = 0.0,
    folds: FoldsOption = 5,
    fold: FoldOption = 0,
    trials: Annotated[int, typer.Option(help="Finished trials the study should hold.")] = 80,
    epochs: Annotated[int, typer.Option(help="Epoch budget per trial (Hyperband max resource).")] = 20,
    batch_size: int = 256,
    train_stride: Annotated[int, typer.Option(help="Use every n-th proxy window.")] = 1,
    resample_train: Annotated[
        bool, typer.Option(help="Draw the strided proxy-train windows from a fresh random phase each epoch.")
    ] = False,
    grad_clip: GradClipOption = None,
    seed: int = 0,
    design: Annotated[
        str,
        typer.Option(
            metavar=DESIGN_CHOICES, help="First trials: TPE's seeded random start, or a Sobol design seeded per study."
        ),
    ] = "random",
    warm_start: Annotated[
        list[Path] | None,
        typer.Option(help="A `<study>.best.json` (or a mapping of parameters) a new study tries first (repeatable)."),
    ] = None,
    storage: Annotated[str | None, typer.Option(help="Optuna storage URL, or journal:FILE.")] = None,
    jobs: Annotated[int, typer.Option(help="Worker processes on the study.")] = 1,
    threads: Annotated[int | None, typer.Option(help="PyTorch CPU threads per worker.")] = None,
    workdir: WorkdirOption = None,
    as_json: JsonOption = False,
) -> None:
    """Tune a model on the proxy split with Optuna (TPE + Hyperband); write the best parameters as JSON."""
    from surfclass.tuning import TuneConfig, tune

    config = TuneConfig.from_options(
        dataset=dataset,
        model=model,
        features=features,
        stage=stage,
        seq_len=seq_len,
        split=SplitConfig(
            protocol=protocol,
            chunk_seconds=chunk_seconds,
            seed=split_seed,
            gap_seconds=gap_seconds,
            folds=folds,
            fold=fold,
        ),
        trials=trials,
        epochs=epochs,
        batch_size=batch_size,
        train_stride=train_stride,
        resample_train=resample_train,
        grad_clip=grad_clip,
        seed=seed,
        design=design,
        warm_start=tuple(read_point(path, model, stage) for path in warm_start or ()),
        threads=threads,
    )
    result = tune(config, workdir=workdir, storage=storage, jobs=jobs, progress=not as_json)
    summary = {
        "study": result.study_name,
        "storage": result.storage,
        "best_value": result.best_value,
        "best_params": result.best_params,
        "completed": result.completed,
        "pruned": result.pruned,
        "best_params_file": str(result.best_path),
    }
    if as_json:
        print_json(summary)
        return
    console.print(f"study {result.study_name}: {result.completed} complete, {result.pruned} pruned trials")
    console.print(f"best proxy validation loss {result.best_value:.4f} with {result.best_params}")
    console.print(f"best parameters written to {result.best_path} (use with `surfclass train --params`)")


def split_list(values: list[str] | None) -> tuple[str, ...] | None:
    """The items of a list option given as repeats, comma lists or both (`--sets set_1,set_2 --sets set_4`)."""
    items = tuple(part.strip() for value in values or () for part in value.split(",") if part.strip())
    return items or None


def int_list(option: str, values: list[str] | None) -> tuple[int, ...] | None:
    """`split_list` of an option whose items are integers >= 1; a ConfigError names a bad one."""
    items = split_list(values)
    for item in items or ():
        if not (item.isdigit() and int(item) >= 1):
            raise ConfigError(f"{option} takes integers >= 1 (repeated or comma-separated), got {item!r}")
    return tuple(int(item) for item in items) if items else None


def step_printer(total: int) -> Callable[[str, dict[str, Any]], None]:
    """Prints one line per finished reproduction step: its result and wall time."""

    done = 0

    def report(label: str, record: dict[str, Any]) -> None:
        nonlocal done
        done += 1
        runs = record.get("runs")
        if runs:
            result = f"test accuracy {sum(r['test_accuracy'] for r in runs) / len(runs):.4f}"
        else:
            result = f"window {record['seq_len']} rows ({record['seq_seconds']:.2f} s)"
        STDERR.print(f"[{done}/{total}] {label}: {result} ({record['wall_seconds']:.0f} s)")

    return report


@app.command("reproduce")
@reports_errors
def reproduce_command(
    dataset: PreparedArgument,
    budget: Annotated[
        str,
        typer.Option(
            metavar=BUDGET_CHOICES, help="A named budget (paper: 80x20 tuning, 150+150 epochs) or a YAML/JSON file."
        ),
    ] = "fast",
    resample_train: Annotated[
        bool, typer.Option(help="Deep models tune and train on windows from a fresh random phase each epoch.")
    ] = False,
    monitor: Annotated[
        str | None,
        typer.Option(
            metavar=MONITOR_CHOICES,
            help="Validation metric the final training keeps its weights on (default: the budget's).",
        ),
    ] = None,
    grad_clip: Annotated[
        float | None,
        typer.Option(help="Deep models tune and train with gradients clipped to this L2 norm (default: the budget's)."),
    ] = None,
    protocol: Annotated[
        list[str] | None,
        typer.Option(metavar=choices(*PROTOCOLS), help="Protocols (default paper; kfold ones tune every fold)."),
    ] = None,
    folds: FoldsOption = 5,
    seeds: Annotated[int, typer.Option(help="Training seeds per cell (mean ± std).")] = 1,
    models: Annotated[
        list[str] | None, typer.Option(metavar=DEEP_CHOICES, help="Models (default: the four deep ones).")
    ] = None,
    baselines: Annotated[bool, typer.Option(help="Add the classical baselines (gbm, minirocket) as columns.")] = False,
    sets: Annotated[list[str] | None, typer.Option(help="Feature sets (default: the paper's rows).")] = None,
    results: Annotated[Path, typer.Option(help="Folder of the tables and plots.")] = Path("results"),
    chunk_seconds: ChunkSecondsOption = 10.0,
    split_seed: SplitSeedOption = 69,
    gap_seconds: GapSecondsOption = 0.0,
    threads: Annotated[int | None, typer.Option(help="PyTorch CPU threads (per worker).")] = None,
    jobs: Annotated[int, typer.Option(help="Tuning worker processes per study.")] = 1,
    workers: Annotated[int, typer.Option(help="Processes computing chains (protocol, model, view) at once.")] = 1,
    report_only: Annotated[bool, typer.Option(help="Only write the tables from the finished cells.")] = False,
    ci: Annotated[bool, typer.Option(help="Show each cell's 95 % bootstrap interval over test chunks.")] = False,
    from_table: Annotated[
        list[Path] | None,
        typer.Option(
            help="A table.json of this reproduction: its finished steps are taken, not computed (repeatable)."
        ),
    ] = None,
    workdir: WorkdirOption = None,
) -> None:
    """Tune, train and evaluate every cell of a dataset's paper table; skip finished cells; write the tables."""
    from surfclass.models import BASELINES
    from surfclass.reproduce import DEEP_MODELS, ReproduceConfig, Reproduction, get_budget, write_report

    chosen_budget = get_budget(budget)
    if resample_train:
        chosen_budget = replace(chosen_budget, resample_train=True)
    if monitor is not None:
        chosen_budget = replace(chosen_budget, monitor=monitor)
    if grad_clip is not None:
        chosen_budget = replace(chosen_budget, grad_clip=grad_clip)
    config = ReproduceConfig(
        dataset=dataset,
        budget=chosen_budget,
        protocols=split_list(protocol) or ("paper",),
        seeds=seeds,
        models=(split_list(models) or DEEP_MODELS) + (BASELINES if baselines else ()),
        feature_sets=split_list(sets),
        chunk_seconds=chunk_seconds,
        split_seed=split_seed,
        gap_seconds=gap_seconds,
        folds=folds,
        threads=threads,
        jobs=jobs,
        workers=workers,
    )
    reproduction = Reproduction(config, workdir)
    for table in from_table or []:
        written, present = reproduction.import_table(table)
        console.print(f"{table}: took {written} finished step(s) ({present} already in the work directory)")
    total = reproduction.pending()
    if report_only:
        console.print(f"{dataset}: {total} step(s) not computed under the {config.budget.key} budget are left out")
    else:
        console.print(f"{dataset}: {total} step(s) to compute under the {config.budget.key} budget")
        reproduction.on_step = step_printer(total)
        reproduction.run()
    paths = write_report(reproduction, results, ci=ci)
    console.print(f"table: {paths['md']} (also {paths['csv'].name}, {paths['json'].name} and plots)")


@app.command("demo")
@reports_errors
def demo_command(
    workdir: WorkdirOption = None,
    results: Annotated[Path | None, typer.Option(help="Report folder (default: <workdir>/demo-results).")] = None,
    threads: Annotated[int | None, typer.Option(help="PyTorch CPU threads per worker (default: CPUs/workers).")] = None,
    workers: Annotated[int, typer.Option(help="Processes computing chains (model, view) at once.")] = 2,
) -> None:
    """Simulate a robot on five surfaces, then tune, train and evaluate a CNN and a GRU on it (under two minutes)."""
    from surfclass.reproduce import write_report
    from surfclass.reproduce.demo import demo_reproduction, demo_results_dir
    from surfclass.reproduce.report import MODEL_TITLES

    reproduction = demo_reproduction(workdir, threads=threads, workers=workers)
    reproduction.on_step = step_printer(reproduction.pending())
    reproduction.run()
    paths = write_report(reproduction, demo_results_dir(workdir, results))
    config = reproduction.config
    cells = {(r["features"], r["model"]): r for r in reproduction.cell_records()}
    table = Table(title="demo: test accuracy (paper protocol, seed 0)")
    table.add_column("feature set")
    for model in config.models:
        table.add_column(MODEL_TITLES.get(model, model), justify="right")
    for features in config.feature_sets or ():
        table.add_row(features, *(f"{cells[(features, m)]['runs'][0]['test_accuracy']:.3f}" for m in config.models))
    console.print(table)
    console.print(
        f"report: {paths['md']} (plots beside it); runs and bundles under {resolve_workdir(workdir)}/runs/demo"
    )


@app.command("evaluate")
@reports_errors
def evaluate_command(
    run: Annotated[Path, typer.Argument(help="A run directory (bundle).")],
    role: Annotated[str, typer.Option(metavar=choices(*ROLES), help="Split role to evaluate.")] = "test",
    workdir: WorkdirOption = None,
    as_json: JsonOption = False,
) -> None:
    """Recompute a bundle's metrics on its split: accuracy, per-class precision/recall/F1, calibration."""
    from surfclass.inference.evaluate import evaluate_bundle

    metrics = evaluate_bundle(run, role=role, workdir=workdir)
    if as_json:
        print_json(metrics)
        return
    console.print(
        f"{metrics['bundle']}: {role} accuracy {metrics['accuracy']:.4f} on {metrics['windows']} windows "
        f"({metrics['protocol']} protocol, split seed {metrics['split_seed']}, seed {metrics['train_seed']})"
    )
    table = Table("class", "precision", "recall", "F1", "support")
    for name, entry in metrics["per_class"].items():
        table.add_row(
            name, f"{entry['precision']:.4f}", f"{entry['recall']:.4f}", f"{entry['f1']:.4f}", str(entry["support"])
        )
    for average in ("macro", "weighted"):
        entry = metrics[average]
        table.add_row(
            f"[bold]{average}",
            f"{entry['precision']:.4f}",
            f"{entry['recall']:.4f}",
            f"{entry['f1']:.4f}",
            str(metrics["windows"]),
        )
    console.print(table)
    calibration = metrics["calibration"]
    console.print(
        f"calibration (temperature {calibration['temperature']:.3f}): ECE {calibration['ece']:.4f}, "
        f"NLL {calibration['nll']:.4f}, Brier {calibration['brier']:.4f}"
    )
    if "rejection" in metrics:
        rejection = metrics["rejection"]
        console.print(
            f"rejection ({rejection.get('score', 'max_probability')} threshold {rejection['threshold']:.4g}): "
            f"{rejection['rejected']:.1%} of the windows unknown, "
            f"accuracy of the others {rejection['accepted_accuracy']:.4f}"
        )


@app.command("fetch")
@reports_errors
def fetch_command(
    dataset: Annotated[str, typer.Argument(help="Registered dataset name (see `surfclass datasets`).")],
    dest: Annotated[
        Path | None, typer.Option(help="Download folder (default: $SURFCLASS_DATA or ./surfclass-data).")
    ] = None,
    as_json: JsonOption = False,
) -> None:
    """Download a dataset from its public home, verify checksums, and print the --source for `prepare`."""
    from surfclass.datasets.fetch import fetch

    result = fetch(dataset, dest, progress=not as_json)
    if as_json:
        print_json({"dataset": dataset, **result.to_dict()})
        return
    console.print(
        f"{dataset}: {len(result.files)} files in {result.source} ({len(result.skipped)} already present, "
        f"{result.downloaded_bytes / 1e6:.1f} MB downloaded)",
        soft_wrap=True,
    )
    if result.dest_from.startswith("$"):
        console.print(
            f"  (into {result.dest_from}, the data folder every command reads; --dest DIR puts it elsewhere)",
            soft_wrap=True,
        )
    for name in result.missing:
        console.print(f"  missing upstream: {name}", soft_wrap=True)
    console.print(f"next: surfclass prepare {dataset} --source {result.source}", soft_wrap=True)


@app.command("predict")
@reports_errors
def predict_command(
    bundle: Annotated[Path, typer.Argument(help="A bundle (run directory), or its exported model.onnx.")],
    input_file: Annotated[
        Path, typer.Option("--input", help="CSV of raw channels of the bundle's clock stream (the IMU of an imu view).")
    ],
    motors: Annotated[
        Path | None, typer.Option(help="CSV of the motor stream, for bundles that read two streams (BorealTC imu).")
    ] = None,
    out: Annotated[Path | None, typer.Option(help="Predictions CSV, written atomically (default: stdout).")] = None,
    hop: Annotated[int, typer.Option(help="Classify the windows ending at every hop-th row.")] = 1,
    any_rate: Annotated[
        bool, typer.Option(help="Predict even when a stream's times do not match the rate the bundle was trained on.")
    ] = False,
    reject: Annotated[
        bool,
        typer.Option(
            help="Label `unknown` the windows whose score (the top probability, or the Mahalanobis score of a bundle "
            "trained with --rejection mahalanobis) is below the bundle's threshold."
        ),
    ] = False,
    threshold: Annotated[
        float | None,
        typer.Option(
            help="Rejection threshold instead of the bundle's (with --reject): a probability, or a Mahalanobis "
            "score <= 0."
        ),
    ] = None,
    smooth: Annotated[
        str | None,
        typer.Option(help="Smooth over consecutive windows: ema[:SECONDS] (default 1) or hmm[:SWITCHES/s] (0.2)."),
    ] = None,
    as_json: JsonOption = False,
) -> None:
    """Classify the windows of raw-channel CSV files: row and time of each window's last row, label, score and
    probabilities."""
    from surfclass.inference.predictor import read_csv_input, write_csv_atomic

    if bundle.suffix == ".onnx":
        from surfclass.inference.onnx import load_onnx

        predictor = load_onnx(bundle)
    else:
        from surfclass.inference import load

        predictor = load(bundle)
    predictor.check_rates = not any_rate
    if threshold is not None:
        if predictor.rejection_score == MAX_PROBABILITY and not (reject and 0.0 <= threshold <= 1.0):
            raise ConfigError(f"--threshold {threshold} needs --reject and a probability in [0, 1]")
        if predictor.rejection_score != MAX_PROBABILITY and not (reject and threshold <= 0.0):
            raise ConfigError(
                f"--threshold {threshold} needs --reject and a {predictor.rejection_score} score <= 0 (this bundle's "
                f"is {predictor.rejection_threshold():.4g})"
            )
        predictor.threshold = threshold
    plan = predictor.inputs
    frames = {plan.clock.name: read_csv_input(input_file)}
    if len(plan.sources) > 2:
        raise ConfigError(f"this bundle reads {plan.describe()}; use the Python API (predictor.predict_table)")
    if len(plan.sources) == 2:
        if motors is None:
            raise ConfigError(f"this bundle reads {plan.describe()}: give the {plan.aligned[0].name} CSV with --motors")
        frames[plan.aligned[0].name] = read_csv_input(motors)
    elif motors is not None:
        raise ConfigError(f"this bundle reads one stream, {plan.describe()}; --motors does not apply")
    table = predictor.predict_table(frames, hop=hop, reject=reject, smoothing=smooth)
    if out is None:
        if as_json:
            print_json({"bundle": str(predictor.path), "windows": len(table), "predictions": table.to_dict("records")})
        else:
            sys.stdout.write(table.to_csv(index=False))
        return
    write_csv_atomic(table, out)
    counts = {str(k): int(v) for k, v in table["label"].value_counts().items()}
    if as_json:
        print_json({"bundle": str(predictor.path), "out": str(out), "windows": len(table), "labels": counts})
        return
    console.print(f"{len(table)} windows → {out}; labels: {', '.join(f'{k} {v}' for k, v in counts.items()) or 'none'}")


@app.command("export")
@reports_errors
def export_command(
    bundle: Annotated[Path, typer.Argument(help="A bundle (run directory).")],
    fmt: Annotated[str, typer.Option("--format", metavar=choices("onnx"), help="Export format.")] = "onnx",
    out: Annotated[Path | None, typer.Option(help="Output file (default: <bundle>/model.onnx).")] = None,
    opset: Annotated[int, typer.Option(help="ONNX opset (>= 17).")] = 17,
    as_json: JsonOption = False,
) -> None:
    """Export a bundle's scaler, model and softmax as one ONNX graph; check it with onnxruntime when installed."""
    from surfclass.inference import load
    from surfclass.inference.onnx import OnnxPredictor, check_export, export_onnx

    if fmt != "onnx":
        raise ConfigError(f"unknown export format {fmt!r}; supported: onnx")
    path = export_onnx(bundle, out, opset)
    try:
        check: dict[str, Any] | str = check_export(load(bundle), OnnxPredictor(path))
    except ConfigError as exc:  # onnxruntime is not installed
        check = str(exc)
    if as_json:
        print_json({"bundle": str(bundle), "out": str(path), "format": fmt, "opset": opset, "check": check})
        return
    console.print(f"exported {bundle} → {path} (ONNX opset {opset})")
    if isinstance(check, dict):
        console.print(
            f"onnxruntime vs PyTorch on {check['windows']} synthetic windows: max |Δ logits| "
            f"{check['max_abs_logits']:.2e}, max |Δ probabilities| {check['max_abs_probabilities']:.2e}"
            + (f", max relative |Δ score| {check['max_rel_scores']:.2e}" if "max_rel_scores" in check else "")
        )
    else:
        console.print(f"not checked: {check}")


@bench_app.command("latency")
@reports_errors
def bench_latency_command(
    bundle: Annotated[Path, typer.Argument(help="A bundle (run directory).")],
    repeats: Annotated[int, typer.Option(help="Timed single-window calls per runtime.")] = 300,
    batch_size: Annotated[int, typer.Option(help="Batch size of the throughput figure.")] = 256,
    pushes: Annotated[int, typer.Option(help="Timed stream pushes per runtime.")] = 2000,
    threads: Annotated[int, typer.Option(help="CPU threads of both runtimes.")] = 1,
    as_json: JsonOption = False,
) -> None:
    """Single-window latency, throughput, parameters, MACs and streaming CPU share of a bundle."""
    from surfclass.bench.latency import bench_latency

    result = bench_latency(bundle, repeats=repeats, batch_size=batch_size, pushes=pushes, threads=threads)
    if as_json:
        print_json(result)
        return
    title = (
        f"{result['model']} {result['features']} (L={result['seq_len']}, {result['channels']} channels): "
        f"{result['parameters']:,} parameters, {result['macs_per_window']:,} MACs/window, {threads} thread(s)"
    )
    table = Table(
        "runtime", "p50 ms", "p99 ms", f"windows/s @{batch_size}", "stream CPU ms/push", "% of a core", title=title
    )
    for r in result["runtimes"]:
        table.add_row(
            r["runtime"],
            f"{r['latency_p50_ms']:.3f}",
            f"{r['latency_p99_ms']:.3f}",
            f"{r['windows_per_s']:,.0f}",
            f"{r['cpu_ms_per_push']:.3f}",
            f"{r['core_share_percent']:.2f} at {r['rate_hz']:g} Hz",
        )
    console.print(table)
    console.print(f"MACs: {result['macs_counted']}")
    if result["onnxruntime"] != "measured":
        console.print(f"onnxruntime: {result['onnxruntime']}")


@bench_app.command("windows")
@reports_errors
def bench_windows_command(
    dataset: str = "borealtc",
    features: str = "set_6",
    seq_len: int = 80,
    chunk_seconds: Annotated[list[float] | None, typer.Option(help="Chunk durations (repeatable).")] = None,
    batch_size: int = 1024,
    repeats: Annotated[int, typer.Option(help="Timed calls of each side after one warm-up call.")] = 3,
    workdir: WorkdirOption = None,
    as_json: JsonOption = False,
) -> None:
    """CPU time and peak memory of building and iterating all training windows vs a DataFrame and a DataLoader."""
    from surfclass.bench.windows import bench_windows

    rows = bench_windows(
        PreparedDataset.open(dataset, workdir),
        features,
        seq_len,
        tuple(chunk_seconds or (1.0, 10.0)),
        batch_size,
        repeats=repeats,
    )
    if as_json:
        print_json(rows)
        return
    table = Table(
        "chunk s",
        "windows",
        "build ms",
        "naive build ms",
        "build+iter s",
        "naive s",
        "peak MB",
        "naive peak MB",
        "× build",
        "× total",
        "× memory",
        title=f"{dataset} {features} L={seq_len} batch={batch_size}: WindowSet vs DataFrame + DataLoader (CPU s)",
    )
    for r in rows:
        table.add_row(
            f"{r['chunk_seconds']:g}",
            str(r["train_windows"]),
            f"{1e3 * r['build_s']:.2f}",
            f"{1e3 * r['naive_build_s']:.0f}",
            f"{r['build_and_iterate_s']:.3f}",
            f"{r['naive_build_and_iterate_s']:.3f}",
            f"{r['build_and_iterate_peak_mb']:.1f}",
            f"{r['naive_build_and_iterate_peak_mb']:.0f}",
            f"{r['speedup_build']:.0f}",
            f"{r['speedup_build_and_iterate']:.1f}",
            f"{r['memory_ratio_build_and_iterate']:.0f}",
        )
    console.print(table)


@bench_app.command("train")
@reports_errors
def bench_train_command(
    dataset: str = "borealtc",
    models: Annotated[
        list[str] | None,
        typer.Option("--model", metavar=DEEP_CHOICES, help="Models to time (repeat or comma-separate)."),
    ] = None,
    batch_size: Annotated[list[str] | None, typer.Option(help="Batch sizes.")] = None,
    threads: int = 2,
    seconds: Annotated[float, typer.Option(help="Timed training per model and batch size.")] = 5.0,
    after_minirocket: Annotated[
        bool, typer.Option(help="Time every case again after a MiniRocket fit in the same process.")
    ] = False,
    members: Annotated[
        list[str] | None,
        typer.Option(help="Ensemble sizes K: K models one after another against K batched as one."),
    ] = None,
    profile: Annotated[
        bool,
        typer.Option(help="Time each phase of a step (batch, forward, backward, optimizer) and the top operators."),
    ] = False,
    workdir: WorkdirOption = None,
    as_json: JsonOption = False,
) -> None:
    """Training samples/s per model on BorealTC imu (set_6, L=80) and pro (set_1, L=8) windows."""
    from surfclass.bench.train import PHASES, bench_members, bench_train, profile_training

    model_names = list(split_list(models) or ()) or None
    batch_sizes = int_list("--batch-size", batch_size)
    sizes = int_list("--members", members)
    if profile:
        if sizes or after_minirocket or len(batch_sizes or ()) > 1:
            raise ConfigError(
                "--profile times one batch size; it does not combine with --members or --after-minirocket"
            )
        rows = profile_training(
            PreparedDataset.open(dataset, workdir),
            models=model_names,
            batch_size=(batch_sizes or (256,))[0],
            threads=threads,
        )
        if as_json:
            print_json(rows)
            return
        table = Table(
            "view",
            "L",
            "model",
            *(f"{p} ms" for p in PHASES),
            "samples/s",
            "top operators (self CPU)",
            title=f"where a training step, ms, goes ({threads} threads, batch {(batch_sizes or (256,))[0]})",
        )
        for r in rows:
            heaviest = ", ".join(f"{o['name']} {o['share']:.0%}" for o in r["top_operators"][:3])
            table.add_row(
                r["view"],
                str(r["seq_len"]),
                r["model"],
                *(f"{r[f'{p}_ms']:.2f}" for p in PHASES),
                f"{r['samples_per_s']:.0f}",
                heaviest,
            )
        console.print(table)
        return
    if sizes:
        rows = bench_members(
            PreparedDataset.open(dataset, workdir),
            sizes,
            models=model_names,
            batch_size=(batch_sizes or (256,))[0],
            threads=threads,
            seconds=seconds,
        )
        if as_json:
            print_json(rows)
            return
        table = Table("view", "L", "model", "K", "one by one", "batched", "ratio", title="ensemble members, samples/s")
        for r in rows:
            batched = f"{r['batched_samples_per_s']:.0f}" if r["batched_samples_per_s"] else "–"
            ratio = f"{r['ratio']:.2f}" if r["ratio"] else r["note"][:40]
            table.add_row(
                r["view"],
                str(r["seq_len"]),
                r["model"],
                str(r["members"]),
                f"{r['separate_samples_per_s']:.0f}",
                batched,
                ratio,
            )
        console.print(table)
        return

    rows = bench_train(
        PreparedDataset.open(dataset, workdir),
        models=model_names,
        batch_sizes=batch_sizes or (256, 1024),
        threads=threads,
        seconds=seconds,
        after_minirocket=after_minirocket,
    )
    if as_json:
        print_json(rows)
        return
    table = Table(
        "view",
        "set",
        "L",
        "model",
        "params",
        "batch",
        "samples/s",
        "epoch s",
        *(("when", "ratio") if after_minirocket else ()),
        title=f"training throughput, {threads} threads"
        + (", before and after a MiniRocket fit" if after_minirocket else ""),
    )
    for r in rows:
        table.add_row(
            r["view"],
            r["feature_set"],
            str(r["seq_len"]),
            r["model"],
            str(r["parameters"]),
            str(r["batch_size"]),
            f"{r['samples_per_s']:.0f}",
            f"{r['epoch_s']:.1f}",
            *((r["phase"].split()[0], f"{r['ratio']:.2f}" if "ratio" in r else "") if after_minirocket else ()),
        )
    console.print(table)


@bench_app.command("prepare")
@reports_errors
def bench_prepare_command(
    datasets: Annotated[list[str], typer.Argument(help="Datasets to prepare from scratch.")],
    source_root: Annotated[Path | None, typer.Option(help="Folder holding the datasets' folders.")] = None,
    as_json: JsonOption = False,
) -> None:
    """Wall time of `prepare` from scratch (temporary work directory) and of the unchanged re-run."""
    from surfclass.bench.windows import bench_prepare
    from surfclass.datasets import get_dataset

    rows = []
    with tempfile.TemporaryDirectory() as workdir:
        for name in datasets:
            source = source_root / get_dataset(name).folder if source_root else None
            rows.append(bench_prepare(name, source, workdir))
    if as_json:
        print_json(rows)
        return
    table = Table("dataset", "runs", "rows", "prepare s", "unchanged re-run s", title="prepare")
    for r in rows:
        table.add_row(
            r["dataset"],
            str(r["runs"]),
            ", ".join(f"{v} {n}" for v, n in r["rows"].items()),
            f"{r['prepare_s']:.1f}",
            f"{r['rerun_unchanged_s']:.2f}",
        )
    console.print(table)


def main() -> None:
    """The `surfclass` entry point: errors that escape a command (or arise outside one) end as `report_error` does."""
    try:
        app()
    except TYPER_EXITS:
        raise
    except (Exception, KeyboardInterrupt) as exc:
        sys.exit(report_error(exc))
