#!/usr/bin/env bash
# schemathesis (PyPI) against the real server's /v1/openapi.json: over 1,000 generated requests,
# none may get a 5xx, an undocumented status, or a response that violates the schema.
# Sets up its own virtualenv (target/st-venv) on first use.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${ST_VENV:-target/st-venv}"
[ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
"$VENV/bin/python" -c 'import schemathesis' 2>/dev/null || "$VENV/bin/pip" install -q "schemathesis>=4,<5"

out="$(mktemp)"
db="$(mktemp -d)"
# One stored run, so that the run, episode and figure routes have something to find.
./target/release/servoarena eval --env ThreePoints-FreeCamera-v1 --controller s_sp --episodes 3 \
    --db "$db/servoarena.db" > /dev/null
./target/release/servoarena serve --bind 127.0.0.1:0 --db "$db/servoarena.db" > "$out" 2> /dev/null &
server=$!
trap 'kill $server 2> /dev/null || true; rm -rf "$out" "$db"' EXIT
for _ in $(seq 100); do grep -q listening "$out" && break; sleep 0.1; done
url="$(awk '{print $NF}' "$out")"

"$VENV/bin/schemathesis" run "$url/v1/openapi.json" \
    --checks not_a_server_error,response_schema_conformance,status_code_conformance,content_type_conformance \
    --phases examples,coverage,fuzzing --max-examples 80 --seed 1 --warnings off > target/schemathesis.log 2>&1 \
    || { tail -80 target/schemathesis.log; exit 1; }
grep -E "generated" target/schemathesis.log
n="$(grep -oE '[0-9]+ generated' target/schemathesis.log | grep -oE '[0-9]+')"
[ "$n" -ge 1000 ] || { echo "only $n generated cases (want at least 1000)"; exit 1; }
