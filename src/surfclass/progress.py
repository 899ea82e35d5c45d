"""Progress bars on standard error (hidden when not wanted, e.g. for --json or in tests)."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import TypeVar

from rich.console import Console
from rich.progress import track as rich_track

T = TypeVar("T")
STDERR = Console(stderr=True)


def track(items: Iterable[T], description: str, total: int | None = None, enabled: bool = True) -> Iterator[T]:
    """Iterate `items` with a progress bar on stderr when `enabled`."""
    yield from rich_track(
        items, description=description, total=total, console=STDERR, disable=not enabled, transient=True
    )
