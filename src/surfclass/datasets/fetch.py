"""Download a registered dataset from its public home into `<dest>/<folder>/`, the `--source` of `prepare`.

What to download is data: the `fetch:` section of the dataset's YAML definition.

    method: files | manual
    home: URL            where to get the data by hand (named in every error)
    layout: text         what the source folder holds (named in errors)
    ref: text            optional; fills `{ref}` in `url`, `lfs_url` and `unpack`
    url: template        URL of each file: `{name}` is the file's entry name, `{ref}` the ref
    lfs_url: template    optional: where Git LFS objects are served; a download that turns out to be an
                         LFS pointer is fetched from here and checked against the pointer's sha256 and size
    checksums: URL       optional: a Zenodo record API URL (`https://zenodo.org/api/records/<id>`); its
                         `files` list (key, size, checksum "md5:…") fills in what a file entry lacks
    instructions: text   method manual: how to get the data by hand; `{home}`, `{target}`, `{name}` filled in
    note: text           free text for readers of the YAML
    files:               list of entries {name, url?, size?, sha256?, md5?, optional?, unpack?, note?}:
      name               relative POSIX path inside the source folder (of the archive inside dest, if unpack)
      url                this file's URL, instead of the `url` template
      size, sha256, md5  what the download must match, where known
      optional           true: a file the server does not have (HTTP 404, LFS object not served) is
                         reported as missing instead of failing the fetch
      unpack             the file is a .zip or .tar.gz archive kept at `<dest>/<name>`: its members under this
                         prefix ("" for all) are extracted into the source folder with the prefix removed

Steps: (1) with `checksums`, the record's file list is read first (the Zenodo API publishes md5 and size);
(2) per file, a present file whose known checksum matches is skipped; otherwise the file is streamed to a
temporary `.part` file beside its target, hashed on the way, checked against the known size, sha256 and md5,
and renamed into place: a failed check deletes the download and raises an error naming the file, expected
and actual values; (3) archives are unpacked (again on every fetch) after every member name was checked:
absolute paths, `..` parts and links are refused (zip-slip). No network (refused, DNS failure, timeout)
gives one ConfigError that says where to download the data by hand and how to point `--source` at it.
`base_url` (or `$SURFCLASS_FETCH_BASE_URL`) replaces the scheme and host of every URL, for mirrors and tests.

The HTTP transport is pooch's `HTTPDownloader` (requests underneath: redirects, proxies from the environment,
`TIMEOUT_S` per connection attempt and per read, the surfclass User-Agent), for the files and the Zenodo
listing alike. pooch's cache, registry and processors are not used; surfclass adds what they lack: the size
cap and hashing on the way (`CappedWriter`, the file-like object pooch writes into), the atomic install after
verification, Git LFS pointers, Zenodo checksums, archive unpacking with a size budget and link refusal, the
rich progress bar (`PoochBar`, pooch's progress bar protocol), `rebase` and the one-line errors that say what
to do, into which requests' exceptions are translated.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import re
import stat
import tarfile
import tempfile
import zipfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path, PurePosixPath
from typing import IO, Any
from urllib.parse import urlsplit, urlunsplit

import pooch
import requests
from rich.progress import BarColumn, DownloadColumn, Progress, TaskID, TextColumn, TransferSpeedColumn

from surfclass import __version__
from surfclass.datasets import get_dataset
from surfclass.datasets.definition import DatasetDefinition
from surfclass.errors import ConfigError, DataError
from surfclass.io import as_umask_allows, replacing
from surfclass.paths import DATA_ENV
from surfclass.progress import STDERR

BASE_URL_ENV = "SURFCLASS_FETCH_BASE_URL"
DEFAULT_DEST = "surfclass-data"
TIMEOUT_S = 30.0  # per connection attempt and per read
#: identity: the bytes sent are the file's bytes (no gzip), as its size and the Content-Length say
HEADERS = {"User-Agent": f"surfclass/{__version__}", "Accept-Encoding": "identity"}
CHUNK_BYTES = 1 << 20
#: the most bytes written for a download whose size is not known beforehand
MAX_UNKNOWN_DOWNLOAD_BYTES = 16 << 30
#: an archive may unpack to at most this many times its own size (plus `UNPACK_SLACK_BYTES`): a zip bomb stops
UNPACK_RATIO = 200
UNPACK_SLACK_BYTES = 64 << 20
LFS_POINTER = b"version https://git-lfs.github.com/spec/"
LFS_POINTER_MAX_BYTES = 1024
ARCHIVE_SUFFIXES = (".zip", ".tar.gz", ".tgz")
METHODS = ("files", "manual")
SECTION_KEYS = {"method", "home", "layout", "ref", "url", "lfs_url", "checksums", "instructions", "note", "files"}
ENTRY_KEYS = {"name", "url", "size", "sha256", "md5", "optional", "unpack", "note"}


@dataclass(frozen=True)
class Digest:
    """Size and hashes of a file; None where unknown."""

    size: int | None = None
    sha256: str | None = None
    md5: str | None = None

    @property
    def known(self) -> bool:
        """Whether a hash is known, so that a present file can be trusted without downloading it again."""
        return self.sha256 is not None or self.md5 is not None

    def mismatch(self, actual: Digest) -> str | None:
        """What differs between this expectation and `actual` (None when nothing known differs)."""
        for key in ("size", "sha256", "md5"):
            want, got = getattr(self, key), getattr(actual, key)
            if want is not None and want != got:
                return f"{key} mismatch: expected {want}, got {got}"
        return None

    def fill(self, other: Digest) -> Digest:
        """This digest with its unknown values taken from `other`."""
        return Digest(
            size=self.size if self.size is not None else other.size,
            sha256=self.sha256 or other.sha256,
            md5=self.md5 or other.md5,
        )


@dataclass(frozen=True)
class FileEntry:
    """One file of a fetch plan."""

    name: str
    url: str
    expected: Digest
    optional: bool = False
    unpack: str | None = None  # member prefix of an archive; None: not an archive


@dataclass(frozen=True)
class FetchPlan:
    """A dataset's `fetch:` section, resolved for one destination folder."""

    dataset: str
    method: str
    dest: Path
    target: Path  # <dest>/<folder>: the source folder of `prepare`
    home: str
    layout: str
    ref: str
    files: tuple[FileEntry, ...]
    lfs_url: str | None
    checksums: str | None
    instructions: str

    def path(self, entry: FileEntry) -> Path:
        """Where an entry is stored: archives in dest, other files in the source folder."""
        return (self.dest if entry.unpack is not None else self.target) / entry.name

    def by_hand(self) -> str:
        """How to get the data without this command."""
        layout = f" ({self.layout})" if self.layout else ""
        return (
            f"download it by hand from {self.home} into {self.target}{layout} "
            f"and run `surfclass prepare {self.dataset} --source {self.target}`"
        )


