"""Errors that carry enough context (file, run, column, row) to fix the input."""

from __future__ import annotations

import numbers
from pathlib import Path


def shown(value: object) -> str:
    """A value as an error message shows it: numbers (numpy's too) as plain numbers, text quoted.

    `repr` of a numpy scalar reads `np.float64(1.5)`; this gives `1.5` (and `'text'` for strings).
    """
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        return repr(float(value))
    if isinstance(value, str):
        return repr(str(value))
    return repr(value)


class SurfclassError(Exception):
    """Base class for errors reported to the user without a traceback."""


class DataError(SurfclassError):
    """Bad input data: names the file, run, column and row where the problem is."""

    def __init__(
        self,
        problem: str,
        *,
        file: str | Path | None = None,
        run: str | None = None,
        column: str | None = None,
        row: int | None = None,
    ) -> None:
        self.problem = problem
        self.file = str(file) if file is not None else None
        self.run = run
        self.column = column
        self.row = row
        super().__init__(self._format())

    def _format(self) -> str:
        where = []
        if self.file is not None:
            where.append(f"file {self.file}")
        if self.run is not None:
            where.append(f"run {self.run!r}")
        if self.column is not None:
            where.append(f"column {self.column!r}")
        if self.row is not None:
            where.append(f"row {self.row}")
        return f"{', '.join(where)}: {self.problem}" if where else self.problem


class ConfigError(SurfclassError):
    """A wrong argument, setting or configuration key."""
