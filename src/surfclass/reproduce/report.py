"""The reproduction's tables (`table.md`, `.csv`, `.json`) and plots, laid out like the paper's tables."""

from __future__ import annotations

import csv
import io
import statistics
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from surfclass import __version__
from surfclass.evaluation.plots import plot_confusion, save_figure
from surfclass.io import read_json, write_json_atomic, write_text_atomic
from surfclass.paths import resolve_workdir
from surfclass.reproduce.provenance import computed_at, git_commit, machine
from surfclass.reproduce.runner import Reproduction, fold_text, is_deep
from surfclass.splits import KFOLD_PROTOCOLS, PROTOCOLS

MODEL_TITLES = {
    "rnn": "RNN",
    "cnn": "CNN",
    "mamba": "Mamba",
    "transformer": "Transf.",
    "gbm": "GBM",
    "minirocket": "MiniRocket",
}
PROTOCOL_TEXT = {
    "paper": "paper chunk split ({chunk:g}-s chunks of each run, stratified 80/20 train/test, split seed {seed})",
    "runs": "run-level split (whole runs to train/validation/test, stratified, split seed {seed}; no run shared)",
    "kfold": "{folds}-fold cross-validation over {chunk:g}-s chunks of each run (stratified, split seed {seed}): each"
    " fold tuned and trained on its own non-test chunks, the folds' test predictions pooled (every window tested"
    " once); ± is the std over seeds, the interval is over test chunks",
    "runs-kfold": "{folds}-fold cross-validation over whole runs (stratified, split seed {seed}; no run shared): each"
    " fold tuned and trained on its own non-test runs, the folds' test predictions pooled",
}
#: how the header names the metric that keeps a run's weights and stops it early
MONITOR_TEXT = {
    "val_loss": "loss (the weights of its lowest epoch)",
    "val_accuracy": "accuracy (the weights of its best epoch)",
}

CSV_FIELDS = [
    "protocol", "features", "model", "accuracy_mean", "accuracy_std", "accuracy_low", "accuracy_high", "seeds",
    "paper_accuracy",
    "beats_authors_best", "val_accuracy_mean", "macro_f1_mean", "seq_len", "seq_seconds", "lr",
    "tune_seconds", "train_seconds", "seconds", "wall_seconds", "time_seconds",
]  # fmt: skip


def step_seconds(record: dict[str, Any]) -> float:
    """A step's time: its wall time, or the sum of its trial and epoch times where that is larger.

    The wall time covers the last session only; the sums survive a kill and resume (and add up the
    workers of a study run with several).
    """
    computed = record["seconds"] if "seconds" in record else record["tuning"]["seconds"]
    return max(record["wall_seconds"], computed)


def summarise_cell(record: dict[str, Any], reference_value: float | None, authors_best: float | None) -> dict[str, Any]:
    accuracies = [r["test_accuracy"] for r in record["runs"]]
    mean = statistics.fmean(accuracies)
    intervals = [r["test_interval"] for r in record["runs"] if r.get("test_interval")]
    tune_seconds = record["tuning"]["seconds"] if record["tuning"] else 0.0
    return {
        "protocol": record["protocol"],
        "features": record["features"],
        "model": record["model"],
        "accuracy_mean": mean,
        "accuracy_std": statistics.stdev(accuracies) if len(accuracies) > 1 else 0.0,
        "accuracy_interval": [statistics.fmean(bounds) for bounds in zip(*intervals, strict=True)]
        if intervals
        else None,
        "seeds": len(accuracies),
        "paper_accuracy": reference_value,
        "beats_authors_best": authors_best is not None and mean > authors_best,
        "val_accuracy_mean": statistics.fmean(r["val_accuracy"] for r in record["runs"]),
        "macro_f1_mean": statistics.fmean(r["test_macro_f1"] for r in record["runs"]),
        "seq_len": record["seq_len"],
        "seq_seconds": record["seq_seconds"],
        "lr": record["lr"] if is_deep(record["model"]) else None,
        "tune_seconds": tune_seconds,
        "train_seconds": record["seconds"] - tune_seconds,
        "seconds": record["seconds"],
        "wall_seconds": record["wall_seconds"],
        "time_seconds": step_seconds(record),
    }


