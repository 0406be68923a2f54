#!/usr/bin/env bash
# Every test of the project, from a fresh clone: formatting, lints, the Rust tests in release mode
# (unit, paper cases, arm, episodes, end-to-end CLI and HTTP against the real binary), smoke runs
# of the benchmarks, schemathesis against the running server, and the Python package's pytest
# suite (both set up their own virtualenvs).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo fmt --all -- --check
cargo clippy --workspace --all-targets --release -- -D warnings
cargo test --release --workspace
./target/release/servoarena bench --iterations 2000 > /dev/null
./target/release/servoarena bench-envs --steps 2000 > /dev/null
./target/release/servoarena bench-http --steps 200 > /dev/null
./scripts/schemathesis.sh
./scripts/pytest.sh