@dataclass
class FetchResult:
    """Outcome of a fetch: the source folder for `prepare` and what is in it."""

    source: Path
    #: where the download folder came from: "argument", "$SURFCLASS_DATA" or "default"
    dest_from: str = "argument"
    files: list[str] = field(default_factory=list)  # files of the source folder written or verified now
    downloaded_bytes: int = 0
    skipped: list[str] = field(default_factory=list)  # entries already present with a matching checksum
    missing: list[str] = field(default_factory=list)  # optional entries the server does not have

    def to_dict(self) -> dict[str, Any]:
        return {
            "source": str(self.source),
            "dest_from": self.dest_from,
            "files": self.files,
            "downloaded_bytes": self.downloaded_bytes,
            "skipped": self.skipped,
            "missing": self.missing,
        }


class NotOnServer(ConfigError):
    """The server has no such file (HTTP 404 or 410, or an LFS object it does not serve)."""


def resolve_dest(dest: str | Path | None = None) -> tuple[Path, str]:
    """Download folder: the argument, else `$SURFCLASS_DATA` (so `prepare` finds the data), else `./surfclass-data`;
    and which of them it is (`FetchResult.dest_from`), so that a download into `$SURFCLASS_DATA` is said."""
    if dest is not None:
        return Path(dest), "argument"
    if os.environ.get(DATA_ENV):
        return Path(os.environ[DATA_ENV]), f"${DATA_ENV}"
    return Path(DEFAULT_DEST), "default"


