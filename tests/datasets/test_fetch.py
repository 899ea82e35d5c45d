"""`surfclass fetch`: downloads from a local HTTP server only (127.0.0.1), checksums, resume, archives, errors."""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import socket
import tarfile
import threading
import zipfile
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

import pooch
import pytest
from typer.testing import CliRunner

from surfclass.cli import app
from surfclass.datasets import fetch as fetch_module
from surfclass.datasets import get_dataset
from surfclass.datasets.fetch import fetch, fetch_definition, fetch_plan, resolve_dest, unpack_archive
from surfclass.datasets.store import prepare
from surfclass.errors import ConfigError, DataError
from tests.datasets.borealtc_fixtures import write_borealtc_fixture

BT_REF = get_dataset("borealtc").fetch["ref"]
BT_RAW = f"/norlab-ulaval/BorealTC/{BT_REF}/data/borealtc/"
BT_MEDIA = f"/media/norlab-ulaval/BorealTC/{BT_REF}/data/borealtc/"
BK_FILES = ["circle.csv", "gray.csv", "green.csv", "red.csv", "square.csv", "table.csv"]
KNOWN_BOREALTC_GAPS = {"FLOORING/imu_04.csv", "FLOORING/imu_06.csv", "ICE/imu_01.csv", "MIXED/imu_00.csv"}


class Server:
    """A local HTTP server answering GET from `routes` (path without query → body), recording request paths."""

    def __init__(self) -> None:
        self.routes: dict[str, bytes] = {}
        self.hits: list[str] = []
        server = self

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self) -> None:
                server.hits.append(self.path)
                body = server.routes.get(self.path.split("?", 1)[0])
                if body is None:
                    self.send_error(404)
                    return
                self.send_response(200)
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, format: str, *args: Any) -> None:
                """Keep the test output quiet."""

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.httpd.server_port}"
        self.thread = threading.Thread(target=self.httpd.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)

    def file_hits(self, prefix: str) -> list[str]:
        return [h for h in self.hits if h.startswith(prefix)]


