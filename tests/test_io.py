"""Atomic writes leave complete files with the mode the umask allows."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from surfclass.io import atomic_directory, replacing, write_json_atomic


def mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


@pytest.mark.parametrize(("umask", "file_mode", "folder_mode"), [(0o022, 0o644, 0o755), (0o077, 0o600, 0o700)])
def test_atomic_writes_get_the_mode_the_umask_allows(tmp_path: Path, umask: int, file_mode: int, folder_mode: int):
    previous = os.umask(umask)
    try:
        write_json_atomic(tmp_path / "a.json", {"x": 1})
        with atomic_directory(tmp_path / "folder") as staging:
            (staging / "inside.txt").write_text("x")
    finally:
        os.umask(previous)
    assert mode(tmp_path / "a.json") == file_mode and mode(tmp_path / "folder") == folder_mode
    assert (tmp_path / "folder" / "inside.txt").read_text() == "x"


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path: Path):
    target = tmp_path / "t.json"
    write_json_atomic(target, {"old": True})
    with pytest.raises(RuntimeError), replacing(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("killed")
    assert target.read_text() == '{\n  "old": true\n}\n' and sorted(p.name for p in tmp_path.iterdir()) == ["t.json"]