def header(
    reproduction: Reproduction,
    summary: list[dict[str, Any]],
    records: list[dict[str, Any]],
    stage1: list[dict[str, Any]],
) -> dict[str, Any]:
    """The table's header: dataset, protocols, budget, seeds, data, provenance and time."""
    config, budget = reproduction.config, reproduction.config.budget
    strides = {view: budget.stride(reproduction.prepared.view(view).rate) for view in reproduction.plan.representative}
    stage1_seconds = sum(step_seconds(r) for r in stage1)
    return {
        "dataset": config.dataset,
        "table": reproduction.reference.table if reproduction.reference else None,
        "protocols": sorted({row["protocol"] for row in summary}, key=PROTOCOLS.index),
        "budget": budget.to_dict(),
        "train_stride_rows": strides,
        "seeds": config.seeds,
        "split_seed": config.split_seed,
        "chunk_seconds": config.chunk_seconds,
        "gap_seconds": config.gap_seconds,
        **({"folds": config.folds} if set(config.protocols) & set(KFOLD_PROTOCOLS) else {}),
        "data_fingerprint": reproduction.prepared.fingerprint,
        "surfclass_version": __version__,
        "commit": git_commit(),
        "machine": machine(),
        "computed_at": computed_at([*records, *stage1]),
        "threads": config.threads,
        "seconds_stage1": stage1_seconds,
        "seconds_cells": sum(row["time_seconds"] for row in summary),
        "seconds_total": stage1_seconds + sum(row["time_seconds"] for row in summary),
    }


def computed_at_text(entries: list[dict[str, Any]]) -> str:
    """`computed_at` in words: each commit and machine with its number of steps."""
    parts = [
        f"commit `{e['commit']}` on {e['machine']} ({e['steps']})"
        if e["commit"] is not None
        else f"not recorded ({e['steps']}, computed before step records kept their commit)"
        for e in entries
    ]
    return "; ".join(parts) or "no steps yet"


def accuracy_text(row: dict[str, Any] | None, bold_allowed: bool = True, ci: bool = False) -> str:
    """A cell's mean test accuracy (± its std over seeds; with `ci`, its 95 % interval over test chunks)."""
    if row is None:
        return "–"
    text = f"{row['accuracy_mean']:.4f}"
    if row["seeds"] > 1:
        text += f" ± {row['accuracy_std']:.4f}"
    if ci and row.get("accuracy_interval"):
        low, high = row["accuracy_interval"]
        text += f" [{low:.3f}–{high:.3f}]"
    return f"**{text}**" if row["beats_authors_best"] and bold_allowed else text


def mean_or_none(values: list[float | None]) -> float | None:
    present = [v for v in values if v is not None]
    return statistics.fmean(present) if present and len(present) == len(values) else None


