"""The remote env over a real server: gymnasium's checker, bit-identity with the in-process env,
structured errors, and sessions that close."""

import json
import time
import urllib.request
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import servoarena
from conftest import out_of_date, same, serve
from servoarena.client import RemoteStateError, RemoteValueError

IDS = servoarena.env_ids()


def open_sessions(url):
    with urllib.request.urlopen(f"{url}/v1/info") as r:
        return json.load(r)["sessions"]


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env_passes_remotely_with_warnings_as_errors(server_url, env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # Through gymnasium.make, so that the checker can remake it in its other render modes.
        with out_of_date(env_id):
            env = gymnasium.make(f"servoarena/{env_id}", url=server_url, render_mode="rgb_array")
        check_env(env.unwrapped)
        env.close()


@pytest.mark.parametrize("env_id", ["ThreePoints-Arm-v1", "CCTarget-FreeCamera-v1", "SpecialSphere-ArmDynamic-v1"])
def test_remote_frames_equal_the_in_process_frames_pixel_for_pixel(server_url, env_id):
    """render() draws from GET /v1/sessions/{id}/frame remotely and from the native env
    in-process: the same numbers, so the same pixels, in both views, along an episode."""
    local = servoarena.make(env_id, render_mode="rgb_array")
    remote = servoarena.remote(server_url, env_id, render_mode="rgb_array")
    assert remote.metadata["render_fps"] == local.metadata["render_fps"]
    obs, _ = local.reset(seed=3)
    remote.reset(seed=3)
    policy = servoarena.baseline("default", local)
    for k in range(12):
        for view in ("camera", "scene"):
            local.render_view = remote.render_view = view
            a, b = local.render(), remote.render()
            assert a.shape == b.shape and np.array_equal(a, b), f"{env_id} step {k} {view}"
        action = policy(obs)
        obs, *_ = local.step(action)
        remote.step(action)
    local.close()
    remote.close()


def test_a_frame_before_reset_is_a_structured_conflict(server_url):
    env = servoarena.remote(server_url, "Sphere-FreeCamera-v1", render_mode="rgb_array")
    with pytest.raises(RemoteStateError) as e:
        env.render()
    assert e.value.status == 409
    env.close()


def test_registered_ids_make_remote_envs_through_gymnasium(server_url):
    env = gymnasium.make("servoarena/Sphere-Arm-v1", url=server_url)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_in_process_and_remote_are_bit_identical(server_url, env_id):
    """The same seeds and actions give the same observations (every bit), rewards and infos."""
    local, far = servoarena.make(env_id), servoarena.remote(server_url, env_id)
    assert local.spec_hash == far.spec_hash
    assert local.observation_space == far.observation_space and local.action_space == far.action_space
    rng = np.random.default_rng(1)
    for seed in (0, 1):
        a, ia = local.reset(seed=seed)
        b, ib = far.reset(seed=seed)
        assert same(a, b) and same(ia, ib)
        for _ in range(120):
            action = rng.uniform(-0.3, 0.3, size=local.action_space.shape).astype(np.float32)
            ra, rb = local.step(action), far.step(action)
            assert ra[0].dtype == rb[0].dtype == np.float32
            assert ra[0].tobytes() == rb[0].tobytes()
            assert all(same(x, y) for x, y in zip(ra[1:], rb[1:]))
            if ra[2] or ra[3]:
                break
    local.close()
    far.close()


def test_errors_are_structured_and_change_nothing(server_url):
    env = servoarena.remote(server_url, "ThreePoints-FreeCamera-v1")
    with pytest.raises(RemoteStateError) as e:
        env.step(np.zeros(6, dtype=np.float32))
    assert e.value.status == 409 and e.value.code == "not_reset"
    obs, _ = env.reset(seed=2)
    with pytest.raises(RemoteValueError) as e:
        env._backend.step([0.0] * 5)
    assert e.value.status == 422 and e.value.code == "bad_action"
    # The refused step changed nothing: the next one equals the in-process first step.
    local = servoarena.make("ThreePoints-FreeCamera-v1")
    local.reset(seed=2)
    a = np.full(6, 0.1, dtype=np.float32)
    assert env.step(a)[0].tobytes() == local.step(a)[0].tobytes()
    with pytest.raises(RemoteValueError) as e:
        servoarena.remote(server_url, "NoSuchEnv-v1")
    assert e.value.status == 404 and e.value.code == "unknown_env"
    with pytest.raises(RemoteValueError) as e:
        servoarena.remote(server_url, "Sphere-FreeCamera-v1", pixel_noise=-1)
    assert e.value.status == 422
    env.close()


def test_close_is_idempotent_and_a_thousand_cycles_leave_no_session(server_url):
    before = open_sessions(server_url)
    env = servoarena.remote(server_url, "Sphere-FreeCamera-v1")
    assert open_sessions(server_url) == before + 1
    env.close()
    env.close()
    assert open_sessions(server_url) == before
    for i in range(1000):
        env = servoarena.remote(server_url, "Sphere-FreeCamera-v1")
        if i % 100 == 0:
            env.reset(seed=i)
            env.step(env.action_space.sample())
        env.close()
    assert open_sessions(server_url) == before == 0


def test_a_remote_env_goes_on_after_the_server_closes_its_idle_connection(tmp_path):
    """The server closes a keep-alive connection left idle past --idle-timeout; the env's
    next call opens a new one, and the episode goes on as the in-process one does."""
    proc, url = serve(str(tmp_path / "db"), "--idle-timeout", "0.2")
    try:
        env_id = "ThreePoints-FreeCamera-v1"
        local, remote = servoarena.make(env_id), servoarena.remote(url, env_id)
        first = remote.reset(seed=4)
        assert same(first, local.reset(seed=4))
        conn = remote.unwrapped._backend.client._conn
        actions = [0.1 * np.ones(6, dtype=np.float32), -0.1 * np.ones(6, dtype=np.float32)]
        for a in actions:
            time.sleep(0.5)
            assert same(remote.step(a), local.step(a))
        # It did reconnect: the first connection was closed under it.
        assert remote.unwrapped._backend.client._conn is not conn
        remote.close()
        assert open_sessions(url) == 0
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def _json_kind_matches(local, wire):
    """Whether a value off the wire (parsed JSON) has the kind of the in-process value."""
    if isinstance(local, dict):
        return isinstance(wire, dict) and local.keys() == wire.keys() and all(
            _json_kind_matches(local[k], wire[k]) for k in local
        )
    if isinstance(local, np.ndarray):
        return isinstance(wire, list) and len(wire) == local.size and all(
            _json_kind_matches(x.item(), y) for x, y in zip(local.ravel(), wire)
        )
    if local is None or isinstance(local, (bool, int, str)):
        return type(wire) is type(local)
    return isinstance(local, float) and type(wire) is float


@pytest.mark.parametrize("env_id", ["ThreePoints-FreeCamera-v1", "Sphere-Arm-v1", "SpecialSphere-ArmDynamic-v1"])
def test_the_info_has_one_schema_on_every_transport(server_url, env_id):
    """At every step the in-process dict, the server's JSON and the remote env's dict have the same
    keys, and each value the same kind (the wire's lists being the in-process numpy arrays)."""
    import http.client
    from urllib.parse import urlparse

    u = urlparse(server_url)
    conn = http.client.HTTPConnection(u.hostname, u.port)

    def call(method, path, body=None):
        conn.request(method, path, json.dumps(body) if body is not None else None, {"content-type": "application/json"})
        return json.loads(conn.getresponse().read() or "null")

    sid = call("POST", "/v1/sessions", {"env_id": env_id})["session_id"]
    local = servoarena.make(env_id, normalize_actions=False)
    far = servoarena.remote(server_url, env_id, normalize_actions=False)
    rng = np.random.default_rng(3)
    _, ia = local.reset(seed=4)
    _, ib = far.reset(seed=4)
    wire = call("POST", f"/v1/sessions/{sid}/reset", {"seed": 4})["info"]
    steps = 0
    while True:
        assert same(ia, ib)
        assert _json_kind_matches(ia, wire), (ia, wire)
        if steps == 60:
            break
        action = rng.uniform(-0.05, 0.05, size=local.action_space.shape)
        ra, rb = local.step(action), far.step(action)
        answer = call("POST", f"/v1/sessions/{sid}/step", {"action": action.tolist()})
        ia, ib, wire = ra[4], rb[4], answer["info"]
        steps += 1
        if ra[2] or ra[3]:
            assert same(ia, ib) and _json_kind_matches(ia, wire)
            break
    assert steps > 1
    call("DELETE", f"/v1/sessions/{sid}")
    local.close()
    far.close()


@pytest.mark.parametrize("env_id", ["ThreePoints-FreeCamera-v2", "Sphere-Arm-v2"])
def test_a_v2_episode_reports_how_it_settled_alike_in_process_and_remote(server_url, env_id):
    """The built-in law to the end of a v2 episode: the same settle report (stabilization time,
    steady-state error, overshoot) in the in-process and the remote env, bit for bit, and none
    before the end."""
    local, far = servoarena.make(env_id), servoarena.remote(server_url, env_id)
    law = servoarena.baseline("default", local)
    obs, info = local.reset(seed=5)
    far.reset(seed=5)
    while True:
        action = law(obs, info)
        (obs, _, term, trunc, info), remote = local.step(action), far.step(action)
        assert same(info, remote[4])
        if term or trunc:
            break
        assert info["settle"] is None
    assert info["is_success"] and info["reason"] == "success"
    report = info["settle"]
    assert report["stay_steps"] == report["dwell_steps"] == 25
    assert 0 < report["first_entry_s"] <= report["stabilization_time_s"] < info["step"] * 0.04
    assert report["steady_position_error"] <= 1e-3
    assert (report["steady_rotation_error"] is None) == env_id.startswith("Sphere-")
    local.close()
    far.close()
