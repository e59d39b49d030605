#!/usr/bin/env bash
# A throw-away PostgreSQL server for the store's tests, from Debian's postgresql package:
# initdb into a fresh directory under /tmp, Unix socket only (listen_addresses='', no TCP),
# trust authentication for the superuser "postgres", durability off (the tests' data is
# disposable; REACH_PG_DURABLE=1 keeps the server's defaults, fsync on, for benchmarks). As
# root it runs the server as the postgres user, since initdb refuses root.
#
#   pg_test_server.sh start STATE [WATCH_PID]   start one; STATE gets "url=..." and "base=..."
#   pg_test_server.sh stop STATE                stop the one STATE names and remove its files
#
# A watchdog stops the server when WATCH_PID (default: the caller, e.g. ctest) is gone, so a
# crashed or killed test run leaves no server behind. When it cannot start one, STATE gets
# "error=<why>", the reason goes to stderr, and the exit status is 1.
set -uo pipefail

cmd=${1:-}
state=${2:-}
[ -n "$cmd" ] && [ -n "$state" ] || { echo "usage: $0 start|stop STATE [WATCH_PID]" >&2; exit 2; }

as_server=()
if [ "$(id -u)" -eq 0 ]; then as_server=(runuser -u postgres --); fi

stop_from_state() {
  [ -f "$state" ] || return 0
  local base
  base=$(sed -n 's/^base=//p' "$state")
  if [ -n "$base" ] && [ -d "$base/data" ]; then
    "${as_server[@]}" "$bindir/pg_ctl" -D "$base/data" -m fast -w -t 30 stop >/dev/null 2>&1 || true
  fi
  [ -n "$base" ] && case "$base" in /tmp/reach-pg-*) rm -rf "$base" ;; esac
  rm -f "$state"
}

fail() {
  mkdir -p "$(dirname "$state")"
  local why
  why=$(printf '%s' "$*" | tr '\n' ' ')
  printf 'error=%s\n' "$why" >"$state"
  echo "pg_test_server: $*" >&2
  exit 1
}

bindir=${REACH_PG_BINDIR:-$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -n 1)}

case "$cmd" in
  stop)
    stop_from_state
    exit 0
    ;;
  start) ;;
  *) echo "usage: $0 start|stop STATE [WATCH_PID]" >&2; exit 2 ;;
esac

watch=${3:-$PPID}
stop_from_state  # a server a previous run left
[ -n "$bindir" ] && [ -x "$bindir/initdb" ] && [ -x "$bindir/pg_ctl" ] ||
  fail "no PostgreSQL server binaries (initdb, pg_ctl) in ${bindir:-/usr/lib/postgresql/*/bin}: install Debian's postgresql package (scripts/install-deps does)"
if [ "$(id -u)" -eq 0 ]; then
  id postgres >/dev/null 2>&1 ||
    fail "running as root, and initdb refuses root, but there is no postgres user to run it as (Debian's postgresql package creates one)"
  command -v runuser >/dev/null || fail "running as root without runuser to start the server as the postgres user"
fi

base=$(mktemp -d /tmp/reach-pg-XXXXXX) || fail "mktemp -d /tmp/reach-pg-XXXXXX failed"
chmod 755 "$base"
[ "$(id -u)" -eq 0 ] && chown postgres: "$base"
if ! "${as_server[@]}" "$bindir/initdb" -D "$base/data" -U postgres --auth=trust -E UTF8 --no-locale --no-sync \
    >"$base/initdb.log" 2>&1; then
  why=$(tail -n 3 "$base/initdb.log")
  rm -rf "$base"
  fail "initdb failed: $why"
fi
settings="-c listen_addresses='' -k $base -c max_connections=60"
[ "${REACH_PG_DURABLE:-0}" = 1 ] || settings+=" -c fsync=off -c synchronous_commit=off -c full_page_writes=off"
if ! "${as_server[@]}" "$bindir/pg_ctl" -D "$base/data" -l "$base/server.log" -w -t 60 -o "$settings" \
    start >"$base/pg_ctl.log" 2>&1; then
  why=$(tail -n 3 "$base/server.log" 2>/dev/null || tail -n 3 "$base/pg_ctl.log")
  rm -rf "$base"
  fail "the server did not start: $why"
fi

# The watchdog: detached, it outlives this script and ends with the process it watches.
setsid bash -c '
  while kill -0 "$1" 2>/dev/null && [ -e "$2/data/postmaster.pid" ]; do sleep 1; done
  if [ -e "$2/data/postmaster.pid" ]; then
    '"${as_server[*]}"' "$3/pg_ctl" -D "$2/data" -m immediate -w stop >/dev/null 2>&1
    rm -rf "$2"
  fi' watchdog "$watch" "$base" "$bindir" </dev/null >/dev/null 2>&1 &

mkdir -p "$(dirname "$state")"
printf 'url=postgresql://postgres@/postgres?host=%s\nbase=%s\n' "$base" "$base" >"$state"
echo "pg_test_server: PostgreSQL $("$bindir/postgres" --version | awk '{print $3}') on the Unix socket in $base"
