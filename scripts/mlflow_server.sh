#!/usr/bin/env bash
# A shared MLflow tracking server: PostgreSQL for runs and registered models, artifacts served
# (proxied) by the server itself, everything under one folder of the project.
#
#   scripts/mlflow_server.sh start [mlflow server options]   # in the foreground; Ctrl-C stops both
#   scripts/mlflow_server.sh stop                            # from another shell
#   scripts/mlflow_server.sh pg-bindir                       # where PostgreSQL's programs are (exit 1: none)
#
# Settings (environment variables):
#   MLFLOW_SERVER_DIR  the folder (default data/mlflow-server): postgres/ (the database, and
#                      its unix socket: PostgreSQL listens on no TCP port), artifacts/, logs
#   MLFLOW_HOST        the address the server listens on (default 127.0.0.1: this machine only)
#   MLFLOW_PORT        its port (default 5000)
#   MLFLOW_WORKERS     its worker processes (default 2)
#   MLFLOW_ALLOWED_HOSTS  the Host headers it accepts (MLflow's --allowed-hosts), for a server
#                      reached by name: 'mlflow.example.org:*,localhost:*' (replaces MLflow's
#                      default, localhost and private IPs)
#   MLFLOW_PG_USER     as root: the unprivileged user PostgreSQL runs as (default cbet-postgres,
#                      created if missing); PostgreSQL refuses to run as root
#   MLFLOW_PG_PORT     the number in the socket's name (default 5432)
#   PG_BINDIR          PostgreSQL's programs (default: the newest /usr/lib/postgresql/<ver>/bin)
#   MLFLOW_SERVER_ENABLE_JOB_EXECUTION  MLflow's GenAI job runners (default false here: eight
#                      more processes this project does not use)
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
DIR="${MLFLOW_SERVER_DIR:-$ROOT/data/mlflow-server}"
HOST="${MLFLOW_HOST:-127.0.0.1}"
PORT="${MLFLOW_PORT:-5000}"
WORKERS="${MLFLOW_WORKERS:-2}"
PG_PORT="${MLFLOW_PG_PORT:-5432}"
PG_ROLE=mlflow  # the database's superuser and the database MLflow uses

die() { echo "mlflow_server.sh: $*" >&2; exit 1; }

pg_bindir() {
    if [ -n "${PG_BINDIR:-}" ]; then
        [ -x "$PG_BINDIR/initdb" ] && echo "$PG_BINDIR" && return 0
        return 1
    fi
    local dir
    dir="$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -n 1)"  # Debian's layout
    if [ -n "$dir" ] && [ -x "$dir/initdb" ]; then
        echo "$dir"
    elif command -v initdb >/dev/null 2>&1; then
        dirname "$(command -v initdb)"
    else
        return 1
    fi
}

case "${1:-start}" in
    pg-bindir) pg_bindir; exit ;;
    start | stop) ;;
    *) die "unknown command '$1' (start, stop or pg-bindir)" ;;
esac
COMMAND="${1:-start}"
shift || true

BIN="$(pg_bindir)" || die "PostgreSQL is not installed: run 'make setup' (scripts/install_system_deps.sh) or set PG_BINDIR"
if [ "$COMMAND" = stop ] && [ ! -d "$DIR" ]; then
    exit 0  # never started
fi
mkdir -p "$DIR"
DIR="$(cd "$DIR" && pwd)"
PGDATA="$DIR/postgres"
SOCKET_DIR="$PGDATA"  # the socket lives in the 0700 data folder: only its owner (and root) reach it
PIDFILE="$DIR/mlflow-server.pid"

# As root, PostgreSQL's programs run as an unprivileged user who owns the data folder.
if [ "$(id -u)" -eq 0 ]; then
    PG_USER="${MLFLOW_PG_USER:-cbet-postgres}"
    as_pg() { (cd / && runuser -u "$PG_USER" -- "$@"); }
else
    PG_USER="$(id -un)"
    as_pg() { "$@"; }
fi

pg_running() { [ -f "$PGDATA/PG_VERSION" ] && as_pg "$BIN/pg_ctl" -D "$PGDATA" status >/dev/null 2>&1; }

stop_all() {
    if [ -f "$PIDFILE" ]; then
        local pid
        pid="$(cat "$PIDFILE")"
        if kill -0 "$pid" 2>/dev/null; then
            kill -TERM -- "-$pid" 2>/dev/null || kill -TERM "$pid" 2>/dev/null || true  # its process group: uvicorn's workers too
            for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
            kill -KILL -- "-$pid" 2>/dev/null || true
        fi
        rm -f "$PIDFILE"
    fi
    if pg_running; then
        as_pg "$BIN/pg_ctl" -D "$PGDATA" -m fast -w stop >/dev/null 2>&1 || true  # another stop may be at it
        pg_running || echo "PostgreSQL in $PGDATA stopped"
    fi
}

