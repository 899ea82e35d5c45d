"""surfclass: surface classification for wheeled robots from energy signals and IMU."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("surfclass")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0"

from surfclass.errors import DataError, SurfclassError

__all__ = ["DataError", "SurfclassError", "__version__"]