def fmt(value: float | None, digits: int = 4) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def protocol_section(
    reproduction: Reproduction, protocol: str, rows: list[dict[str, Any]], ci: bool = False
) -> list[str]:
    """The accuracy table of one protocol, then its time table."""
    plan, reference = reproduction.plan, reproduction.reference
    with_paper = reference is not None and protocol == "paper"
    deep = [m for m in plan.models if is_deep(m)]
    baselines = [m for m in plan.models if not is_deep(m)]
    cell = {(r["features"], r["model"]): r for r in rows}
    head = ["Feature set", *(MODEL_TITLES.get(m, m) for m in deep), "Mean", "Best"]
    head += [f"{MODEL_TITLES.get(m, m)} (time)" for m in baselines]
    config = reproduction.config
    gap = config.gap_seconds
    gap_text = f" A guard gap drops the first {gap:g} s of a chunk that follows one of another subset." if gap else ""
    lines = [f"## {protocol} protocol", "", PROTOCOL_TEXT[protocol].format(
        chunk=config.chunk_seconds, seed=config.split_seed, folds=config.folds) + gap_text, ""]  # fmt: skip
    if with_paper:
        lines += ["Each cell: our test accuracy (the paper's value).", ""]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for features in plan.sets:
        ours = [cell.get((features, m)) for m in deep]
        values = [r["accuracy_mean"] if r else None for r in ours]
        texts = [accuracy_text(r, with_paper, ci) for r in ours]
        mean, best = mean_or_none(values), max((v for v in values if v is not None), default=None)
        paper = [reference.value(features, m) for m in deep] if with_paper else []
        if with_paper:
            texts = [f"{t} ({fmt(p)})" for t, p in zip(texts, paper, strict=True)]
            mean_text = f"{fmt(mean)} ({fmt(mean_or_none(paper))})"
            best_text = f"{fmt(best)} ({fmt(reference.best(features))})"
        else:
            mean_text, best_text = fmt(mean), fmt(best)
        extra = []
        for model in baselines:
            row = cell.get((features, model))
            extra.append("–" if row is None else f"{accuracy_text(row, with_paper, ci)} ({row['time_seconds']:.0f} s)")
        lines.append(f"| {features} | " + " | ".join([*texts, mean_text, best_text, *extra]) + " |")
    means = []
    for model in [*deep]:
        ours = mean_or_none([cell[(f, model)]["accuracy_mean"] if (f, model) in cell else None for f in plan.sets])
        text = fmt(ours)
        if with_paper:
            text += f" ({fmt(mean_or_none([reference.value(f, model) for f in plan.sets]))})"
        means.append(text)
    base_means = [
        fmt(mean_or_none([cell[(f, m)]["accuracy_mean"] if (f, m) in cell else None for f in plan.sets]))
        for m in baselines
    ]
    lines.append("| Mean | " + " | ".join([*means, "", "", *base_means]) + " |")
    if with_paper:
        lines += [
            "",
            f"Bold: above the original authors' best, {reference.authors_best:.4f} ({reference.authors_best_source}),"
            " the paper's bolding rule.",
        ]
    lines += [
        "",
        f"Time per cell, {protocol} protocol (seconds: stage-2 tuning, training of every seed, test):",
        "",
    ]
    head = ["Feature set", *(MODEL_TITLES.get(m, m) for m in plan.models), "Sum"]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for features in plan.sets:
        seconds = [cell[(features, m)]["time_seconds"] if (features, m) in cell else None for m in plan.models]
        present = [s for s in seconds if s is not None]
        total = fmt(sum(present), 0) if present else "–"
        lines.append(f"| {features} | " + " | ".join([*(fmt(s, 0) for s in seconds), total]) + " |")
    return lines


