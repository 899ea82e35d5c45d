"""Where a reproduction step was computed: the source commit and the machine."""

from __future__ import annotations

import os
import platform
import subprocess
from collections import Counter
from pathlib import Path
from typing import Any

import torch

#: names the commit of a source tree that is not a git checkout (an exported archive, an unpacked sdist)
COMMIT_VARIABLE = "SURFCLASS_COMMIT"


def git_commit() -> str:
    """The source checkout's commit (with `+dirty` for uncommitted changes); outside a checkout the value of
    `$SURFCLASS_COMMIT` marked `+export`, else `unknown`."""
    folder = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short=10", "HEAD"], cwd=folder, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--", "."], cwd=folder.parent, capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        given = os.environ.get(COMMIT_VARIABLE, "").strip()
        return f"{given}+export" if given else "unknown"
    return f"{commit}+dirty" if dirty else commit


def machine() -> str:
    """The operating system, architecture, CPU count and torch build of this machine."""
    return f"{platform.system()} {platform.machine()}, {os.cpu_count()} CPUs, torch {torch.__version__}"


def stamp() -> dict[str, str]:
    """The provenance a step record keeps: this commit and machine."""
    return {"commit": git_commit(), "machine": machine()}


def computed_at(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """How many of `records` were computed at each (commit, machine), the most frequent first.

    Records written before they kept their provenance count under `None`."""
    counts = Counter((r.get("commit"), r.get("machine")) for r in records)
    return [{"commit": c, "machine": m, "steps": n} for (c, m), n in counts.most_common()]
