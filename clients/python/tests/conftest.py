"""A real `servoarena serve` on a free loopback port for the remote tests (the release binary
the test command built)."""

import os
import subprocess

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
BINARY = os.environ.get("SERVOARENA_BIN", os.path.join(ROOT, "target", "release", "servoarena"))


@pytest.fixture(scope="session")
def server_url():
    proc = subprocess.Popen(
        [BINARY, "serve", "--bind", "127.0.0.1:0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        env={**os.environ, "RUST_LOG": "warn"},
        text=True,
    )
    line = proc.stdout.readline()
    url = line.strip().rsplit(" ", 1)[-1]
    assert url.startswith("http://127.0.0.1:"), line
    yield url
    proc.terminate()
    proc.wait(timeout=10)
