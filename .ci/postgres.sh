#!/usr/bin/env bash
# Runs COMMAND with a throwaway PostgreSQL server on 127.0.0.1 (a free port, trust auth, data in a temp
# folder) and SURFCLASS_TEST_POSTGRES set to a database on it; the server stops and its data is removed
# when COMMAND ends. As root it installs Debian's postgresql when no server binaries are present and runs
# the server as the `postgres` user.
#
# Usage: .ci/postgres.sh COMMAND [ARGS...]     e.g. .ci/postgres.sh .venv/bin/pytest tests/tuning -q
set -euo pipefail

if [ "$#" -eq 0 ]; then
    echo "usage: $0 COMMAND [ARGS...]" >&2
    exit 2
fi

server_bin() {  # the newest /usr/lib/postgresql/<version>/bin holding initdb, or nothing
    local initdb
    initdb="$(printf '%s\n' /usr/lib/postgresql/*/bin/initdb | sort -V | tail -n 1)"
    if [ -x "$initdb" ]; then dirname "$initdb"; fi
}

BIN="$(server_bin)"
if [ -z "$BIN" ]; then
    if [ "$(id -u)" -ne 0 ]; then
        echo "error: no PostgreSQL server under /usr/lib/postgresql; install Debian's postgresql or run as root" >&2
        exit 1
    fi
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq postgresql >/dev/null
    BIN="$(server_bin)"
    if [ -z "$BIN" ]; then
        echo "error: apt-get installed postgresql but no initdb under /usr/lib/postgresql/*/bin" >&2
        exit 1
    fi
fi

PG_DIR="$(mktemp -d -t surfclass-postgres.XXXXXX)"
if [ "$(id -u)" -eq 0 ]; then
    chown postgres: "$PG_DIR"
    as_server() { (cd "$PG_DIR" && runuser -u postgres -- "$@"); }
else
    as_server() { (cd "$PG_DIR" && "$@"); }
fi

stop_server() {
    if [ -f "$PG_DIR/data/postmaster.pid" ]; then
        as_server "$BIN/pg_ctl" -D "$PG_DIR/data" -m immediate -w stop >/dev/null || true
    fi
    rm -rf "$PG_DIR"
}
trap stop_server EXIT
trap "exit 130" INT
trap "exit 143" TERM

PORT="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
as_server "$BIN/initdb" -D "$PG_DIR/data" -U postgres --auth=trust --encoding=UTF8 --no-sync >/dev/null
cat >>"$PG_DIR/data/postgresql.conf" <<EOF
listen_addresses = '127.0.0.1'
port = $PORT
unix_socket_directories = '$PG_DIR'
fsync = off
synchronous_commit = off
full_page_writes = off
EOF
if ! as_server "$BIN/pg_ctl" -D "$PG_DIR/data" -l "$PG_DIR/server.log" -w -t 60 start >/dev/null; then
    echo "error: the PostgreSQL test server did not start; its log:" >&2
    cat "$PG_DIR/server.log" >&2
    exit 1
fi
as_server "$BIN/createdb" -h 127.0.0.1 -p "$PORT" -U postgres surfclass_test

export SURFCLASS_TEST_POSTGRES="postgresql+psycopg2://postgres@127.0.0.1:$PORT/surfclass_test"
echo "PostgreSQL $("$BIN/pg_ctl" --version | awk '{print $3}') test server: $SURFCLASS_TEST_POSTGRES" >&2
"$@"
