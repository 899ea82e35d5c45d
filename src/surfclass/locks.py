"""Exclusive locks on work-directory items (a run, a study), so two processes never write one at once.

A lock is an advisory `flock` on a small file that holds the holder's process id. The kernel drops it
when the process ends, however it ends, so a killed process leaves no stale lock behind. Where
`fcntl` is missing (Windows) nothing is locked.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from surfclass.errors import ConfigError

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None  # type: ignore[assignment]

#: the lock file inside a locked folder (a run directory)
LOCK_FILE = ".lock"
#: the folder of a work directory holding the locks of what has no folder of its own while it is written
#: (a prepared dataset, replaced whole)
LOCKS_DIR = ".locks"


def holder(path: Path) -> int | None:
    """The process id written in a lock file, or None when it holds none (or cannot be read)."""
    try:
        return int(path.read_text().strip())
    except (OSError, ValueError):
        return None


@contextmanager
def exclusive(path: Path, busy: str | None = None, advice: str = "") -> Iterator[None]:
    """Hold an exclusive lock on the file `path` while the block runs, refusing at once when another holds it.

    The refusal is a ConfigError `<busy> by another process (pid N); <advice>`, e.g. busy "run X is being
    trained" and advice "wait for it or use another work directory". Without `busy` it waits for the holder
    to let go instead (for short steps that must not run twice at once, such as creating a database's
    tables). The lock file is left in place: removing it would let a third process lock a new file while the
    second still holds the old one.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    if fcntl is None:  # pragma: no cover - not POSIX
        yield
        return
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX if busy is None else fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            pid = holder(path)
            shown = "unknown" if pid is None else pid
            raise ConfigError(f"{busy} by another process (pid {shown}); {advice}") from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        os.close(fd)  # closing the only descriptor of the file releases the lock
