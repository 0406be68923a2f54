"""Scored evaluations from Python: a built-in law driven through the server's evaluation session
scores exactly as the same law evaluated in-process by `servoarena eval`; tokens are required;
an abandoned evaluation stores nothing, nor does one whose token is revoked while it runs."""

import json
import subprocess

import numpy as np
import pytest

import servoarena
from servoarena.client import Client, RemoteStateError, RemoteValueError

from conftest import BINARY


def cli(db, *args):
    return subprocess.run([BINARY, *args, "--db", db], check=True, capture_output=True, text=True).stdout


@pytest.fixture(scope="module")
def token(server_db, server_url):
    return json.loads(cli(server_db, "token", "create", "--name", "pytest-evaluate"))["token"]


def runs(url):
    return Client(url).request("GET", "/v1/info")["leaderboard_runs"]


@pytest.mark.parametrize(
    "env_id, law",
    [("ThreePoints-Arm-v1", "s_pp/mean"), ("CCTarget-FreeCamera-v1", "default"), ("FourPoints-FreeCamera-v2", "default")],
)
def test_a_builtin_driven_over_http_scores_as_it_does_in_process(server_url, server_db, token, env_id, law):
    # The policy steps a local env beside the server's, on the public seeds the server announces,
    # and sends the built-in law's actions: the server must see the same episodes.
    local = servoarena.make(env_id, normalize_actions=False)
    policy_law = servoarena.baseline(law, local)
    state = {"resets": 0}

    def on_reset(episode, seed, obs, info):
        assert seed == 1_000_000 + episode
        local_obs, _ = local.reset(seed=seed)
        assert np.array_equal(local_obs, obs)
        state["obs"], state["resets"] = local_obs, state["resets"] + 1

    def policy(obs, info):
        assert np.array_equal(obs, state["obs"])
        action = policy_law(state["obs"])
        state["obs"] = local.step(action)[0]
        return action

    result = servoarena.evaluate(
        policy, env_id, url=server_url, token=token, controller_name=f"python {law}", episodes=5, on_reset=on_reset,
        normalize_actions=False,
    )
    assert state["resets"] == 5
    expected = json.loads(cli(server_db, "eval", "--json", "--env", env_id, "--controller", law, "--episodes", "5"))
    assert result["run"]["aggregate"] == expected["aggregate"]
    assert result["run"]["controller"] == f"python {law}"
    assert result["run"]["controller_kind"] == "external"
    assert len(result["episodes"]) == 5
    for got, want in zip(result["episodes"], expected["episodes"]):
        got = dict(got)
        assert got.pop("seed") == 1_000_000 + got["episode"]
        assert got == want
        # v2 scores how the pose settled, on both sides alike; v1 does not.
        assert ("settle" in got) == env_id.endswith("-v2")
    assert result["run"]["aggregate"]["successes"] >= 4


def test_actions_are_normalised_by_default_as_on_the_envs(server_url, token):
    zero = lambda obs: np.zeros(6, dtype=np.float32)  # noqa: E731  (obs-only: adapted)
    result = servoarena.evaluate(
        zero, "Sphere-FreeCamera-v1", url=server_url, token=token, controller_name="python zeros", episodes=1,
    )
    assert result["episodes"][0]["path_length"] == 0.0
    assert result["episodes"][0]["reason"] == "time_limit"


def test_no_token_a_bad_token_and_a_failing_policy_store_nothing(server_url, token):
    before = runs(server_url)
    open_before = Client(server_url).request("GET", "/v1/info")["evaluations"]
    for bad in (None, "sa_not_a_token"):
        with pytest.raises(RemoteValueError) as e:
            servoarena.evaluate(lambda o, i: np.zeros(6), "Sphere-FreeCamera-v1", url=server_url, token=bad,
                                controller_name="x", episodes=1)
        assert (e.value.status, e.value.code) == (401, "unauthorized")
    calls = []

    def broken(obs, info):
        calls.append(1)
        if len(calls) > 3:
            raise KeyError("the policy broke")
        return np.zeros(6)

    with pytest.raises(KeyError):
        servoarena.evaluate(broken, "Sphere-FreeCamera-v1", url=server_url, token=token, controller_name="broken",
                            episodes=2)
    assert runs(server_url) == before
    # The abandoned evaluation was deleted, not left open.
    assert Client(server_url).request("GET", "/v1/info")["evaluations"] == open_before


def test_the_readme_evaluate_example_runs_as_written(server_url, token):
    import os
    import sys

    from conftest import ROOT

    text = open(os.path.join(ROOT, "README.md")).read()
    start = text.index("```python\nimport numpy as np\nimport servoarena")
    code = text[start + len("```python\n") : text.index("```", start + 10)]
    assert '"http://127.0.0.1:8000"' in code and '"sa_..."' in code
    code = code.replace('"http://127.0.0.1:8000"', repr(server_url)).replace('"sa_..."', repr(token))
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, timeout=300)
    rate, run_id = out.stdout.split()
    assert float(rate) == 0.0 and int(run_id) >= 1


