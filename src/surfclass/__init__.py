"""surfclass: surface classification for wheeled robots from energy signals and IMU."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import TYPE_CHECKING

from surfclass.errors import DataError, SurfclassError

if TYPE_CHECKING:
    from surfclass.inference.bundle import Predictor

try:
    __version__ = version("surfclass")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0"


def load(path: str | Path) -> Predictor:
    """Rebuild the predictor of a trained bundle directory (imports PyTorch on first use)."""
    from surfclass.inference.bundle import load as load_bundle

    return load_bundle(path)


__all__ = ["DataError", "SurfclassError", "__version__", "load"]
