#!/usr/bin/env bash
# servoarena's Python package against gymnasium's MuJoCo Reacher-v5 in one process
# (scripts/bench_python.py): single-env rates, the Python-boundary cost per step, and a 4-env
# vector env. Builds the package with the `published` profile (fat LTO) into target/bench-venv (with gymnasium[mujoco]), and writes the
# figures with the machine, the commit and the load during the run to
# docs/benchmarks/bench-python.md (BENCH_OUT=FILE writes FILE instead, BENCH_OUT= nothing).
# Usage: scripts/bench-python.sh [--steps N] [--rounds R] [--seed S] [--runs K]
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${VENV:-target/bench-venv}"
[ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
PY="$VENV/bin/python"
"$PY" -c 'import gymnasium, mujoco, numpy, maturin' 2>/dev/null \
    || "$PY" -m pip install -q "gymnasium[mujoco]" numpy "maturin>=1.9.4,<2"
PATH="$PWD/$VENV/bin:$PATH" MATURIN_PEP517_ARGS="--profile published --features bench" \
    "$PY" -m pip install -q --no-build-isolation --force-reinstall --no-deps ./clients/python
"$PY" scripts/bench_python.py --write "${BENCH_OUT-docs/benchmarks/bench-python.md}" \
    --command "scripts/bench-python.sh $*" "$@"
