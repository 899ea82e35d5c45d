"""Shared fixtures: the real datasets (from $SURFCLASS_DATA or ../shared/datasets) prepared once per session."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from surfclass.datasets.store import PreparedDataset, prepare

REPO = Path(__file__).resolve().parents[1]


def real_data_root() -> Path | None:
    candidates = [os.environ.get("SURFCLASS_DATA"), REPO.parent / "shared" / "datasets"]
    for candidate in candidates:
        if candidate and (Path(candidate) / "borealtc").is_dir():
            return Path(candidate)
    return None


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark every test that reads the real datasets (it uses `data_root`, directly or through a fixture) as
    `realdata`, so `pytest -m "not realdata"` is the fast loop."""
    for item in items:
        if "data_root" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.realdata)


@pytest.fixture(scope="session")
def data_root() -> Path:
    root = real_data_root()
    if root is None:
        message = "real datasets not found: set SURFCLASS_DATA to the folder holding borealtc/ and kedzierski/"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    return root


@pytest.fixture(scope="session")
def real_workdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("work")


@pytest.fixture(scope="session")
def borealtc(data_root: Path, real_workdir: Path) -> PreparedDataset:
    result = prepare("borealtc", source=data_root / "borealtc", workdir=real_workdir, progress=False)
    return PreparedDataset(result.path)


@pytest.fixture(scope="session")
def kedzierski_4w(data_root: Path, real_workdir: Path) -> PreparedDataset:
    result = prepare("kedzierski-4w", source=data_root / "kedzierski", workdir=real_workdir, progress=False)
    return PreparedDataset(result.path)


@pytest.fixture(scope="session")
def kedzierski_6w(data_root: Path, real_workdir: Path) -> PreparedDataset:
    result = prepare("kedzierski-6w", source=data_root / "kedzierski", workdir=real_workdir, progress=False)
    return PreparedDataset(result.path)
