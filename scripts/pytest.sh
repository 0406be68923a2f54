#!/usr/bin/env bash
# The Python package's tests, in three virtualenvs that install one wheel (maturin, release,
# built with no build isolation, so a machine that has fetched these once builds offline):
# - target/py-venv: the newest gymnasium and the rl extra (Stable-Baselines3, torch): every test
#   but test_ray.py, with Debian's chromium for the web page's test;
# - target/ray-venv: the rl and ray extras (Ray with RLlib, which pins gymnasium 1.2.2):
#   test_ray.py (a multi-node Ray cluster on this machine) and the env and vector-env tests;
# - target/floor-venv: gymnasium 1.1.0, the oldest the package declares: the env and vector-env
#   tests.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${PY_VENV:-target/py-venv}"
RAY_VENV="${RAY_VENV:-target/ray-venv}"
FLOOR_VENV="${FLOOR_VENV:-target/floor-venv}"
for v in "$VENV" "$RAY_VENV" "$FLOOR_VENV"; do [ -x "$v/bin/python" ] || python3 -m venv "$v"; done
"$VENV/bin/python" -c 'import maturin, numpy, gymnasium, pytest' 2>/dev/null \
    || "$VENV/bin/pip" install -q "maturin>=1.9.4,<2" numpy "gymnasium>=1.1,<2" pytest
rm -f target/wheels/servoarena-*.whl
PATH="$PWD/$VENV/bin:$PATH" maturin build -q --release --out target/wheels -m clients/python/Cargo.toml
wheel="$(ls target/wheels/servoarena-*.whl)"
install() { # venv, extras, more packages: the wheel just built, replacing what is installed, then what it needs
    "$1/bin/pip" install -q --force-reinstall --no-deps "$wheel"
    "$1/bin/pip" install -q "$wheel$2" pytest "${@:3}"
}
install "$VENV" "[rl]"
install "$RAY_VENV" "[rl,ray]"
install "$FLOOR_VENV" "" "gymnasium==1.1.0"
# The web page's test drives Debian's Chromium, headless.
if ! command -v chromium > /dev/null; then
    sudo=""; [ "$(id -u)" = 0 ] || sudo=sudo
    export DEBIAN_FRONTEND=noninteractive
    $sudo apt-get install -y -qq chromium > /dev/null \
        || { $sudo apt-get update -qq && $sudo apt-get install -y -qq chromium > /dev/null; }
fi
export SERVOARENA_BIN="$PWD/target/release/servoarena" RAY_USAGE_STATS_ENABLED=0
tests=clients/python/tests
for v in "$VENV" "$RAY_VENV" "$FLOOR_VENV"; do
    echo "$v: gymnasium $("$v/bin/python" -c 'import gymnasium; print(gymnasium.__version__)')"
done
"$VENV/bin/python" -m pytest -q "$tests" --ignore="$tests/test_ray.py"
"$RAY_VENV/bin/python" -m pytest -q "$tests/test_ray.py" "$tests/test_env.py" "$tests/test_vector.py"
"$FLOOR_VENV/bin/python" -m pytest -q "$tests/test_env.py" "$tests/test_vector.py"
