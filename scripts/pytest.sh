#!/usr/bin/env bash
# The Python package's tests, in three virtualenvs that install one wheel (maturin, release,
# built with no build isolation, so a machine that has fetched these once builds offline):
# - target/py-venv: the rl and ray extras (Stable-Baselines3, Ray with RLlib, which pins
#   gymnasium 1.2.2, and torch): every test, with Debian's chromium for the web page's test;
# - target/newest-venv: the newest gymnasium, no extras: the env and vector-env tests;
# - target/floor-venv: gymnasium 1.1.0, the oldest the package declares: the same tests.
# A fourth, target/client-venv, holds openapi-python-client, which generates a client from the
# server's document for test_generated_client.py.
# Only one of them holds torch (with its CUDA wheels, about 6 GB), fetched without pip's cache,
# so the run fits a machine with little free disk.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${PY_VENV:-target/py-venv}"
NEWEST_VENV="${NEWEST_VENV:-target/newest-venv}"
FLOOR_VENV="${FLOOR_VENV:-target/floor-venv}"
CLIENT_VENV="${CLIENT_VENV:-target/client-venv}"
for v in "$VENV" "$NEWEST_VENV" "$FLOOR_VENV" "$CLIENT_VENV"; do [ -x "$v/bin/python" ] || python3 -m venv "$v"; done
"$VENV/bin/python" -c 'import maturin, numpy, gymnasium, pytest' 2>/dev/null \
    || "$VENV/bin/pip" install -q "maturin>=1.9.4,<2" numpy "gymnasium>=1.1,<2" pytest
rm -f target/wheels/servoarena-*.whl
PATH="$PWD/$VENV/bin:$PATH" maturin build -q --release --out target/wheels -m clients/python/Cargo.toml
wheel="$(ls target/wheels/servoarena-*.whl)"
install() { # venv, extras, more packages: the wheel just built, replacing what is installed, then what it needs
    "$1/bin/pip" install -q --force-reinstall --no-deps "$wheel"
    "$1/bin/pip" install -q --no-cache-dir "$wheel$2" pytest "${@:3}"
}
install "$VENV" "[rl,ray]" openapi-spec-validator
install "$NEWEST_VENV" "" "gymnasium>=1.1,<2"
install "$FLOOR_VENV" "" "gymnasium==1.1.0"
"$CLIENT_VENV/bin/python" -c 'import openapi_python_client' 2>/dev/null \
    || "$CLIENT_VENV/bin/pip" install -q "openapi-python-client>=0.29,<0.30"
# The web page's test drives Debian's Chromium, headless.
if ! command -v chromium > /dev/null; then
    sudo=""; [ "$(id -u)" = 0 ] || sudo=sudo
    export DEBIAN_FRONTEND=noninteractive
    $sudo apt-get install -y -qq chromium > /dev/null \
        || { $sudo apt-get update -qq && $sudo apt-get install -y -qq chromium > /dev/null; }
fi
export SERVOARENA_BIN="$PWD/target/release/servoarena" RAY_USAGE_STATS_ENABLED=0 OPENAPI_CLIENT_VENV="$PWD/$CLIENT_VENV"
tests=clients/python/tests
for v in "$VENV" "$NEWEST_VENV" "$FLOOR_VENV"; do
    echo "$v: gymnasium $("$v/bin/python" -c 'import gymnasium; print(gymnasium.__version__)')"
done
"$VENV/bin/python" -m pytest -q "$tests"
for v in "$NEWEST_VENV" "$FLOOR_VENV"; do
    "$v/bin/python" -m pytest -q "$tests/test_env.py" "$tests/test_vector.py"
done