def member_path(name: str) -> PurePosixPath | None:
    """A safe relative path for an archive member or file entry name; None when it is absolute or has `..`."""
    text = name.replace("\\", "/")
    path = PurePosixPath(text)
    if text.startswith("/") or re.match(r"^[A-Za-z]:", text) or ".." in path.parts:
        return None
    return path


def fetch_plan(definition: DatasetDefinition, dest: Path) -> FetchPlan:
    """Validate a definition's `fetch:` section and resolve it for `dest`."""
    origin = f"dataset {definition.name!r}, fetch section"
    section = definition.fetch
    if not section:
        raise ConfigError(f"dataset {definition.name!r} has no fetch section: it cannot be downloaded by surfclass")
    unknown = set(section) - SECTION_KEYS
    if unknown:
        raise ConfigError(f"{origin}: unknown key(s) {', '.join(sorted(unknown))}")
    method = section.get("method", "files")
    if method not in METHODS:
        raise ConfigError(f"{origin}: method must be one of {', '.join(METHODS)}, not {method!r}")
    ref = str(section.get("ref", ""))
    template = section.get("url")
    files = []
    for raw in section.get("files") or []:
        if not isinstance(raw, dict) or "name" not in raw or set(raw) - ENTRY_KEYS:
            keys = ", ".join(sorted(ENTRY_KEYS))
            raise ConfigError(f"{origin}: file entry {raw!r} needs a name and may only have keys {keys}")
        name = str(raw["name"])
        if member_path(name) is None:
            raise ConfigError(f"{origin}: file name {name!r} must be a relative path without '..'")
        url = raw.get("url", template)
        if not url:
            raise ConfigError(f"{origin}: file {name!r} has no url and the section no url template")
        unpack = raw.get("unpack")
        if unpack is not None and not name.endswith(ARCHIVE_SUFFIXES):
            raise ConfigError(f"{origin}: file {name!r} is to be unpacked but is not a {'/'.join(ARCHIVE_SUFFIXES)}")
        files.append(
            FileEntry(
                name=name,
                url=str(url).format(name=name, ref=ref),
                expected=Digest(
                    size=int(raw["size"]) if "size" in raw else None,
                    sha256=str(raw["sha256"]).lower() if "sha256" in raw else None,
                    md5=str(raw["md5"]).lower() if "md5" in raw else None,
                ),
                optional=bool(raw.get("optional", False)),
                unpack=None if unpack is None else str(unpack).format(ref=ref),
            )
        )
    if method == "files" and not files:
        raise ConfigError(f"{origin}: method files lists no files")
    lfs_url = section.get("lfs_url")
    return FetchPlan(
        dataset=definition.name,
        method=method,
        dest=dest,
        target=dest / definition.folder,
        home=str(section.get("home") or definition.home),
        layout=str(section.get("layout", "")),
        ref=ref,
        files=tuple(files),
        lfs_url=str(lfs_url) if lfs_url else None,
        checksums=section.get("checksums"),
        instructions=str(section.get("instructions", "")),
    )


def rebase(url: str, base_url: str | None) -> str:
    """`url` with its scheme and host (and a path prefix, if given) taken from `base_url`."""
    if not base_url:
        return url
    parts, base = urlsplit(url), urlsplit(base_url)
    return urlunsplit((base.scheme, base.netloc, base.path.rstrip("/") + parts.path, parts.query, ""))


