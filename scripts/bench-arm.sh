#!/usr/bin/env bash
# Runs `servoarena-bench bench-envs` between two runs of gymnasium's MuJoCo Reacher-v5 (the peer, in a
# virtualenv this script makes), prints each servoarena env's rate as a multiple of the peer's,
# and writes the figures with the machine and the commit to docs/benchmarks/bench-envs.md
# (BENCH_OUT=FILE writes FILE instead, BENCH_OUT= nothing). The binary is this checkout's
# `published` build (fat LTO, built first), or $SERVOARENA_BENCH.
# Usage: scripts/bench-arm.sh [--steps N] [--seed S] [--envs-steps M]
#   N, S: the peer's steps (default 20000) and seed; M: steps of each bench-envs figure (100000)
set -euo pipefail
cd "$(dirname "$0")/.."

VENV="${VENV:-target/bench-venv}"
[ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
PY="$VENV/bin/python"
if ! "$PY" -c 'import gymnasium, mujoco, numpy' 2>/dev/null; then
    "$PY" -m pip install -q "gymnasium[mujoco]" numpy
fi

[ $# -gt 0 ] || set -- --steps 20000 --envs-steps 100000
if [ -z "${SERVOARENA_BENCH:-}" ]; then
    cargo build --profile published -q -p servoarena-bench
fi
BIN="${SERVOARENA_BENCH:-${CARGO_TARGET_DIR:-target}/published/servoarena-bench}"
"$PY" scripts/bench_arm.py --bin "$BIN" --out "${BENCH_OUT-docs/benchmarks/bench-envs.md}" \
    --command "scripts/bench-arm.sh $*" "$@"
