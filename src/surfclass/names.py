"""Names that become path components (datasets, feature sets, views, models, runs …) are checked here."""

from __future__ import annotations

from surfclass.errors import ConfigError

MAX_LENGTH = 100


def check_name(kind: str, value: str) -> str:
    """Return `value` if it is safe as one file or folder name; else a ConfigError naming `kind` and `value`.

    Refused: a non-string or empty name, `.` and `..`, path separators (`/`, `\\`, so absolute paths
    too), NUL and other control characters, a leading `-` (read as an option) and names longer than
    `MAX_LENGTH` characters.
    """
    if not isinstance(value, str) or not value:
        raise ConfigError(f"{kind} name {value!r} must be a non-empty string")
    problem = None
    if value in (".", ".."):
        problem = "may not be '.' or '..'"
    elif "/" in value or "\\" in value:
        separator = "/" if "/" in value else "\\"
        problem = f"may not contain {separator!r} (it names one file or folder, not a path)"
    elif any(ord(c) < 32 or ord(c) == 127 for c in value):
        problem = "may not contain NUL or other control characters"
    elif value.startswith("-"):
        problem = "may not start with '-'"
    elif len(value) > MAX_LENGTH:
        problem = f"may have at most {MAX_LENGTH} characters (it has {len(value)})"
    if problem is not None:
        raise ConfigError(f"{kind} name {value!r} {problem}")
    return value
