"""The loader contract and the input checks every loader shares."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import pandas as pd

from surfclass.datasets.definition import DatasetDefinition
from surfclass.errors import DataError


@dataclass
class RunSource:
    """One recorded run: its label and the files of its streams (present or missing)."""

    name: str
    label: str
    files: dict[str, Path]
    missing: dict[str, Path] = field(default_factory=dict)


class Loader(Protocol):
    """Turns a source folder into runs, and each run into one table per view."""

    def discover(self, definition: DatasetDefinition, source: Path) -> list[RunSource]:
        """List the runs and their files; raise DataError on a malformed layout."""
        ...

    def index_files(self, definition: DatasetDefinition, source: Path) -> list[Path]:
        """Files besides the runs' own that the layout depends on (e.g. a labels file)."""
        ...

    def load_run(
        self, definition: DatasetDefinition, run: RunSource, options: dict[str, Any]
    ) -> dict[str, pd.DataFrame]:
        """Tables of one run by view name (`time` first, then channels); omit views it cannot feed."""
        ...


def read_csv(path: Path, run: str | None, **kwargs: Any) -> pd.DataFrame:
    """pandas.read_csv with failures reported as DataError naming the file and run."""
    try:
        return pd.read_csv(path, **kwargs)
    except FileNotFoundError:
        raise DataError("file is missing", file=path, run=run) from None
    except pd.errors.EmptyDataError:
        raise DataError("file is empty (no header, no rows)", file=path, run=run) from None
    except (pd.errors.ParserError, UnicodeDecodeError, OSError, EOFError) as exc:
        raise DataError(f"cannot be parsed as CSV ({exc})", file=path, run=run) from None


def require_columns(frame: pd.DataFrame, columns: list[str], *, file: Path, run: str | None) -> None:
    """DataError naming the first missing column (and listing all missing and found ones)."""
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise DataError(
            f"missing column(s) {', '.join(map(repr, missing))}; found {', '.join(map(str, frame.columns))}",
            file=file,
            run=run,
            column=missing[0],
        )


def check_table(
    frame: pd.DataFrame,
    *,
    file: Path,
    run: str,
    columns: list[str],
    time_column: str,
    repeated_times: bool = False,
) -> pd.DataFrame:
    """Check a run's table and return its required columns as float64.

    Rejects missing columns, non-numeric cells, NaN or infinite values, an empty table and
    timestamps that go backwards; repeated timestamps are rejected unless `repeated_times`.
    """
    require_columns(frame, [time_column, *columns], file=file, run=run)
    if len(frame) == 0:
        raise DataError("run has no rows", file=file, run=run)
    out = {}
    for column in [time_column, *columns]:
        values = pd.to_numeric(frame[column], errors="coerce").to_numpy(dtype=np.float64)
        bad_text = np.isnan(values) & frame[column].notna().to_numpy()
        if bad_text.any():
            row = int(np.flatnonzero(bad_text)[0])
            raise DataError(
                f"non-numeric value {frame[column].iloc[row]!r}", file=file, run=run, column=column, row=row
            )
        not_finite = ~np.isfinite(values)
        if not_finite.any():
            row = int(np.flatnonzero(not_finite)[0])
            kind = "NaN (empty cell)" if np.isnan(values[row]) else "an infinite value"
            raise DataError(f"contains {kind}", file=file, run=run, column=column, row=row)
        out[column] = values
    time = out[time_column]
    with np.errstate(over="ignore"):
        step = np.diff(time)
    backwards = step < 0 if repeated_times else step <= 0
    if backwards.any():
        row = int(np.flatnonzero(backwards)[0]) + 1
        problem = "goes backwards" if step[row - 1] < 0 else "repeats the previous timestamp"
        raise DataError(
            f"time {problem} ({time[row - 1]!r} then {time[row]!r}); timestamps must increase",
            file=file,
            run=run,
            column=time_column,
            row=row,
        )
    return pd.DataFrame(out)
