"""A real `servoarena serve` on a free loopback port for the remote tests (the release binary
the test command built)."""

import os
import subprocess

import numpy as np
import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
BINARY = os.environ.get("SERVOARENA_BIN", os.path.join(ROOT, "target", "release", "servoarena"))


@pytest.fixture(scope="session")
def server_db(tmp_path_factory):
    """The leaderboard database of the session's server."""
    return str(tmp_path_factory.mktemp("db") / "servoarena.db")


def serve(db, *flags):
    """Starts the binary on a free port with extra `serve` flags; (process, url)."""
    proc = subprocess.Popen(
        [BINARY, "serve", "--bind", "127.0.0.1:0", "--db", db, *flags],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        env={**os.environ, "RUST_LOG": "warn"},
        text=True,
    )
    line = proc.stdout.readline()
    url = line.strip().rsplit(" ", 1)[-1]
    assert url.startswith("http://127.0.0.1:"), line
    return proc, url


@pytest.fixture(scope="session")
def server_url(server_db):
    proc, url = serve(server_db)
    yield url
    proc.terminate()
    proc.wait(timeout=10)


def same(a, b):
    """Deep equality of infos, observations and step results: numpy arrays bit for bit, dicts key
    by key, tuples item by item."""
    if isinstance(a, dict) or isinstance(b, dict):
        return isinstance(a, dict) and isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, tuple) or isinstance(b, tuple):
        return type(a) is type(b) and len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        if a.dtype == object or b.dtype == object:
            return a.shape == b.shape and all(same(x, y) for x, y in zip(a.ravel(), b.ravel()))
        return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    return type(a) is type(b) and a == b


def same_episodes(a, b):
    """Whether two rollouts' results agree on everything but where they ran."""
    strip = lambda rs: [{k: v for k, v in r.items() if k != "node_id"} for r in rs]  # noqa: E731
    return strip(a) == strip(b)


def out_of_date(env_id):
    """What gymnasium.make of ``env_id`` warns: that a v1 id is out of date (v2 is registered), and
    nothing for the newest version."""
    import contextlib

    if env_id.endswith("-v1"):
        return pytest.warns(DeprecationWarning, match="out of date")
    return contextlib.nullcontext()