def test_revoking_the_token_mid_evaluation_ends_it_and_stores_nothing(server_url, server_db):
    mine = json.loads(cli(server_db, "token", "create", "--name", "pytest-revoked"))["token"]
    before = runs(server_url)
    calls = []

    def policy(obs, info):
        if not calls:
            cli(server_db, "token", "revoke", "pytest-revoked")
        calls.append(1)
        return np.zeros(6)

    with pytest.raises(RemoteStateError) as e:
        servoarena.evaluate(policy, "Sphere-FreeCamera-v1", url=server_url, token=mine,
                            controller_name="revoked mid-run", episodes=1)
    assert (e.value.status, e.value.code) == (410, "token_revoked")
    assert len(calls) == 1, "the first step after the revocation ended it"
    assert runs(server_url) == before
    # The evaluation is over for good: the token opens no other.
    with pytest.raises(RemoteValueError) as e:
        servoarena.evaluate(policy, "Sphere-FreeCamera-v1", url=server_url, token=mine,
                            controller_name="revoked mid-run", episodes=1)
    assert (e.value.status, e.value.code) == (401, "unauthorized")


def test_an_envelope_driven_over_http_scores_as_servoarena_envelope_does(server_url, server_db, token):
    # A local env per point, made from the config the point names, steps beside the server's: the
    # server must run the same episodes at every point, in the order envelope_points gives.
    env_id, law, n = "ThreePoints-FreeCamera-v2", "s_pp/mean/lambda=32", 3
    points = servoarena.envelope_points(env_id, ["latency", "depth"])
    assert [p for p, _ in points] == ["base", "latency=1", "latency=2", "latency=3", "latency=4",
                                      "depth=-50", "depth=-25", "depth=25", "depth=50", "depth=100"]
    assert points[2][1] == {"fixed_errors": {"command_latency": 2, "hand_eye": [0.0, 0.0, 0.0], "depth": 0.0}}
    state = {}

    def on_reset(episode, seed, obs, info):
        assert seed == 1_000_000 + episode % n
        if episode % n == 0:
            local = servoarena.make(env_id, normalize_actions=False, **points[episode // n][1])
            state["local"], state["law"] = local, servoarena.baseline(law, local)
        state["obs"], _ = state["local"].reset(seed=seed)
        assert np.array_equal(state["obs"], obs)

    def policy(obs, info):
        assert np.array_equal(obs, state["obs"])
        action = state["law"](state["obs"])
        state["obs"] = state["local"].step(action)[0]
        return action

    runs = servoarena.evaluate(
        policy, env_id, url=server_url, token=token, controller_name=f"python envelope {law}", episodes=n,
        on_reset=on_reset, normalize_actions=False, envelope=["latency", "depth"],
    )
    assert list(runs) == sorted(p for p, _ in points)
    expected = json.loads(cli(server_db, "envelope", "--json", "--family", "ThreePoints-FreeCamera", "--controller", law,
                              "--axis", "latency", "--axis", "depth", "--episodes", str(n)))
    for point, run_id in expected["run_ids"].items():
        want = Client(server_url).request("GET", f"/v1/runs/{run_id}")
        got = runs[point]
        assert got["run"]["envelope"] == point == want["run"]["envelope"]
        assert got["run"]["spec_hash"] == want["run"]["spec_hash"]
        assert got["run"]["aggregate"] == want["run"]["aggregate"], point
        assert got["episodes"] == want["episodes"], point
    # lambda dt = 1.28 is past the bound of one period late; the board reads the same envelopes.
    assert runs["latency=1"]["run"]["aggregate"]["successes"] < runs["base"]["run"]["aggregate"]["successes"]
    board = Client(server_url).request("GET", f"/v1/envelopes/{env_id}")
    mine = {e["controller"]: e for e in board["entries"]}
    assert mine[f"python envelope {law}"]["envelopes"] == mine[law]["envelopes"]
    assert [e["axis"] for e in mine[law]["envelopes"]] == ["latency", "depth"]
    # Suite runs only on the leaderboard: no envelope point is ranked as the env id's own.
    page = Client(server_url).request("GET", f"/v1/leaderboard?env_id={env_id}&limit=500")
    assert all(r["envelope"] is None for r in page["runs"])


def test_an_envelope_evaluation_is_refused_on_a_tier_a_hidden_suite_or_an_unknown_axis(server_url, token):
    client = Client(server_url, token=token)
    body = {"env_id": "ThreePoints-FreeCamera-v2", "controller_name": "bad envelope", "episodes": 2}
    for extra, code in [
        ({"env_id": "ThreePoints-FreeCamera-Wide-v2", "envelope": {}}, "envelope_needs_base_id"),
        ({"suite": "hidden", "envelope": {"axes": ["latency"]}}, "envelope_public_only"),
        ({"envelope": {"axes": ["wind"]}}, None),
    ]:
        with pytest.raises(RemoteValueError) as e:
            client.request("POST", "/v1/evaluations", {**body, **extra})
        if code:
            assert e.value.code == code
