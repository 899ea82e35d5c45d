"""Tuning fixtures: a small prepared BorealTC fixture per module, and a scratch PostgreSQL database."""

import os
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest
import sqlalchemy

from surfclass.datasets.store import prepare
from tests.datasets.borealtc_fixtures import write_borealtc_fixture

POSTGRES_ENV = "SURFCLASS_TEST_POSTGRES"


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("tune")
    prepare(
        "borealtc",
        source=write_borealtc_fixture(root / "src", runs_per_class=3, seconds=40),
        workdir=root / "work",
        progress=False,
    )
    return root / "work"


@pytest.fixture
def postgres_url() -> Iterator[str]:
    """URL of a fresh database on the server of $SURFCLASS_TEST_POSTGRES (whose user may create databases),
    dropped afterwards, so tests never touch studies already on that server."""
    server = os.environ.get(POSTGRES_ENV)
    if not server:
        message = f"{POSTGRES_ENV} is unset (a PostgreSQL URL; .ci/postgres.sh starts a server and sets it)"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    name = f"surfclass_test_{uuid.uuid4().hex[:12]}"
    admin = sqlalchemy.create_engine(server, isolation_level="AUTOCOMMIT")
    with admin.connect() as connection:
        connection.execute(sqlalchemy.text(f"CREATE DATABASE {name}"))
    try:
        yield admin.url.set(database=name).render_as_string(hide_password=False)
    finally:
        with admin.connect() as connection:
            connection.execute(sqlalchemy.text(f"DROP DATABASE {name} WITH (FORCE)"))
        admin.dispose()
