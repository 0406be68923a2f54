#!/usr/bin/env bash
# Every test of the project, from a fresh clone: formatting, lints, the Rust tests (release profile:
# optimised, parallel codegen), smoke runs of the benchmarks, schemathesis against the running
# server, and the Python package's pytest suite (both set up their own virtualenvs).
# Every step runs even when an earlier one failed; a summary at the end gives each step's result
# and time, and the exit status is non-zero if any step failed. A step that needs an earlier one's
# output (the benchmark smokes need the binary) is skipped, and said so, when that one failed.
set -uo pipefail
cd "$(dirname "$0")/.."

names=() results=() times=()
failed=0
step() { # name, command...: run it, record its result and time
    local name="$1" start rc
    shift
    echo "=== $name"
    start=$(date +%s)
    "$@"
    rc=$?
    names+=("$name") times+=("$(($(date +%s) - start))")
    if [ "$rc" = 0 ]; then results+=("ok"); else results+=("FAILED (exit $rc)") failed=1; fi
    return "$rc"
}
skip() { # name, why
    echo "=== $1: skipped, $2"
    names+=("$1") times+=(0) results+=("skipped: $2") failed=1
}

step "cargo fmt --check" cargo fmt --all -- --check
step "cargo clippy" cargo clippy --workspace --all-targets --release -- -D warnings
built=1
step "cargo build" cargo build --release --workspace --bins || built=0
step "cargo test" cargo test --release --workspace
bench=target/release/servoarena-bench
if [ "$built" = 1 ]; then
    step "bench smoke" "$bench" bench --iterations 2000 > /dev/null
    step "bench-envs smoke" "$bench" bench-envs --steps 2000 > /dev/null
    step "bench-http smoke" "$bench" bench-http --steps 200 > /dev/null
    step "schemathesis" ./scripts/schemathesis.sh
else
    for s in "bench smoke" "bench-envs smoke" "bench-http smoke" "schemathesis"; do skip "$s" "no binary"; done
fi
step "pytest" ./scripts/pytest.sh

echo
echo "=== summary"
for i in "${!names[@]}"; do
    printf '%-20s %6ss  %s\n' "${names[$i]}" "${times[$i]}" "${results[$i]}"
done
if [ "$failed" = 0 ]; then echo "all steps passed"; else echo "some steps failed"; fi
exit "$failed"
