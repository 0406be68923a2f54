"""A client generated from the server's OpenAPI document by openapi-python-client runs an episode
against the real server, with `info` typed from the document, and matches the in-process env
step for step. The generator runs in its own virtualenv (scripts/pytest.sh makes it and names
it in OPENAPI_CLIENT_VENV), since its dependencies are not the package's."""

import json
import os
import subprocess
import sys
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import servoarena

VENV = os.environ.get("OPENAPI_CLIENT_VENV")

EPISODE = r'''
import json, sys
import attrs
from servoarena_client import Client
from servoarena_client.api.default import create_session, reset, step, delete_session
from servoarena_client.models import CreateSession, ResetRequest, StepRequest, Info
client = Client(base_url=sys.argv[1], raise_on_unexpected_status=True)
created = create_session.sync(client=client, body=CreateSession(env_id="ThreePoints-FreeCamera-v1"))
n = created.action_space.shape[0]
first = reset.sync(created.session_id, client=client, body=ResetRequest(seed=3))
assert isinstance(first.info, Info), type(first.info)
out = [{"obs": first.obs, "state_hash": first.info.state_hash}]
for i in range(5):
    # Multiples of 1/64 are exact in float32, as the in-process env takes them.
    s = step.sync(created.session_id, client=client, body=StepRequest(action=[(i + 1) / 64] * n))
    assert isinstance(s.info, Info), type(s.info)
    out.append({"obs": s.obs, "reward": s.reward, "state_hash": s.info.state_hash,
                "e2": s.info.e2, "step": s.info.step, "fields": sorted(f.name for f in attrs.fields(Info)),
                "bag": hasattr(s.info, "additional_properties")})
delete_session.sync(created.session_id, client=client)
print(json.dumps(out))
'''


@pytest.fixture(scope="module")
def generated(tmp_path_factory, server_url):
    if not VENV:
        pytest.skip("OPENAPI_CLIENT_VENV names no virtualenv with openapi-python-client (scripts/pytest.sh makes one)")
    root = tmp_path_factory.mktemp("generated")
    doc = root / "openapi.json"
    with urllib.request.urlopen(f"{server_url}/v1/openapi.json") as r:
        doc.write_bytes(r.read())
    tool = Path(VENV) / "bin" / "openapi-python-client"
    run = subprocess.run(
        [tool, "generate", "--path", doc, "--output-path", root / "servoarena_client", "--meta", "none"],
        capture_output=True, text=True, timeout=120,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    # The one route it leaves out is the run's PNG figure (it generates no binary responses).
    warnings = [line for line in run.stdout.splitlines() if line.startswith("WARNING")]
    assert all("/{figure}" in w for w in warnings), run.stdout
    return root


def test_a_generated_client_runs_an_episode_with_a_typed_info(generated, server_url):
    python = Path(VENV) / "bin" / "python"
    run = subprocess.run(
        [python, "-c", EPISODE, server_url],
        capture_output=True, text=True, timeout=120, env={**os.environ, "PYTHONPATH": str(generated)},
    )
    assert run.returncode == 0, run.stderr
    remote = json.loads(run.stdout)
    # Every key of the info is a typed attribute, and there is no untyped bag beside them.
    env = servoarena.make("ThreePoints-FreeCamera-v1", normalize_actions=False)
    obs, info = env.reset(seed=3)
    local = [(obs, info)]
    for i in range(5):
        obs, reward, _, _, info = env.step(np.full(env.action_space.shape, (i + 1) / 64, np.float32))
        local.append((obs, info, reward))
    assert all(r["fields"] == sorted(info) and not r["bag"] for r in remote[1:]), remote[1]
    for k, (r, l) in enumerate(zip(remote, local)):
        assert r["state_hash"] == l[1]["state_hash"], k
        np.testing.assert_array_equal(np.asarray(r["obs"], np.float32), l[0])
        if k:
            assert (r["step"], r["e2"], r["reward"]) == (l[1]["step"], l[1]["e2"], l[2])
