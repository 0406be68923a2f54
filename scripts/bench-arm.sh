#!/usr/bin/env bash
# Measures gymnasium's Reacher-v5 (the peer) and, when built, servoarena's envs in the same run,
# then prints each servoarena env's rate as a multiple of the peer's.
# Usage: scripts/bench-arm.sh [--steps N] [--seed S]   (arguments go to bench_peer.py)
set -euo pipefail
cd "$(dirname "$0")/.."

VENV="${VENV:-target/bench-venv}"
[ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
PY="$VENV/bin/python"
if ! "$PY" -c 'import gymnasium, mujoco, numpy' 2>/dev/null; then
    "$PY" -m pip install -q "gymnasium[mujoco]" numpy
fi

# The peer runs before and after ours; the ratio uses the mean of the two (this machine's rate
# drifts between runs).
peer="$("$PY" scripts/bench_peer.py "$@")"
echo "$peer"

BIN="${SERVOARENA:-target/release/servoarena}"
if [ ! -x "$BIN" ]; then
    echo "($BIN not built: peer only; build with cargo build --release)" >&2
    exit 0
fi
if ! ours="$("$BIN" bench-envs --json)"; then
    echo "error: '$BIN bench-envs --json' failed (is the subcommand in this build?)" >&2
    exit 1
fi
echo "$ours"
peer2="$("$PY" scripts/bench_peer.py "$@")"
echo "$peer2"

PEER_JSON="$peer" PEER2_JSON="$peer2" OURS="$ours" "$PY" - <<'EOF'
import json, os
peer = json.loads(os.environ["PEER_JSON"])
peer2 = json.loads(os.environ["PEER2_JSON"])
peer["steps_per_s"] = (peer["steps_per_s"] + peer2["steps_per_s"]) / 2
single = {}
for line in os.environ["OURS"].splitlines():
    try:
        row = json.loads(line)
    except ValueError:
        continue
    if isinstance(row, dict) and "env" in row and "steps_per_s" in row:
        if row.get("actions") in ("vector4", "pair"):
            # Four envs on the machine's cores, and two envs on two threads (the most the
            # cores give): against the same env alone, not the peer.
            ratio = row["steps_per_s"] / single[row["env"]]
            print(f'{row["env"]} ({row["actions"]}): {row["steps_per_s"]:.0f} env steps/s = {ratio:.2f}x the single env')
            continue
        single[row["env"]] = row["steps_per_s"] if row.get("actions") == "random" else single.get(row["env"], 0)
        ratio = row["steps_per_s"] / peer["steps_per_s"]
        print(f'{row["env"]} ({row.get("actions", "")}): {row["steps_per_s"]:.0f} steps/s = {ratio:.2f}x '
              f'{peer["peer"]} ({peer["steps_per_s"]:.0f})')
EOF
