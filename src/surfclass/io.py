"""Atomic file writes, content hashes and reading JSON/YAML files."""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import yaml

from surfclass.errors import ConfigError, DataError


def sha256_file(path: Path, chunk_size: int = 1 << 20) -> str:
    """Hex sha256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        while block := handle.read(chunk_size):
            digest.update(block)
    return digest.hexdigest()


def sha256_json(obj: Any) -> str:
    """Hex sha256 of an object's canonical JSON text."""
    return hashlib.sha256(json.dumps(obj, sort_keys=True).encode()).hexdigest()


def current_umask() -> int:
    """The process's umask (read by setting it and putting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def as_umask_allows(path: Path | str, directory: bool = False) -> None:
    """Give a temporary file (0600) or folder (0700) the mode a plain `open` or `mkdir` would have given it
    (0644 / 0755 under umask 022), so that what one user writes another may read as the umask allows."""
    os.chmod(path, (0o777 if directory else 0o666) & ~current_umask())


@contextmanager
def replacing(path: Path, suffix: str = "") -> Iterator[Path]:
    """Yield a temporary path beside `path` to write; on success it is renamed onto `path`, else removed.
    The file gets the mode the umask allows (`as_umask_allows`), not the temporary file's 0600."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    as_umask_allows(tmp)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_text_atomic(path: Path, text: str) -> None:
    """Write text to a temporary file beside `path`, then rename it into place."""
    with replacing(path) as tmp:
        tmp.write_text(text)


def write_json_atomic(path: Path, obj: Any) -> None:
    """Write JSON to a temporary file beside `path`, then rename it into place."""
    write_text_atomic(path, json.dumps(obj, indent=2) + "\n")


def save_tensors_atomic(path: Path, tensors: dict[str, Any]) -> None:
    """Write PyTorch tensors as safetensors (never pickle), atomically."""
    from safetensors.torch import save_file

    with replacing(path) as tmp:
        save_file({k: v.detach().cpu().contiguous() for k, v in tensors.items()}, str(tmp))


def not_utf8(exc: UnicodeDecodeError, line: int | None = None) -> str:
    """The problem text of a file that is not UTF-8, from the decoding error (and the line, if known)."""
    where = f" on line {line}" if line is not None else ""
    return f"is not UTF-8 text (byte 0x{exc.object[exc.start]:02x}{where} is not valid UTF-8); save it as UTF-8"


def read_utf8(path: Path) -> str:
    """A text file's contents as UTF-8; other bytes are a DataError naming the file and line (OSError passes)."""
    data = path.read_bytes()
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DataError(not_utf8(exc, data[: exc.start].count(b"\n") + 1), file=path) from None


def read_json(path: Path) -> Any:
    return json.loads(read_utf8(path))


def read_mapping(path: Path, kind: str, shape: str) -> dict[str, Any]:
    """A YAML/JSON file holding one mapping; a file that cannot be read, or holds something else, is a
    ConfigError: `cannot read <kind> file <path>: ...` or `<path>: <shape>`; one that is not UTF-8 a DataError."""
    try:
        raw = yaml.safe_load(read_utf8(path))
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"cannot read {kind} file {path}: {exc}") from None
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: {shape}")
    return raw


#: a staging folder whose name holds no process id (an older surfclass wrote it) is stale after this long
STALE_AFTER_S = 3600.0


@contextmanager
def atomic_directory(target: Path) -> Iterator[Path]:
    """Yield a fresh temporary folder; on success it replaces `target` whole, on failure it is removed.

    The temporary folders beside `target` are named `.<target>.<pid>.<random>` (`.<target>.old.<pid>.<random>`
    for the one being replaced), so that `remove_stale_staging` can tell those of a killed process.
    """
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.{os.getpid()}.", dir=target.parent))
    as_umask_allows(staging, directory=True)
    try:
        yield staging
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    retired = None
    if target.exists():
        retired = Path(tempfile.mkdtemp(prefix=f".{target.name}.old.{os.getpid()}.", dir=target.parent))
        os.replace(target, retired / "content")
    os.replace(staging, target)
    if retired is not None:
        shutil.rmtree(retired, ignore_errors=True)


def remove_stale_staging(target: Path) -> list[Path]:
    """Remove the temporary folders of `atomic_directory(target)` that no live process is writing.

    Stale: its name holds the id of a process that is no longer running (on this machine), or it holds
    none and was not modified for `STALE_AFTER_S`. Returns the folders removed.
    """
    if not target.parent.is_dir():
        return []
    # `.<name>.[old.][<pid>.]<8 characters of tempfile's random names>`
    pattern = re.compile(rf"\.{re.escape(target.name)}\.(?:old\.)?(?:(\d+)\.)?[a-z0-9_]{{8}}")
    removed = []
    for entry in target.parent.iterdir():
        match = pattern.fullmatch(entry.name)
        if match is None or entry.is_symlink() or not entry.is_dir():
            continue
        if match[1] is not None and os.name == "posix":
            stale = not process_alive(int(match[1]))
        else:
            stale = time.time() - entry.stat().st_mtime > STALE_AFTER_S
        if stale:
            shutil.rmtree(entry, ignore_errors=True)
            removed.append(entry)
    return removed


def process_alive(pid: int) -> bool:
    """Whether a process with this id runs on this machine (POSIX: signal 0 tests without signalling)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OverflowError:
        return False  # no process has such an id
    except OSError:
        return True  # it runs under another user (EPERM), or we cannot tell: keep its folder
    return True
