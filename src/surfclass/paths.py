"""Where datasets are read from and where prepared data and runs are written."""

from __future__ import annotations

import os
from pathlib import Path

from surfclass.errors import ConfigError
from surfclass.names import check_name

DATA_ENV = "SURFCLASS_DATA"
WORKDIR_ENV = "SURFCLASS_WORKDIR"


def resolve_workdir(workdir: str | Path | None = None) -> Path:
    """The work directory: the argument, else `$SURFCLASS_WORKDIR`, else `./surfclass-work`."""
    if workdir is not None:
        return Path(workdir)
    return Path(os.environ.get(WORKDIR_ENV, "surfclass-work"))


def resolve_source(folder: str, source: str | Path | None = None) -> Path:
    """A dataset's source folder: the argument, else `$SURFCLASS_DATA/<folder>`."""
    if source is not None:
        path = Path(source)
    elif os.environ.get(DATA_ENV):
        path = Path(os.environ[DATA_ENV]) / folder
    else:
        raise ConfigError(
            f"no source folder given for dataset folder {folder!r}: pass --source DIR "
            f"or set ${DATA_ENV} to the folder that contains {folder}/"
        )
    if not path.is_dir():
        raise ConfigError(f"source folder {path} does not exist or is not a folder")
    return path


def prepared_dir(workdir: Path, dataset: str) -> Path:
    """Folder of one prepared dataset inside a work directory (the name is checked: see `check_name`)."""
    return workdir / "prepared" / check_name("dataset", dataset)