def hash_file(path: Path) -> Digest:
    """Size, sha256 and md5 of a file."""
    sha256, md5 = hashlib.sha256(), hashlib.md5(usedforsecurity=False)
    with open(path, "rb") as handle:
        while block := handle.read(CHUNK_BYTES):
            sha256.update(block)
            md5.update(block)
    return Digest(size=path.stat().st_size, sha256=sha256.hexdigest(), md5=md5.hexdigest())


def read_lfs_pointer(path: Path) -> Digest | None:
    """The object a Git LFS pointer file names (sha256 and size); None when `path` is no pointer."""
    if path.stat().st_size > LFS_POINTER_MAX_BYTES:
        return None
    text = path.read_bytes()
    if not text.startswith(LFS_POINTER):
        return None
    fields = dict(line.split(" ", 1) for line in text.decode("utf-8", "replace").splitlines() if " " in line)
    oid, size = fields.get("oid", ""), fields.get("size", "")
    if not oid.startswith("sha256:") or not size.isdigit():
        return None
    return Digest(size=int(size), sha256=oid.removeprefix("sha256:"))


@contextmanager
def download_bar(enabled: bool) -> Iterator[Progress]:
    """A byte progress bar on stderr (hidden when not `enabled`)."""
    columns = (TextColumn("{task.description}"), BarColumn(), DownloadColumn(), TransferSpeedColumn())
    with Progress(*columns, console=STDERR, disable=not enabled, transient=True) as bar:
        yield bar


def root_cause(exc: BaseException) -> BaseException:
    """The innermost exception behind a requests error: the socket's own words ("[Errno 111] Connection refused",
    "timed out", "IncompleteRead(…)") instead of urllib3's pool and retry wrappers."""
    while (inner := exc.__cause__ or exc.__context__) is not None:
        exc = inner
    return exc


class CappedWriter:
    """The file-like object pooch writes a download into: a temporary `.part` file beside `target`, made at the
    first byte (a failed connection leaves nothing), hashed (sha256, md5) on the way.

    At most `size` bytes (the expected size, when known; else `MAX_UNKNOWN_DOWNLOAD_BYTES`) are taken: a server
    sending more is refused (DataError) as soon as it does; the caller then `discard`s the partial file."""

    def __init__(self, target: Path, size: int | None) -> None:
        self.target, self.size = target, size
        self.limit = size if size is not None else MAX_UNKNOWN_DOWNLOAD_BYTES
        self.written = 0
        self.sha256, self.md5 = hashlib.sha256(), hashlib.md5(usedforsecurity=False)
        self.tmp: Path | None = None
        self.out: IO[bytes] | None = None

    def file(self) -> IO[bytes]:
        if self.out is None:
            self.target.parent.mkdir(parents=True, exist_ok=True)
            fd, name = tempfile.mkstemp(prefix=f".{self.target.name}.", suffix=".part", dir=self.target.parent)
            self.tmp, self.out = Path(name), os.fdopen(fd, "wb")
            as_umask_allows(self.tmp)
        return self.out

    def write(self, block: bytes) -> int:
        if self.written + len(block) > self.limit:
            cap = "its expected size" if self.size is not None else "the limit for a file of unknown size"
            raise DataError(
                f"the server sent more than {cap}, {self.limit} bytes; the partial download was deleted",
                file=self.target,
            )
        self.file().write(block)
        self.written += len(block)
        self.sha256.update(block)
        self.md5.update(block)
        return len(block)

    def tell(self) -> int:
        return self.written

    def flush(self) -> None:
        if self.out is not None:
            self.out.flush()

    def finish(self) -> tuple[Path, Digest]:
        """Close the download (an empty one is made now) and return its path and digest; the caller owns it."""
        self.file().close()
        assert self.tmp is not None
        return self.tmp, Digest(size=self.written, sha256=self.sha256.hexdigest(), md5=self.md5.hexdigest())

    def discard(self) -> None:
        if self.out is not None:
            self.out.close()
        if self.tmp is not None:
            self.tmp.unlink(missing_ok=True)


