#!/usr/bin/env bash
# A real training run on the native vector env and on DummyVecEnv (scripts/bench_train.py):
# builds the package with the `published` profile (fat LTO) into the rl virtualenv the tests use
# (target/py-venv, with Stable-Baselines3 and torch; scripts/pytest.sh makes it) and writes
# docs/benchmarks/bench-train.md (BENCH_OUT=FILE writes FILE instead, BENCH_OUT= nothing).
# Usage: scripts/bench-train.sh [--rounds R] [--steps N]
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${PY_VENV:-target/py-venv}"
PY="$VENV/bin/python"
"$PY" -c 'import stable_baselines3, torch, maturin' \
    || { echo "$VENV lacks the rl extra: run scripts/pytest.sh once" >&2; exit 1; }
PATH="$PWD/$VENV/bin:$PATH" MATURIN_PEP517_ARGS="--profile published" \
    "$PY" -m pip install -q --no-build-isolation --force-reinstall --no-deps ./clients/python
"$PY" scripts/bench_train.py --write "${BENCH_OUT-docs/benchmarks/bench-train.md}" \
    --command "scripts/bench-train.sh $*" "$@"
