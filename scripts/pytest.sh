#!/usr/bin/env bash
# The Python package's tests: a virtualenv (target/py-venv) with maturin, numpy, gymnasium and
# pytest, `pip install './clients/python[rl]'` built with maturin (no build isolation, so a
# machine that has fetched these once builds offline; the rl extra brings Stable-Baselines3 and
# torch for servoarena.rl's tests), Debian's chromium for the web page's test, then pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${PY_VENV:-target/py-venv}"
[ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
"$VENV/bin/python" -c 'import maturin, numpy, gymnasium, pytest' 2>/dev/null \
    || "$VENV/bin/pip" install -q "maturin>=1.9.4,<2" numpy "gymnasium>=1.1,<2" pytest
PATH="$PWD/$VENV/bin:$PATH" "$VENV/bin/pip" install -q --no-build-isolation './clients/python[rl]'
# The web page's test drives Debian's Chromium, headless.
if ! command -v chromium > /dev/null; then
    sudo=""; [ "$(id -u)" = 0 ] || sudo=sudo
    export DEBIAN_FRONTEND=noninteractive
    $sudo apt-get install -y -qq chromium > /dev/null \
        || { $sudo apt-get update -qq && $sudo apt-get install -y -qq chromium > /dev/null; }
fi
SERVOARENA_BIN="$PWD/target/release/servoarena" "$VENV/bin/python" -m pytest -q clients/python/tests
