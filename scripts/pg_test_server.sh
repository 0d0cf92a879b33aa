#!/usr/bin/env bash
# A throw-away PostgreSQL server for the tests: `start` makes a cluster in a
# fresh temporary directory, starts it on a free loopback port and prints its
# URL (postgres://remora@127.0.0.1:PORT/remora); `stop DIR` stops it and
# deletes the directory. As root it runs the server as the `postgres` user
# (PostgreSQL refuses to run as root).
set -euo pipefail
bindir=""
for d in /usr/lib/postgresql/*/bin "$(dirname "$(command -v initdb 2>/dev/null || echo /nonexistent/x)")"; do
  if [ -x "$d/initdb" ] && [ -x "$d/pg_ctl" ] && [ -x "$d/createdb" ]; then bindir=$d; break; fi
done
[ -n "$bindir" ] || { echo "pg_test_server: no initdb/pg_ctl (install Debian's postgresql)" >&2; exit 2; }
as_pg() {
  if [ "$(id -u)" = 0 ]; then runuser -u postgres -- "$@"; else "$@"; fi
}
case "${1:-}" in
  start)
    dir=$(mktemp -d /tmp/remora-pg.XXXXXX)
    [ "$(id -u)" = 0 ] && chown postgres "$dir"
    port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
    as_pg "$bindir/initdb" -D "$dir/data" -U remora --auth=trust -E UTF8 >"$dir/initdb.log" 2>&1
    as_pg "$bindir/pg_ctl" -D "$dir/data" -l "$dir/server.log" -w -t 60 \
      -o "-p $port -k $dir -c listen_addresses=127.0.0.1 -c max_connections=200 -c fsync=off" start >/dev/null
    as_pg "$bindir/createdb" -h 127.0.0.1 -p "$port" -U remora remora
    echo "$dir" >"$dir/.dir"
    echo "postgres://remora@127.0.0.1:$port/remora $dir"
    ;;
  stop)
    dir=${2:?usage: pg_test_server.sh stop DIR}
    as_pg "$bindir/pg_ctl" -D "$dir/data" -m fast -w stop >/dev/null 2>&1 || true
    rm -rf "$dir"
    ;;
  *) echo "usage: pg_test_server.sh start | stop DIR" >&2; exit 2 ;;
esac