@pytest.fixture(autouse=True)
def offline(monkeypatch: pytest.MonkeyPatch) -> None:
    """No proxies, short timeouts, and a default base URL on a closed local port: nothing can leave this machine."""
    for name in ("http_proxy", "https_proxy", "all_proxy", "HTTP_PROXY", "HTTPS_PROXY", "ALL_PROXY"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("NO_PROXY", "*")
    monkeypatch.setattr(fetch_module, "TIMEOUT_S", 2.0)
    monkeypatch.setenv(fetch_module.BASE_URL_ENV, f"http://127.0.0.1:{closed_port()}")


@pytest.fixture
def server() -> Iterator[Server]:
    running = Server()
    running.thread.start()
    try:
        yield running
    finally:
        running.httpd.shutdown()
        running.httpd.server_close()
        running.thread.join(timeout=5)


def closed_port() -> int:
    """A local port nothing listens on (connections are refused)."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def md5(data: bytes) -> str:
    return hashlib.md5(data, usedforsecurity=False).hexdigest()


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def serve_zenodo(server: Server, md5_override: dict[str, str] | None = None) -> dict[str, bytes]:
    """The six BK files and the record API listing their md5 (optionally wrong) and size."""
    bodies = {name: f"row,m1cur\n{i},0.{i}\n".encode() * (i + 2) for i, name in enumerate(BK_FILES)}
    listing = [
        {"key": name, "size": len(body), "checksum": "md5:" + (md5_override or {}).get(name, md5(body))}
        for name, body in bodies.items()
    ]
    server.routes["/api/records/17165944"] = json.dumps({"id": 17165944, "files": listing}).encode()
    for name, body in bodies.items():
        server.routes[f"/records/17165944/files/{name}"] = body
    return bodies


def leftovers(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if p.name.endswith(".part")]


def borealtc_with_files(files: list[dict[str, Any]]) -> Any:
    """The registered BorealTC definition with its fetch file list replaced."""
    definition = get_dataset("borealtc")
    return dataclasses.replace(definition, fetch={**definition.fetch, "files": files})


def test_registered_fetch_sections() -> None:
    plans = {name: fetch_plan(get_dataset(name), Path("d")) for name in ("borealtc", "belyaev-kushnarev")}
    borealtc = plans["borealtc"]
    assert borealtc.target == Path("d/borealtc") and len(borealtc.files) == 144
    assert {e.name for e in borealtc.files if e.optional} == KNOWN_BOREALTC_GAPS
    assert all(e.expected.sha256 and e.expected.size for e in borealtc.files if not e.optional)
    assert all(e.url.startswith(f"https://raw.githubusercontent.com{BT_RAW}") for e in borealtc.files)
    zenodo = plans["belyaev-kushnarev"]
    assert [e.name for e in zenodo.files] == BK_FILES
    assert zenodo.files[1].url == "https://zenodo.org/records/17165944/files/gray.csv?download=1"
    assert zenodo.checksums == "https://zenodo.org/api/records/17165944"
    for name in ("kedzierski-4w", "kedzierski-6w"):
        assert fetch_plan(get_dataset(name), Path("d")).method == "manual"
    bad = dataclasses.replace(get_dataset("borealtc"), fetch={"method": "files", "files": [{"name": "../x.csv"}]})
    with pytest.raises(ConfigError, match="relative path"):
        fetch_plan(bad, Path("d"))


def test_default_destination(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.delenv("SURFCLASS_DATA", raising=False)
    assert resolve_dest() == (Path("surfclass-data"), "default")
    monkeypatch.setenv("SURFCLASS_DATA", str(tmp_path))
    assert resolve_dest() == (tmp_path, "$SURFCLASS_DATA")
    assert resolve_dest("elsewhere") == (Path("elsewhere"), "argument")


def test_zenodo_files_verified_by_listed_md5_then_skipped(server: Server, tmp_path: Path) -> None:
    bodies = serve_zenodo(server)
    result = fetch("belyaev-kushnarev", tmp_path, base_url=server.url, progress=False)
    assert result.source == tmp_path / "belyaev-kushnarev"
    assert result.files == BK_FILES and result.skipped == [] and result.missing == []
    assert result.downloaded_bytes == sum(len(b) for b in bodies.values())
    assert all((result.source / name).read_bytes() == body for name, body in bodies.items())
    assert all(hit.endswith("?download=1") for hit in server.file_hits("/records/"))
    assert leftovers(tmp_path) == []

    server.hits.clear()
    again = fetch("belyaev-kushnarev", tmp_path, base_url=server.url, progress=False)
    assert again.skipped == BK_FILES and again.downloaded_bytes == 0
    assert server.file_hits("/records/") == []  # only the record listing was read


def test_the_transport_is_pooch(server: Server, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[tuple[str, dict[str, Any]]] = []
    original = pooch.HTTPDownloader.__call__

    def recording(self: pooch.HTTPDownloader, url: str, output_file: Any, *args: Any, **kwargs: Any) -> Any:
        calls.append((url, self.kwargs))
        return original(self, url, output_file, *args, **kwargs)

    monkeypatch.setattr(pooch.HTTPDownloader, "__call__", recording)
    bodies = serve_zenodo(server)
    result = fetch("belyaev-kushnarev", tmp_path, base_url=server.url, progress=False)
    assert result.downloaded_bytes == sum(len(b) for b in bodies.values())
    files = [f"{server.url}/records/17165944/files/{name}?download=1" for name in BK_FILES]
    assert [url for url, _ in calls] == [f"{server.url}/api/records/17165944", *files]
    assert all(k["timeout"] == fetch_module.TIMEOUT_S for _, k in calls)
    assert all(k["headers"]["User-Agent"].startswith("surfclass/") for _, k in calls)


def test_corrupt_file_is_downloaded_again(server: Server, tmp_path: Path) -> None:
    bodies = serve_zenodo(server)
    fetch("belyaev-kushnarev", tmp_path, base_url=server.url, progress=False)
    (tmp_path / "belyaev-kushnarev" / "gray.csv").write_bytes(b"truncated")
    server.hits.clear()
    result = fetch("belyaev-kushnarev", tmp_path, base_url=server.url, progress=False)
    assert result.skipped == [n for n in BK_FILES if n != "gray.csv"]
    assert server.file_hits("/records/") == ["/records/17165944/files/gray.csv?download=1"]
    assert (tmp_path / "belyaev-kushnarev" / "gray.csv").read_bytes() == bodies["gray.csv"]


def test_checksum_mismatch_names_file_and_hashes_and_keeps_nothing(server: Server, tmp_path: Path) -> None:
    wrong = "0" * 32
    bodies = serve_zenodo(server, md5_override={"green.csv": wrong})
    with pytest.raises(DataError) as caught:
        fetch("belyaev-kushnarev", tmp_path, base_url=server.url, progress=False)
    message = str(caught.value)
    assert "green.csv" in message and wrong in message and md5(bodies["green.csv"]) in message
    folder = tmp_path / "belyaev-kushnarev"
    assert not (folder / "green.csv").exists() and leftovers(tmp_path) == []
    assert (folder / "gray.csv").read_bytes() == bodies["gray.csv"]  # files before it stay, verified


def test_missing_required_file_is_a_clear_error(server: Server, tmp_path: Path) -> None:
    serve_zenodo(server)
    del server.routes["/records/17165944/files/red.csv"]
    with pytest.raises(ConfigError, match=r"red\.csv\?download=1 answered HTTP 404.*zenodo\.org/records/17165944"):
        fetch("belyaev-kushnarev", tmp_path, base_url=server.url, progress=False)


def test_borealtc_raw_files_with_lfs_and_a_gap_prepare(server: Server, tmp_path: Path) -> None:
    upstream = write_borealtc_fixture(tmp_path / "upstream", runs_per_class=2, seconds=20, with_mixed=True)
    files = []
    for path in sorted(p for p in upstream.rglob("*.csv")):
        name = path.relative_to(upstream).as_posix()
        body = path.read_bytes()
        if name == "FLOORING/imu_01.csv":  # served as a Git LFS pointer; the object from the media host
            pointer = f"version https://git-lfs.github.com/spec/v1\noid sha256:{sha256(body)}\nsize {len(body)}\n"
            server.routes[BT_RAW + name] = pointer.encode()
            server.routes[BT_MEDIA + name] = body
            files.append({"name": name, "optional": True})
        elif name == "ICE/imu_01.csv":  # absent upstream
            files.append({"name": name, "optional": True})
        else:
            server.routes[BT_RAW + name] = body
            files.append({"name": name, "size": len(body), "sha256": sha256(body)})
    dest = tmp_path / "data"
    result = fetch_definition(borealtc_with_files(files), dest, base_url=server.url, progress=False)
    assert result.source == dest / "borealtc" and result.missing == ["ICE/imu_01.csv"]
    assert len(result.files) == len(files) - 1
    assert (result.source / "FLOORING/imu_01.csv").read_bytes() == (upstream / "FLOORING/imu_01.csv").read_bytes()
    assert leftovers(dest) == []

    prepared = prepare("borealtc", source=result.source, workdir=tmp_path / "work", progress=False)
    assert prepared.status == "prepared" and len(prepared.manifest["runs"]) == 10
    assert [m["file"] for m in prepared.manifest["missing_files"]] == ["ICE/imu_01.csv"]

    server.hits.clear()
    again = fetch_definition(borealtc_with_files(files), dest, base_url=server.url, progress=False)
    assert "FLOORING/imu_01.csv" in again.skipped  # the pointer matched the present file
    assert server.file_hits("/media/") == [] and len(server.hits) == 2  # the pointer and the missing file


def tar_gz(members: dict[str, bytes]) -> bytes:
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w:gz") as bundle:
        for name, body in members.items():
            info = tarfile.TarInfo(name)
            info.size = len(body)
            bundle.addfile(info, io.BytesIO(body))
    return buffer.getvalue()


def zip_bytes(members: dict[str, bytes], compression: int = zipfile.ZIP_STORED) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression) as bundle:
        for name, body in members.items():
            bundle.writestr(name, body)
    return buffer.getvalue()


def test_repository_archive_unpacks_only_the_data_folder(server: Server, tmp_path: Path) -> None:
    upstream = write_borealtc_fixture(tmp_path / "upstream", runs_per_class=2, seconds=20)
    top = f"BorealTC-{BT_REF}/"
    members = {
        top + "data/borealtc/" + p.relative_to(upstream).as_posix(): p.read_bytes() for p in upstream.rglob("*.csv")
    }
    members |= {top + "README.md": b"code", top + "data/vulpi/CONCRETE/imu_1.csv": b"other dataset"}
    archive = tar_gz(members)
    server.routes[f"/norlab-ulaval/BorealTC/archive/{BT_REF}.tar.gz"] = archive
    entry = {
        "name": f"BorealTC-{BT_REF}.tar.gz",
        "url": "https://github.com/norlab-ulaval/BorealTC/archive/{ref}.tar.gz",
        "sha256": sha256(archive),
        "unpack": "BorealTC-{ref}/data/borealtc/",
    }
    dest = tmp_path / "data"
    result = fetch_definition(borealtc_with_files([entry]), dest, base_url=server.url, progress=False)
    expected = sorted(p.relative_to(upstream).as_posix() for p in upstream.rglob("*.csv"))
    assert sorted(result.files) == expected
    assert sorted(p.relative_to(result.source).as_posix() for p in result.source.rglob("*") if p.is_file()) == expected
    assert (dest / entry["name"]).is_file()  # kept beside the source folder, so a re-run skips the download
    assert prepare("borealtc", source=result.source, workdir=tmp_path / "work", progress=False).status == "prepared"
    again = fetch_definition(borealtc_with_files([entry]), dest, base_url=server.url, progress=False)
    assert again.skipped == [entry["name"]] and sorted(again.files) == expected


@pytest.mark.parametrize("bad", ["../evil.csv", "/tmp/evil.csv", "data/../../evil.csv", "C:/evil.csv", "..\\evil.csv"])
@pytest.mark.parametrize("kind", ["zip", "tar.gz"])
def test_unsafe_member_refuses_the_whole_archive(tmp_path: Path, bad: str, kind: str) -> None:
    members = {"good/a.csv": b"a", bad: b"evil"}
    archive = tmp_path / f"bundle.{kind}"
    archive.write_bytes(zip_bytes(members) if kind == "zip" else tar_gz(members))
    target = tmp_path / "out" / "deep"
    with pytest.raises(DataError, match="refusing to unpack"):
        unpack_archive(archive, target)
    assert not (tmp_path / "out").exists() and not (tmp_path / "evil.csv").exists()


def test_links_are_refused_and_safe_zip_members_extracted(tmp_path: Path) -> None:
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w:gz") as bundle:
        link = tarfile.TarInfo("data/link.csv")
        link.type, link.linkname = tarfile.SYMTYPE, "/etc/passwd"
        bundle.addfile(link)
    archive = tmp_path / "links.tar.gz"
    archive.write_bytes(buffer.getvalue())
    with pytest.raises(DataError, match="link"):
        unpack_archive(archive, tmp_path / "out", "data")
    assert unpack_archive(archive, tmp_path / "out", "elsewhere/") == []  # links outside the prefix are ignored

    safe = tmp_path / "safe.zip"
    safe.write_bytes(zip_bytes({"top/data/A/x.csv": b"x", "top/data/y.csv": b"y", "top/other.txt": b"o"}))
    assert unpack_archive(safe, tmp_path / "zip", "top/data") == ["A/x.csv", "y.csv"]
    assert (tmp_path / "zip" / "A" / "x.csv").read_bytes() == b"x"
    (tmp_path / "junk.zip").write_bytes(b"not a zip")
    with pytest.raises(DataError, match="not a readable archive"):
        unpack_archive(tmp_path / "junk.zip", tmp_path / "zip")


def test_no_network_gives_one_line_with_the_manual_route(tmp_path: Path) -> None:
    with pytest.raises(ConfigError) as caught:
        fetch("borealtc", tmp_path, base_url=f"http://127.0.0.1:{closed_port()}", progress=False)
    message = str(caught.value)
    assert "\n" not in message and "unreachable" in message and "refused" in message.lower()
    assert "https://github.com/norlab-ulaval/BorealTC/tree/" in message
    assert f"--source {tmp_path / 'borealtc'}" in message
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_a_server_that_never_answers_times_out(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setattr(fetch_module, "TIMEOUT_S", 0.3)
    with socket.socket() as silent:  # accepts connections (kernel backlog) but never answers
        silent.bind(("127.0.0.1", 0))
        silent.listen(4)
        with pytest.raises(ConfigError, match=r"unreachable \(.*timed out.*\).*zenodo\.org/records/17165944"):
            fetch("belyaev-kushnarev", tmp_path, base_url=f"http://127.0.0.1:{silent.getsockname()[1]}", progress=False)


def test_kedzierski_prints_manual_instructions(tmp_path: Path) -> None:
    for name in ("kedzierski-4w", "kedzierski-6w"):
        with pytest.raises(ConfigError) as caught:
            fetch(name, tmp_path, progress=False)
        message = str(caught.value)
        assert message.startswith(f"{name} cannot be downloaded automatically")
        assert "https://data.mendeley.com/datasets/j73s4z6mnv/1" in message
        assert "<surface>/<4W|6W>/<bag>" in message and str(tmp_path / "kedzierski") in message
        assert f"surfclass prepare {name} --source {tmp_path / 'kedzierski'}" in message
        assert "lukasz-kedzierski/surface-classification" in message and "92fbbae" in message
        assert "data/train_set" in message and "\n" not in message


def test_cli_fetch(server: Server, tmp_path: Path) -> None:
    runner = CliRunner()
    serve_zenodo(server)
    env = {fetch_module.BASE_URL_ENV: server.url}
    result = runner.invoke(app, ["fetch", "belyaev-kushnarev", "--dest", str(tmp_path), "--json"], env=env)
    assert result.exit_code == 0, result.output
    body = json.loads(result.stdout)
    assert body["dataset"] == "belyaev-kushnarev" and body["source"] == str(tmp_path / "belyaev-kushnarev")
    assert body["files"] == BK_FILES and body["skipped"] == [] and body["downloaded_bytes"] > 0
    text = runner.invoke(app, ["fetch", "belyaev-kushnarev", "--dest", str(tmp_path)], env=env)
    assert text.exit_code == 0, text.output
    assert "6 already present" in text.stdout
    assert f"surfclass prepare belyaev-kushnarev --source {tmp_path / 'belyaev-kushnarev'}" in text.stdout

    offline = runner.invoke(app, ["fetch", "borealtc", "--dest", str(tmp_path), "--json"])  # closed local port
    assert offline.exit_code == 2 and json.loads(offline.stdout)["exit_code"] == 2  # --json: the error as JSON too
    assert offline.stderr.startswith("error: cannot download borealtc") and "Traceback" not in offline.output
    manual = runner.invoke(app, ["fetch", "kedzierski-6w", "--dest", str(tmp_path)])
    assert manual.exit_code == 2 and "data.mendeley.com/datasets/j73s4z6mnv/1" in manual.stderr


def test_a_server_sending_more_than_the_expected_size_is_cut_off(server: Server, tmp_path: Path) -> None:
    bodies = serve_zenodo(server)
    server.routes["/records/17165944/files/red.csv"] = bodies["red.csv"] * 1000  # the listing says the true size
    with pytest.raises(DataError, match=r"red\.csv: the server sent more than its expected size, \d+ bytes"):
        fetch("belyaev-kushnarev", tmp_path, base_url=server.url, progress=False)
    assert not (tmp_path / "belyaev-kushnarev" / "red.csv").exists() and leftovers(tmp_path) == []


def test_a_download_of_unknown_size_stops_at_the_cap(
    server: Server, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(fetch_module, "MAX_UNKNOWN_DOWNLOAD_BYTES", 1000)
    server.routes["/big.csv"] = b"x" * 5000
    definition = borealtc_with_files([{"name": "big.csv", "url": f"{server.url}/big.csv"}])
    with pytest.raises(DataError, match="more than the limit for a file of unknown size, 1000 bytes"):
        fetch_definition(definition, tmp_path, base_url=server.url, progress=False)
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("kind", ["zip", "tar.gz"])
def test_an_archive_that_expands_too_much_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, kind: str
) -> None:
    monkeypatch.setattr(fetch_module, "UNPACK_SLACK_BYTES", 0)
    members = {"data/zeros.csv": bytes(2_000_000), "data/small.csv": b"ok"}  # compresses a thousandfold
    archive = tmp_path / f"bomb.{kind}"
    archive.write_bytes(zip_bytes(members, zipfile.ZIP_DEFLATED) if kind == "zip" else tar_gz(members))
    with pytest.raises(DataError, match=f"expands to more than {fetch_module.UNPACK_RATIO} times its size"):
        unpack_archive(archive, tmp_path / "out", "data")
    assert leftovers(tmp_path) == []
    monkeypatch.setattr(fetch_module, "UNPACK_RATIO", 10_000)
    assert sorted(unpack_archive(archive, tmp_path / "out", "data")) == ["small.csv", "zeros.csv"]


def test_cli_fetch_says_when_it_downloads_into_the_data_folder(server: Server, tmp_path: Path) -> None:
    serve_zenodo(server)
    env = {fetch_module.BASE_URL_ENV: server.url, "SURFCLASS_DATA": str(tmp_path)}
    result = CliRunner().invoke(app, ["fetch", "belyaev-kushnarev"], env=env)
    assert result.exit_code == 0, result.output
    assert "(into $SURFCLASS_DATA, the data folder every command reads; --dest DIR puts it elsewhere)" in result.stdout
    quiet = CliRunner().invoke(app, ["fetch", "belyaev-kushnarev", "--dest", str(tmp_path)], env=env)
    assert "$SURFCLASS_DATA" not in quiet.stdout