if [ "$COMMAND" = stop ]; then
    stop_all
    exit 0
fi

# ------------------------------------------------------------------ start
[ "${#SOCKET_DIR}" -le 90 ] || die "the folder $SOCKET_DIR is too long for a unix socket path (at most 90 characters): set MLFLOW_SERVER_DIR to a shorter one"
case "$DIR" in *"'"* | *" "*) die "MLFLOW_SERVER_DIR may not hold spaces or quotes: $DIR" ;; esac
if [ -f "$PIDFILE" ] && kill -0 "$(cat "$PIDFILE")" 2>/dev/null; then
    die "an MLflow server of $DIR runs already (pid $(cat "$PIDFILE")); 'scripts/mlflow_server.sh stop' stops it"
fi
MLFLOW="$(command -v mlflow || true)"
[ -n "$MLFLOW" ] || MLFLOW="$ROOT/.venv/bin/mlflow"
[ -x "$MLFLOW" ] || die "mlflow is not installed: run 'make setup'"

if [ "$(id -u)" -eq 0 ] && ! id -u "$PG_USER" >/dev/null 2>&1; then
    useradd --system --no-create-home --home-dir /nonexistent --shell /usr/sbin/nologin "$PG_USER"
    echo "created the system user $PG_USER to run PostgreSQL"
fi
mkdir -p "$DIR/artifacts" "$PGDATA"
touch "$DIR/postgres.log"
if [ "$(id -u)" -eq 0 ]; then
    chown "$PG_USER:" "$PGDATA" "$DIR/postgres.log"
fi
chmod 0700 "$PGDATA"
as_pg test -w "$PGDATA" || die "$PG_USER cannot reach $PGDATA: every folder above it must be searchable by it (chmod o+x)"

if [ ! -f "$PGDATA/PG_VERSION" ]; then
    echo "creating the PostgreSQL database in $PGDATA"
    # trust on the socket only: it sits in a folder no other user can enter; no TCP login at all
    as_pg "$BIN/initdb" -D "$PGDATA" -U "$PG_ROLE" --encoding=UTF8 --no-locale \
        --auth-local=trust --auth-host=reject >/dev/null
    printf "\n# scripts/mlflow_server.sh: a unix socket only, no TCP port\nlisten_addresses = ''\n" >>"$PGDATA/postgresql.conf"
fi

trap 'trap - EXIT INT TERM HUP; stop_all' EXIT INT TERM HUP
if pg_running; then
    echo "PostgreSQL in $PGDATA runs already: using it"
else
    as_pg "$BIN/pg_ctl" -D "$PGDATA" -l "$DIR/postgres.log" -w -t 60 \
        -o "-c listen_addresses='' -k '$SOCKET_DIR' -p $PG_PORT" start >/dev/null \
        || { tail -n 20 "$DIR/postgres.log" >&2; die "PostgreSQL did not start (log: $DIR/postgres.log)"; }
fi
PSQL=("$BIN/psql" -h "$SOCKET_DIR" -p "$PG_PORT" -U "$PG_ROLE" -d postgres -qtA)
if [ -z "$(as_pg "${PSQL[@]}" -c "SELECT 1 FROM pg_database WHERE datname = '$PG_ROLE'")" ]; then
    as_pg "${PSQL[@]}" -c "CREATE DATABASE $PG_ROLE"
fi

# psycopg2 named: SQLAlchemy 2.1 would pick psycopg 3 for a bare postgresql://
BACKEND="postgresql+psycopg2://$PG_ROLE@/$PG_ROLE?host=$SOCKET_DIR&port=$PG_PORT"
ARGS=(server --backend-store-uri "$BACKEND" --serve-artifacts --artifacts-destination "$DIR/artifacts"
      --host "$HOST" --port "$PORT" --workers "$WORKERS")
[ -z "${MLFLOW_ALLOWED_HOSTS:-}" ] || ARGS+=(--allowed-hosts "$MLFLOW_ALLOWED_HOSTS")
export MLFLOW_SERVER_ENABLE_JOB_EXECUTION="${MLFLOW_SERVER_ENABLE_JOB_EXECUTION:-false}"
echo "MLflow server on http://$HOST:$PORT (runs in PostgreSQL under $PGDATA, artifacts in $DIR/artifacts); Ctrl-C stops it"
# its own session (setsid): stop_all ends the whole process group, the server's workers too
setsid "$MLFLOW" "${ARGS[@]}" "$@" &
echo $! >"$PIDFILE"
set +e
wait $!
STATUS=$?
exit $STATUS
