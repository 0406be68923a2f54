#!/usr/bin/env bash
# Runs `servoarena-bench bench` (ns per feature + L evaluation and per free-camera law step, for every
# feature set) on the `published` build (fat LTO) of this checkout, and writes its figures with the machine and
# the commit to docs/benchmarks/bench.md (BENCH_OUT=FILE writes FILE instead, BENCH_OUT= nothing).
# Usage: scripts/bench.sh [--iterations N]   (default 200000)
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -gt 0 ] || set -- --iterations 200000
cargo build --profile published -q -p servoarena-bench
python3 scripts/bench_report.py bench --bin "${CARGO_TARGET_DIR:-target}/published/servoarena-bench" \
    --out "${BENCH_OUT-docs/benchmarks/bench.md}" --command "scripts/bench.sh $*" -- "$@"