class PoochBar:
    """pooch's progress bar protocol (`total`, `update`, `reset`, `close`) onto the fetch's rich bar.

    pooch counts `chunk_size` per chunk and ends with `reset()` and `update(total)`: the rich task advances by the
    bytes `sink` really took (`sink.tell()`) instead, and not at all without a `bar`. pooch sets `total` (the
    Content-Length) once the server has answered, so `answered` tells a lost connection from an unreachable host."""

    def __init__(self, sink: Any, bar: Progress | None, task: TaskID) -> None:
        self.sink, self.bar, self.task = sink, bar, task
        self.total: int | None = None
        self.shown = 0

    @property
    def answered(self) -> bool:
        return self.total is not None

    def update(self, n: int = 0) -> None:
        if self.bar is not None:
            done = self.sink.tell()
            self.bar.advance(self.task, done - self.shown)
            self.shown = done

    def reset(self) -> None:
        self.update()

    def close(self) -> None:
        self.update()


class Downloader:
    """Carries out one fetch plan: HTTP requests, verified atomic writes, bookkeeping in a FetchResult."""

    def __init__(self, plan: FetchPlan, base_url: str | None, bar: Progress) -> None:
        self.plan = plan
        self.base_url = base_url
        self.bar = bar
        self.task: TaskID = bar.add_task(f"fetching {plan.dataset}", total=None)
        self.result = FetchResult(source=plan.target)

    def get(self, url: str, what: str, sink: Any, counted: bool = True) -> None:
        """GET `url` (rebased) into the file-like `sink` through pooch's HTTPDownloader (counted on the rich bar,
        if `counted`); network failures and HTTP errors become one-line errors saying what to do."""
        url = rebase(url, self.base_url)
        progress = PoochBar(sink, self.bar if counted else None, self.task)
        downloader = pooch.HTTPDownloader(
            progressbar=progress, chunk_size=CHUNK_BYTES, timeout=TIMEOUT_S, headers=HEADERS
        )
        try:
            downloader(url, sink, None)
        except requests.HTTPError as exc:
            code, reason = exc.response.status_code, exc.response.reason
            exc.response.close()
            if code in (404, 410):
                raise NotOnServer(f"{url} answered HTTP {code} ({what}); {self.plan.by_hand()}") from None
            raise ConfigError(
                f"{url} answered HTTP {code} {reason} ({what}); try again later, or {self.plan.by_hand()}"
            ) from None
        except requests.RequestException as exc:
            cause = root_cause(exc)
            reason = f"download of {what} interrupted: {cause!r}" if progress.answered else cause
            raise self.unreachable(url, reason) from None

    def unreachable(self, url: str, reason: object) -> ConfigError:
        """The error for a failed connection: what failed, and how to get the data by hand."""
        host = urlsplit(url).netloc
        return ConfigError(
            f"cannot download {self.plan.dataset}: {host} is unreachable ({reason}); {self.plan.by_hand()}"
        )

    def stream(self, url: str, what: str, target: Path, size: int | None = None) -> tuple[Path, Digest]:
        """Download `url` to a temporary file beside `target`, hashing on the way; the caller owns the file.

        At most `size` bytes (else `MAX_UNKNOWN_DOWNLOAD_BYTES`) are written (`CappedWriter`): a server sending
        more is refused as soon as it does, the partial file deleted."""
        writer = CappedWriter(target, size)
        try:
            self.get(url, what, writer)
            tmp, digest = writer.finish()
        except BaseException:
            writer.discard()
            raise
        self.result.downloaded_bytes += writer.written
        return tmp, digest

    def install(self, tmp: Path, actual: Digest, expected: Digest, target: Path) -> None:
        """Rename a verified download into place; a failed check deletes it and names the file and values."""
        problem = expected.mismatch(actual)
        if problem is not None:
            tmp.unlink(missing_ok=True)
            raise DataError(f"download failed verification, {problem}; it was deleted", file=target)
        os.replace(tmp, target)

    def fetch_entry(self, entry: FileEntry) -> None:
        """Skip, download (following a Git LFS pointer) or report missing one entry, then unpack an archive."""
        target = self.plan.path(entry)
        if entry.expected.known and target.is_file() and entry.expected.mismatch(hash_file(target)) is None:
            self.result.skipped.append(entry.name)
            self.bar.advance(self.task, entry.expected.size or 0)
        else:
            try:
                self.download(entry, target)
            except NotOnServer:
                if not entry.optional:
                    raise
                if not target.is_file():  # a copy put there by hand is kept, unverified
                    self.result.missing.append(entry.name)
                    return
        if entry.unpack is None:
            self.result.files.append(entry.name)
        else:
            self.result.files.extend(unpack_archive(target, self.plan.target, entry.unpack))

    def download(self, entry: FileEntry, target: Path) -> None:
        tmp, actual = self.stream(entry.url, entry.name, target, entry.expected.size)
        try:
            pointer = read_lfs_pointer(tmp) if self.plan.lfs_url else None
            if pointer is None:
                self.install(tmp, actual, entry.expected, target)
                return
            tmp.unlink()
            expected = entry.expected.fill(pointer)
            if target.is_file() and expected.mismatch(hash_file(target)) is None:
                self.result.skipped.append(entry.name)
                return
            lfs_url = str(self.plan.lfs_url).format(name=entry.name, ref=self.plan.ref)
            tmp, actual = self.stream(lfs_url, f"{entry.name} (Git LFS object)", target, expected.size)
            self.install(tmp, actual, expected, target)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise

    def listed_checksums(self) -> dict[str, Digest]:
        """Size and md5 of each file of a Zenodo record, by file name, from the record API."""
        url = str(self.plan.checksums)
        buffer = io.BytesIO()
        self.get(url, "the record's file list", buffer, counted=False)
        try:
            record = json.loads(buffer.getvalue())
        except ValueError as exc:
            raise ConfigError(f"{url} did not return a Zenodo record ({exc}); {self.plan.by_hand()}") from None
        files = record.get("files") if isinstance(record, dict) else None
        if isinstance(files, dict):  # the InvenioRDM form: {"entries": [...] or {key: entry}}
            files = files.get("entries")
        if isinstance(files, dict):
            files = list(files.values())
        if not isinstance(files, list):
            raise ConfigError(f"{url} lists no files; {self.plan.by_hand()}")
        listed = {}
        for item in files:
            name = (item.get("key") or item.get("filename")) if isinstance(item, dict) else None
            if not name:
                continue
            algorithm, _, value = str(item.get("checksum", "")).rpartition(":")
            size = item.get("size", item.get("filesize"))
            listed[name] = Digest(
                size=int(size) if size is not None else None,
                md5=value if algorithm in ("md5", "") and value else None,
                sha256=value if algorithm == "sha256" else None,
            )
        return listed

    def run(self) -> FetchResult:
        entries = self.plan.files
        if self.plan.checksums:
            listed = self.listed_checksums()
            entries = tuple(replace(e, expected=e.expected.fill(listed.get(e.name, Digest()))) for e in entries)
        sizes = [e.expected.size for e in entries]
        if None not in sizes:
            self.bar.update(self.task, total=sum(s for s in sizes if s is not None))
        for entry in entries:
            self.fetch_entry(entry)
        return self.result


