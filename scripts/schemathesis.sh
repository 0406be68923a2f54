#!/usr/bin/env bash
# schemathesis (PyPI) against the real server's /v1/openapi.json, with every check and its
# stateful phase, authenticated with a bearer token: over 1,000 generated requests, none may get
# a 5xx, an undocumented status or a response that violates the schema; bodies the schema
# refuses must be refused, and bodies it allows accepted, but for a 422 where the env refuses what
# no schema can state (scripts/schemathesis.toml says which operations).
# Sets up its own virtualenv (target/st-venv) on first use.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${ST_VENV:-target/st-venv}"
[ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
"$VENV/bin/python" -c 'import schemathesis' 2>/dev/null || "$VENV/bin/pip" install -q "schemathesis>=4,<5"

# The binary under test: SERVOARENA_BIN, as for the Rust tests, else this checkout's release build.
bin="${SERVOARENA_BIN:-./target/release/servoarena}"
mkdir -p target
out="$(mktemp)"
db="$(mktemp -d)"
# One stored run, so that the run, episode and figure routes have something to find.
"$bin" eval --env ThreePoints-FreeCamera-v1 --controller s_sp --episodes 3 \
    --db "$db/servoarena.db" > /dev/null
token="$("$bin" token create --name schemathesis --db "$db/servoarena.db" |
    python3 -c 'import json, sys; print(json.load(sys.stdin)["token"])')"
# Every request comes from this one address: it may hold the whole anonymous capacity (full, it
# answers 429), and a TTL longer than the run keeps the stateful phase's sessions from expiring
# under it (a 410 there is not an answer to its request). The one token may start and run as
# many evaluations as the generated requests ask for, with plain sessions beside them (the rate
# limit, the token's share and the fairness rule have their own tests).
"$bin" serve --bind 127.0.0.1:0 --db "$db/servoarena.db" --session-ttl 600 \
    --max-sessions-per-client 1024 --max-envs-per-client 8192 --evaluations-per-hour 1000000 \
    --max-evaluations-per-token 256 --allow-simulators-during-evaluations > "$out" 2> /dev/null &
server=$!
trap 'kill $server 2> /dev/null || true; rm -rf "$out" "$db"' EXIT
for _ in $(seq 100); do grep -q listening "$out" && break; sleep 0.1; done
url="$(awk '{print $NF}' "$out")"

"$VENV/bin/schemathesis" --config-file scripts/schemathesis.toml run "$url/v1/openapi.json" \
    --header "Authorization: Bearer $token" --checks all --phases examples,coverage,fuzzing,stateful --max-examples 80 --seed 1 \
    --warnings off > target/schemathesis.log 2>&1 \
    || { tail -80 target/schemathesis.log; exit 1; }
grep -E "generated" target/schemathesis.log
n="$(grep -oE '[0-9]+ generated' target/schemathesis.log | grep -oE '[0-9]+' | head -1)"
[ "$n" -ge 1000 ] || { echo "only $n generated cases (want at least 1000)"; exit 1; }
