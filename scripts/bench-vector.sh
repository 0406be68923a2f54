#!/usr/bin/env bash
# The vector env beside a busy learner (scripts/bench_vector.py): idle, beside one CPU-bound
# process and beside one per core, at n = 1, 16, 64, 256 on the three plants, beside one env
# stepped serially, gymnasium's SyncVectorEnv and EnvPool's Reacher-v5 in the same run. Builds
# the package with the `published` profile (fat LTO) into target/bench-venv (with EnvPool), and
# writes docs/benchmarks/bench-vector.md (BENCH_OUT=FILE writes FILE instead, BENCH_OUT= nothing).
# Usage: scripts/bench-vector.sh [--rounds R] [--seconds S] [--num-threads T]
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${VENV:-target/bench-venv}"
[ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
PY="$VENV/bin/python"
"$PY" -c 'import gymnasium, envpool, numpy, maturin' 2>/dev/null \
    || "$PY" -m pip install -q "gymnasium[mujoco]" "envpool==1.2.5" numpy "maturin>=1.9.4,<2"
PATH="$PWD/$VENV/bin:$PATH" MATURIN_PEP517_ARGS="--profile published" \
    "$PY" -m pip install -q --no-build-isolation --force-reinstall --no-deps ./clients/python
"$PY" scripts/bench_vector.py --write "${BENCH_OUT-docs/benchmarks/bench-vector.md}" \
    --command "scripts/bench-vector.sh $*" "$@"
