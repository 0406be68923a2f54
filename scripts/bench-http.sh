#!/usr/bin/env bash
# Runs `servoarena-bench bench-http` (HTTP round trips per second from Rust and Python clients against
# the echo floor, scored evaluation steps, a 64-env batch, the memory of 1,000 idle sessions) on the
# `published` build (fat LTO) of this checkout, and writes its figures with the machine and the commit to
# docs/benchmarks/bench-http.md (BENCH_OUT=FILE writes FILE instead, BENCH_OUT= nothing).
# Usage: scripts/bench-http.sh [--steps N]   (default 20000)
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -gt 0 ] || set -- --steps 20000
cargo build --profile published -q -p servoarena-bench
python3 scripts/bench_report.py bench-http --bin "${CARGO_TARGET_DIR:-target}/published/servoarena-bench" \
    --out "${BENCH_OUT-docs/benchmarks/bench-http.md}" --command "scripts/bench-http.sh $*" -- "$@"