def goals(reproduction: Reproduction, rows: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The paper-protocol comparison: best model per set and per-model means against the paper's."""
    reference = reproduction.reference
    paper_rows = [r for r in rows if r["protocol"] == "paper" and is_deep(r["model"])]
    if reference is None or not paper_rows:
        return None
    plan = reproduction.plan
    deep = [m for m in plan.models if is_deep(m)]
    cell = {(r["features"], r["model"]): r["accuracy_mean"] for r in paper_rows}
    per_set = {}
    for features in plan.sets:
        ours = [cell[(features, m)] for m in deep if (features, m) in cell]
        if len(ours) == len(deep) and reference.best(features) is not None:
            per_set[features] = {"ours": max(ours), "paper": reference.best(features)}
    per_model = {}
    for model in deep:
        ours = [cell.get((f, model)) for f in plan.sets]
        paper = [reference.value(f, model) for f in plan.sets]
        if None not in ours and None not in paper:
            per_model[model] = {"ours": statistics.fmean(ours), "paper": statistics.fmean(paper)}
    return {
        "best_per_set": per_set,
        "sets_at_or_above_paper": sum(v["ours"] >= v["paper"] for v in per_set.values()),
        "model_means": per_model,
        "models_at_or_above_paper": sum(v["ours"] >= v["paper"] for v in per_model.values()),
    }


def clip_text(grad_clip: float | None) -> str:
    """The budget line's words for gradient clipping: nothing without it."""
    return "" if grad_clip is None else f", gradients clipped to an L2 norm of {grad_clip:g}"


def ensemble_text(members: int) -> str:
    """The budget line's words for cross-fitted ensembles: nothing for single models."""
    if members == 1:
        return ""
    return f"; each deep model a cross-fitted ensemble of {members} members (validated on their own fold)"


def shared_tuning_text(tuning_from: str | None) -> str:
    """The budget line's words for a budget that shares another's tuning: nothing without it."""
    return f" (the studies and window lengths of `{tuning_from}`)" if tuning_from else ""


def transfer_text(transfer: bool, margin: float = 0.0) -> str:
    """The budget line's words for screening the other sets' points: nothing without it."""
    if not transfer:
        return ""
    rule = (
        f" among those whose paired validation difference to its own exceeds {margin:g} standard errors (windows"
        " grouped by chunk), else its own"
        if margin
        else ""
    )
    return (
        "; each deep cell screens its own tuned point and the best points of its view's other sets on the final"
        f" schedule (one ensemble member, seed 0) and keeps the one of the highest validation accuracy{rule}"
    )


def screening_section(records: list[dict[str, Any]]) -> list[str]:
    """The points each cell screened (`transfer` budgets): the set each came from and its validation accuracy."""
    screened = [r for r in records if r.get("screening")]
    if not screened:
        return []
    lines = [
        "## Screened points (transfer)",
        "",
        "Validation accuracy of each candidate point on the final schedule (bold: kept), by the set it was tuned on;"
        " in brackets, its paired difference to the cell's own point ± the standard error (windows grouped by chunk).",
        "",
        "| protocol | set | model | candidates |",
        "|---|---|---|---|",
    ]
    for r in screened:
        texts = [
            f"{c['from']} {c['val_accuracy']:.4f}{difference_text(c) if i else ''}"
            for i, c in enumerate(r["screening"])
        ]
        texts = [f"**{t}**" if c["chosen"] else t for t, c in zip(texts, r["screening"], strict=True)]
        lines.append(f"| {r['protocol']} | {r['features']} | {r['model']} | {', '.join(texts)} |")
    return [*lines, ""]


def difference_text(candidate: dict[str, Any]) -> str:
    """Another set's screened candidate: its paired difference to the own point and its standard error (none in a
    record from before they were kept)."""
    if "standard_error" not in candidate:
        return ""
    return f" ({candidate['difference']:+.4f} ± {candidate['standard_error']:.4f})"


def averaging_text(ema_decay: float) -> str:
    """The budget line's words for weight averaging: nothing without it."""
    return "" if not ema_decay else f"; weights averaged (EMA, decay {ema_decay:g} per step)"


def markdown(
    reproduction: Reproduction,
    meta: dict[str, Any],
    rows: list[dict[str, Any]],
    stage1: list[dict[str, Any]],
    records: list[dict[str, Any]],
    ci: bool = False,
) -> str:
    budget = meta["budget"]
    title = reproduction.prepared.definition.title
    table = f" — {meta['table']} of the paper" if meta["table"] else ""
    strides = ", ".join(f"{rows_} rows on `{view}`" for view, rows_ in meta["train_stride_rows"].items())
    if budget.get("resample_train") or budget.get("resample_final"):
        whose = "the deep models" if budget.get("resample_train") else "the deep models' final trainings"
        strides += f"; {whose} draw them from a fresh random phase per segment at each epoch"
    lines = [
        f"# {reproduction.config.dataset}{table}",
        "",
        title,
        "",
        f"- Protocols: {', '.join(meta['protocols'])}. Model selection and early stopping use validation data only;"
        " the test windows are evaluated once per trained model.",
        f"- Budget `{budget['name']}`{shared_tuning_text(budget.get('tuning_from'))}: stage 1 (window length)"
        f" {budget['seq_len_trials']} trials ×"
        f" {budget['seq_len_epochs']} epochs, stage 2 (hyper-parameters + lr) {budget['params_trials']} trials ×"
        f" {budget['params_epochs']} epochs per set (TPE, Hyperband, proxy split); training {budget['epochs']}"
        f" (+{budget['extend_epochs']}) epochs, early stop {budget['early_stopping']} on the validation"
        f" {MONITOR_TEXT[budget.get('monitor', 'val_loss')]}, batch {budget['batch_size']}"
        f"{clip_text(budget.get('grad_clip'))}{ensemble_text(budget.get('ensemble', 1))}"
        f"{averaging_text(budget.get('ema_decay', 0.0))}"
        f"{transfer_text(budget.get('transfer', False), budget.get('transfer_margin', 0.0))};"
        f" one training window every {budget['stride_seconds']:g} s ({strides}); test uses every window.",
        f"- Seeds: {meta['seeds']} training seed(s) per cell (0..{meta['seeds'] - 1}); tuning seed 0;"
        f" split seed {meta['split_seed']}.",
        f"- Data fingerprint `{meta['data_fingerprint'][:16]}`; written by surfclass {meta['surfclass_version']},"
        f" commit `{meta['commit']}`; {meta['machine']}.",
        f"- Steps computed at: {computed_at_text(meta['computed_at'])}.",
        f"- Time: {meta['seconds_total'] / 60:.1f} min in total ({meta['seconds_stage1'] / 60:.1f} min for"
        f" stage 1, {meta['seconds_cells'] / 60:.1f} min for the cells), the sum of the steps' times (wall time,"
        " or the sum of trial and epoch times where larger: a step resumed after a kill).",
        "",
    ]
    for protocol in meta["protocols"]:
        lines += [*protocol_section(reproduction, protocol, [r for r in rows if r["protocol"] == protocol], ci), ""]
    summary = goals(reproduction, rows)
    if summary:
        lines += ["## Against the paper (paper protocol)", ""]
        pairs = summary["best_per_set"]
        lines.append(
            f"- Best model per set ≥ the paper's best: {summary['sets_at_or_above_paper']} of {len(pairs)} sets"
            " with every deep model computed"
            + (": " + ", ".join(f"{s} {v['ours']:.4f} vs {v['paper']:.4f}" for s, v in pairs.items()) if pairs else "")
            + "."
        )
        means = summary["model_means"]
        lines.append(
            f"- Per-model mean ≥ the paper's: {summary['models_at_or_above_paper']} of {len(means)} models"
            " with every set computed"
            + (": " + ", ".join(f"{m} {v['ours']:.4f} vs {v['paper']:.4f}" for m, v in means.items()) if means else "")
            + "."
        )
        lines.append("")
    if stage1:
        lines += [
            "## Window lengths (stage 1)",
            "",
            "| protocol | model | view | tuned on | rows | seconds | default rows |",
        ]
        lines.append("|---|---|---|---|---|---|---|")
        for r in stage1:
            lines.append(
                f"| {r['protocol']}{fold_text(r.get('fold'))} | {r['model']} | {r['view']} | {r['features']} |"
                f" {r['seq_len']} | {r['seq_seconds']:.2f} | {r['default_seq_len']} |"
            )
        lines.append("")
    lines += screening_section(records)
    return "\n".join(lines)


def csv_text(rows: list[dict[str, Any]]) -> str:
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=CSV_FIELDS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        low, high = row["accuracy_interval"] or (None, None)
        writer.writerow(
            {**{k: v for k, v in row.items() if k != "accuracy_interval"}, "accuracy_low": low, "accuracy_high": high}
        )
    return text.getvalue()


def with_confusions(records: list[dict[str, Any]], workdir: str | Path | None) -> list[dict[str, Any]]:
    """The records with each run's test confusion matrix, read from its run folder where the record lacks it.

    Records written before they kept the matrix have it only in their run; imported from a table
    without their runs, they stay without it."""
    root = resolve_workdir(workdir)
    completed = []
    for record in records:
        runs = []
        for run in record["runs"]:
            metrics_path = root / run["run"] / "metrics.json"
            if "test_confusion" not in run and metrics_path.is_file():
                run = {**run, "test_confusion": read_json(metrics_path)["test"]["confusion"]}
            runs.append(run)
        completed.append({**record, "runs": runs})
    return completed


def plot_confusions(reproduction: Reproduction, records: list[dict[str, Any]], folder: Path) -> list[Path]:
    """Confusion matrix of the best model per set and protocol, chosen by validation accuracy.

    A set is skipped where that model's record has no matrix (see `with_confusions`)."""
    paths = []
    classes = reproduction.prepared.classes
    for protocol in PROTOCOL_TEXT:
        for features in reproduction.plan.sets:
            candidates = [r for r in records if r["protocol"] == protocol and r["features"] == features]
            if not candidates:
                continue
            best = max(candidates, key=lambda r: statistics.fmean(x["val_accuracy"] for x in r["runs"]))
            confusion = best["runs"][0].get("test_confusion")
            if confusion is None:
                continue
            path = folder / f"confusion-{protocol}-{features}.png"
            title = f"{reproduction.config.dataset} {features} {best['model']} ({protocol} protocol, seed 0)"
            plot_confusion(confusion, classes, path, title)
            paths.append(path)
    return paths


def plot_vs_paper(reproduction: Reproduction, rows: list[dict[str, Any]], path: Path) -> Path | None:
    """Our accuracy against the paper's, one point per cell and protocol."""
    reference = reproduction.reference
    compared = [r for r in rows if r["protocol"] in ("paper", "runs")]  # the paper reports these two protocols
    if reference is None or not any(reference.value(r["features"], r["model"]) is not None for r in compared):
        return None
    figure, axes = plt.subplots(figsize=(5.5, 5))
    for protocol, marker in (("paper", "o"), ("runs", "x")):
        points = [
            (reference.value(r["features"], r["model"]), r["accuracy_mean"], r["model"])
            for r in rows
            if r["protocol"] == protocol and reference.value(r["features"], r["model"]) is not None
        ]
        for model in dict.fromkeys(p[2] for p in points):
            xs = [p[0] for p in points if p[2] == model]
            ys = [p[1] for p in points if p[2] == model]
            axes.scatter(xs, ys, marker=marker, label=f"{MODEL_TITLES.get(model, model)} ({protocol})")
    low = min([0.5, *(r["accuracy_mean"] for r in rows)])
    axes.plot([low, 1], [low, 1], color="gray", linestyle="--", linewidth=1)
    axes.set_xlabel("paper accuracy")
    axes.set_ylabel("our test accuracy")
    axes.set_title(f"{reproduction.config.dataset}: ours vs the paper ({reproduction.config.budget.name} budget)")
    axes.legend(fontsize=7)
    save_figure(figure, path)
    return path


def write_report(reproduction: Reproduction, results_dir: str | Path, ci: bool = False) -> dict[str, Path]:
    """Write table.md/.csv/.json and the plots into `<results_dir>/<dataset>/`; returns their paths. With `ci`,
    table.md shows each cell's 95 % bootstrap interval over test chunks (the mean of its seeds' bounds)."""
    folder = Path(results_dir) / reproduction.config.dataset
    records = with_confusions(reproduction.cell_records(), reproduction.workdir)
    stage1 = reproduction.stage1_records()
    reference = reproduction.reference
    authors_best = reference.authors_best if reference else None
    rows = [
        summarise_cell(
            r,
            reference.value(r["features"], r["model"]) if reference and r["protocol"] == "paper" else None,
            authors_best if r["protocol"] == "paper" else None,
        )
        for r in records
    ]
    meta = header(reproduction, rows, records, stage1)
    paths = {"md": folder / "table.md", "csv": folder / "table.csv", "json": folder / "table.json"}
    write_text_atomic(paths["md"], markdown(reproduction, meta, rows, stage1, records, ci) + "\n")
    write_text_atomic(paths["csv"], csv_text(rows))
    write_json_atomic(
        paths["json"], {**meta, "cells": rows, "stage1": stage1, "goals": goals(reproduction, rows), "records": records}
    )
    for path in plot_confusions(reproduction, records, folder):
        paths[path.stem] = path
    vs_paper = plot_vs_paper(reproduction, rows, folder / "vs_paper.png")
    if vs_paper:
        paths["vs_paper"] = vs_paper
    return paths