def write_member(source: IO[bytes], path: Path, budget: list[int], archive: Path) -> None:
    """Copy an archive member to `path` through a temporary file beside it, taking its bytes from `budget[0]`
    (what the archive may still unpack); a member that would exceed it stops the unpacking."""
    with replacing(path, suffix=".part") as tmp, open(tmp, "wb") as out:
        while block := source.read(CHUNK_BYTES):
            budget[0] -= len(block)
            if budget[0] < 0:
                raise DataError(
                    f"refusing to unpack: it expands to more than {UNPACK_RATIO} times its size (a zip bomb?)",
                    file=archive,
                )
            out.write(block)


def unpack_archive(archive: Path, target: Path, prefix: str = "") -> list[str]:
    """Extract the regular files of a .zip or .tar.gz under `prefix` into `target`, prefix removed.

    Every member name is checked before anything is written: an absolute path or a `..` part anywhere in
    the archive, or a link or device among the members to extract, refuses the whole archive (zip-slip).
    Returns the extracted names relative to `target`, in archive order.
    """
    root = target.resolve()
    budget = [UNPACK_RATIO * archive.stat().st_size + UNPACK_SLACK_BYTES]  # bytes it may still write
    if prefix and not prefix.endswith("/"):
        prefix += "/"

    def destination(name: str, regular: bool) -> Path | None:
        path = member_path(name)
        if path is None:
            raise DataError(f"refusing to unpack: member {name!r} would be written outside {target}", file=archive)
        relative = path.as_posix()
        if not relative.startswith(prefix) or not relative[len(prefix) :].strip("/"):
            return None
        if not regular:
            raise DataError(f"refusing to unpack: member {name!r} is a link or special file", file=archive)
        out = root / relative[len(prefix) :]
        if not out.resolve().is_relative_to(root):
            raise DataError(f"refusing to unpack: member {name!r} would be written outside {target}", file=archive)
        return out

    written = []
    try:
        if archive.name.endswith(".zip"):
            with zipfile.ZipFile(archive) as bundle:
                members = [info for info in bundle.infolist() if not info.is_dir()]
                plan = [
                    (info, destination(info.filename, not stat.S_ISLNK(info.external_attr >> 16))) for info in members
                ]
                for info, out in plan:
                    if out is not None:
                        with bundle.open(info) as source:
                            write_member(source, out, budget, archive)
                        written.append(out.relative_to(root).as_posix())
        else:
            with tarfile.open(archive, "r:*") as bundle:
                plan = [(m, destination(m.name, m.isreg())) for m in bundle.getmembers() if not m.isdir()]
                for member, out in plan:
                    if out is not None:
                        source = bundle.extractfile(member)
                        if source is None:
                            raise DataError(f"member {member.name!r} cannot be read", file=archive)
                        with source:
                            write_member(source, out, budget, archive)
                        written.append(out.relative_to(root).as_posix())
    except (zipfile.BadZipFile, tarfile.TarError, EOFError) as exc:
        raise DataError(f"is not a readable archive ({exc})", file=archive) from None
    return written


