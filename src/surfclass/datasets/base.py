"""The loader contract and the input checks every loader shares."""

from __future__ import annotations

import csv
import errno
import gzip
import re
import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from surfclass.datasets.definition import DatasetDefinition
from surfclass.errors import ConfigError, DataError, shown
from surfclass.features.plan import InputPlan
from surfclass.features.rates import RATE_FACTOR, median_step, rate_matches, rate_text
from surfclass.io import not_utf8

#: pandas' message for a record with too many fields
TOO_MANY_FIELDS = re.compile(r"Expected (?P<expected>\d+) fields in line (?P<line>\d+), saw \d+")

SPECIAL_FILES = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISSOCK, "a socket"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
)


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

    def input_plan(
        self, definition: DatasetDefinition, view: str, features: tuple[str, ...], options: dict[str, Any]
    ) -> InputPlan:
        """How `features` of `view` are computed from raw input streams, as `load_run` computes them with
        prepare `options`: the streams, their raw channels and the derivations; ConfigError if it cannot be."""
        raise ConfigError(
            f"{definition.name}: loader {definition.loader!r} declares no input plan; its bundles cannot be "
            "streamed or predicted from raw channels"
        )


def require_regular_file(path: Path, run: str | None = None, missing: str = "file is missing") -> None:
    """DataError unless `path` is a regular file (or a symbolic link to one).

    Checked before a file is opened or hashed: opening a FIFO would block, and a folder, a dangling
    link or a link loop named like a data file would otherwise end in a traceback.
    """
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        if not path.is_symlink():
            raise DataError(missing, file=path, run=run) from None
        what = "a dangling symbolic link"
    except OSError as exc:
        if exc.errno != errno.ELOOP:
            raise DataError(f"cannot be read ({exc.strerror or exc})", file=path, run=run) from None
        what = "a symbolic-link loop"
    else:
        if stat.S_ISREG(mode):
            return
        what = next((kind for test, kind in SPECIAL_FILES if test(mode)), "a special file")
    raise DataError(f"not a regular file ({what}); only regular files are read", file=path, run=run)


def read_csv(path: Path, run: str | None, **kwargs: Any) -> pd.DataFrame:
    """pandas.read_csv with failures reported as DataError naming the file and run.

    A header that names a column twice, and a row with more fields than the header, are errors too
    (pandas would rename the second column `name.1`, or silently take the extra field of a longer
    first row as the index and shift every column).
    """
    sep = kwargs.get("sep", ",")
    try:
        header = pd.read_csv(path, sep=sep, header=None, nrows=1, dtype=str, keep_default_na=False).iloc[0].tolist()
        frame = pd.read_csv(path, **kwargs)
    except FileNotFoundError:
        raise DataError("file is missing", file=path, run=run) from None
    except pd.errors.EmptyDataError:
        raise DataError("file is empty (no header, no rows)", file=path, run=run) from None
    except UnicodeDecodeError as exc:
        raise DataError(not_utf8(exc), file=path, run=run) from None
    except pd.errors.ParserError as exc:
        fields = TOO_MANY_FIELDS.search(str(exc))
        if fields is None:
            raise DataError(f"cannot be parsed as CSV ({exc})", file=path, run=run) from None
        raise too_many_fields(path, run, sep, int(fields["expected"]), int(fields["line"])) from None
    except (OSError, EOFError) as exc:
        raise DataError(f"cannot be parsed as CSV ({exc})", file=path, run=run) from None
    for index, name in enumerate(header):
        if name and name in header[:index]:
            raise DataError(
                f"the header names this column twice (fields {header.index(name) + 1} and {index + 1})",
                file=path,
                run=run,
                column=name,
            )
    if "index_col" not in kwargs and not isinstance(frame.index, pd.RangeIndex):
        raise too_many_fields(path, run, sep, len(header), 2)
    return frame


def too_many_fields(path: Path, run: str | None, sep: str, fields: int, line: int) -> DataError:
    """The error for a record with more than `fields` fields, which pandas reported on `line`.

    The file is read again for the record's own line (pandas counts a quoted line break as none) and
    its row (rows count from 0 after the header, blank lines skipped, as in every other error).
    """
    found = long_record(path, sep, fields)
    line, row = found if found is not None else (line, None)
    return DataError(
        f"line {line} of the file (counting from 1, the header is line 1) has more fields than the {fields} "
        "of the header",
        file=path,
        run=run,
        row=row,
    )


def long_record(path: Path, sep: str, fields: int) -> tuple[int, int] | None:
    """(line, row) of the first record after the header with more than `fields` fields; None if not found
    (or `sep` is not one character)."""
    if len(sep) != 1:
        return None
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt", newline="", encoding="utf-8", errors="replace") as handle:
        reader = csv.reader(handle, delimiter=sep)
        next(reader, None)
        for row, record in enumerate(record for record in reader if record):
            if len(record) > fields:
                return reader.line_num, row
    return None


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


def check_rate(
    time: NDArray,
    rate: float,
    declared: str,
    *,
    file: Path,
    run: str,
    column: str,
    low: float = 1 / RATE_FACTOR,
    high: float = RATE_FACTOR,
    tolerance: str | None = None,
) -> None:
    """DataError unless the median step of `time` (s) gives a rate within `low`..`high` times `rate` (Hz).

    Catches timestamps in the wrong unit (ms read as s gives a rate 1000 times too low). `declared`
    says where `rate` comes from; fewer than two samples have no rate and pass.
    """
    step = median_step(time)
    if rate_matches(step, rate, low, high):
        return
    raise DataError(
        f"{rate_text(step)} does not match the stream rate {rate:.4g} Hz {declared} "
        f"(tolerance {tolerance or f'{low:g} to {high:g} times'})",
        file=file,
        run=run,
        column=column,
    )


def check_view_rate(
    time: NDArray,
    definition: DatasetDefinition,
    view: str,
    *,
    file: Path,
    run: str,
    column: str = "time",
    low: float = 1 / RATE_FACTOR,
    high: float = RATE_FACTOR,
) -> None:
    """`check_rate` against the rate the dataset definition declares for `view`."""
    declared = f"declared for view {view!r} of dataset {definition.name!r}"
    check_rate(time, definition.views[view].rate, declared, file=file, run=run, column=column, low=low, high=high)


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
                f"non-numeric value {shown(frame[column].iloc[row])}", file=file, run=run, column=column, row=row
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
            f"time {problem} ({shown(time[row - 1])} then {shown(time[row])}); timestamps must increase",
            file=file,
            run=run,
            column=time_column,
            row=row,
        )
    return pd.DataFrame(out)
