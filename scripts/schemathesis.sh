#!/usr/bin/env bash
# Property-based API tests: schemathesis generates requests from the served
# openapi.yaml (examples, coverage, fuzzing and stateful phases following the
# spec's links: create a study or a simulation, then read, cancel, retry it)
# and fails on any 5xx, a status code or content type the spec does not
# declare, or a response that does not match its schema. Bounded: a fresh
# server on a free loopback port, --max-examples per operation.
# /api/v1/events is left out: it is an event stream that stays open by
# design, which a request/response tool can only time out on; the Rust API
# tests (tests/api_e2e.rs) and the browser tests read it.
#   scripts/schemathesis.sh [BIN] [MAX_EXAMPLES]
set -euo pipefail
bin=${1:-target/release/remora}
n=${2:-25}
command -v st >/dev/null 2>&1 || pip install -q schemathesis
dir=$(mktemp -d)
"$bin" serve --bind 127.0.0.1:0 --db "sqlite://$dir/st.db" --threads 1 --job-timeout-s 10 \
  >"$dir/serve.out" 2>"$dir/serve.err" &
pid=$!
trap 'kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; rm -rf "$dir"' EXIT
for _ in $(seq 100); do
  addr=$(sed -n 's/.*listening on http:\/\/\([^ ]*\).*/\1/p' "$dir/serve.out")
  [ -n "$addr" ] && break
  sleep 0.1
done
[ -n "$addr" ] || { echo "the server did not start"; cat "$dir/serve.err"; exit 1; }
timeout 600 st run "http://$addr/openapi.yaml" -n "$n" --request-timeout 15 \
  --exclude-path /api/v1/events \
  --checks not_a_server_error,status_code_conformance,content_type_conformance,response_schema_conformance,response_headers_conformance \
  --generation-deterministic
# the server survived it and its database is consistent
python3 -c "import urllib.request,sys; urllib.request.urlopen('http://$addr/healthz', timeout=5)" \
  || { echo "the server is down after the run"; exit 1; }
