"""The env's own description in Python: the dict the server serves, and the text the CLI prints,
for the in-process env and the remote one alike."""

import json
import subprocess
import urllib.request

import pytest

import servoarena
from conftest import BINARY

IDS = servoarena.env_ids()


def served(url, env_id):
    with urllib.request.urlopen(f"{url}/v1/envs/{env_id}") as r:
        return json.load(r)


@pytest.fixture(scope="module")
def cli_text():
    return subprocess.run([BINARY, "envs", "--full"], check=True, capture_output=True, text=True).stdout


@pytest.mark.parametrize("env_id", IDS)
def test_the_description_is_the_servers_and_the_text_the_clis(server_url, cli_text, env_id):
    local = servoarena.make(env_id)
    remote = servoarena.remote(server_url, env_id)
    try:
        d = served(server_url, env_id)
        assert local.description == d["description"]
        assert remote.description == d["description"]
        assert [t["code"] for t in local.description["termination"]] == [t["code"] for t in d["termination"]]
        assert local.description_text == remote.description_text
        assert local.description_text in cli_text
        assert local.description_text.startswith(f"# {env_id} (spec {local.spec_hash})")
    finally:
        local.close()
        remote.close()


def test_a_config_is_described_with_its_values():
    env = servoarena.make("Sphere-FreeCamera-v1", max_steps=123, pixel_noise=0.5)
    try:
        d = env.description
        assert d["time_limit"]["max_steps"] == 123
        assert {a["name"]: a["value"] for a in d["arguments"]}["pixel_noise"] == 0.5
        assert d["spec_hash"] == env.spec_hash
        assert "max_steps = 123 steps" in env.description_text
    finally:
        env.close()