def fetch_definition(
    definition: DatasetDefinition,
    dest: str | Path | None = None,
    *,
    base_url: str | None = None,
    progress: bool = True,
) -> FetchResult:
    """Download a dataset described by `definition` into `<dest>/<folder>/` (see the module docstring).

    A `manual` dataset raises a ConfigError with its download instructions.
    """
    folder, dest_from = resolve_dest(dest)
    plan = fetch_plan(definition, folder)
    if plan.method == "manual":
        instructions = plan.instructions.format(home=plan.home, target=plan.target, name=plan.dataset)
        raise ConfigError(f"{plan.dataset} cannot be downloaded automatically: {instructions or plan.by_hand()}")
    with download_bar(progress) as bar:
        result = Downloader(plan, base_url or os.environ.get(BASE_URL_ENV) or None, bar).run()
    result.dest_from = dest_from
    return result


def fetch(
    name: str, dest: str | Path | None = None, *, base_url: str | None = None, progress: bool = True
) -> FetchResult:
    """Download the registered dataset `name` into `<dest>/<folder>/`; `result.source` is the `--source` to use.

    `dest` defaults to `$SURFCLASS_DATA`, else `./surfclass-data`. Files already present with a matching
    checksum are skipped; `base_url` (default `$SURFCLASS_FETCH_BASE_URL`) replaces the host of every URL.
    """
    return fetch_definition(get_dataset(name), dest, base_url=base_url, progress=progress)
