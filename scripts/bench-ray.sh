#!/usr/bin/env bash
# servoarena on a multi-node Ray cluster on this machine (scripts/bench_ray.py): rollouts on one
# node and on two, the Ray path's overhead per episode, and RLlib's sampling rate beside the same
# RLlib on gymnasium's MuJoCo Reacher-v5. Uses the virtualenv scripts/pytest.sh sets up
# (target/py-venv, with the ray extra), adding MuJoCo, and writes docs/benchmarks/bench-ray.md
# (BENCH_OUT=FILE writes FILE instead, BENCH_OUT= nothing). Run scripts/pytest.sh first; the
# package is built again there with the `published` profile (fat LTO), as every figure is.
# Usage: scripts/bench-ray.sh [--episodes N] [--rounds R] [--sample-steps S]
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${PY_VENV:-target/py-venv}"
[ -x "$VENV/bin/python" ] || { echo "no $VENV: run scripts/pytest.sh first" >&2; exit 1; }
# gymnasium's MuJoCo extra at the version RLlib pinned, so that the pin stays.
gym="$("$VENV/bin/python" -c 'import gymnasium; print(gymnasium.__version__)')"
"$VENV/bin/python" -c 'import mujoco, imageio' 2>/dev/null || "$VENV/bin/pip" install -q "gymnasium[mujoco]==$gym"
PATH="$PWD/$VENV/bin:$PATH" MATURIN_PEP517_ARGS="--profile published" \
    "$VENV/bin/pip" install -q --no-build-isolation --force-reinstall --no-deps ./clients/python
RAY_USAGE_STATS_ENABLED=0 "$VENV/bin/python" scripts/bench_ray.py \
    --write "${BENCH_OUT-docs/benchmarks/bench-ray.md}" --command "scripts/bench-ray.sh $*" "$@"
