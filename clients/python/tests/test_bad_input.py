"""Bad input, on both transports alike: a clear ValueError, TypeError or RuntimeError, and
nothing changed (the next good call gives what it would have given), nothing left on the server."""

import json
import threading
import urllib.request

import numpy as np
import pytest

import servoarena

TRANSPORTS = ["in_process", "remote"]

# Wide draws with a margin few of them keep: seed 1 finds a start, seed 2 does not.
# Draws few of which fit 172 px inside the border: seed 1 finds a start, seed 3 none in 100,000.
NARROW = {"initial": {"translation": [2.0, 2.0, 0.2], "rotation": 0.349, "margin": 172.0}}


def open_sessions(url):
    with urllib.request.urlopen(f"{url}/v1/info") as r:
        return json.load(r)["sessions"]


def make(transport, server_url, env_id, **config):
    if transport == "remote":
        return servoarena.remote(server_url, env_id, **config)
    return servoarena.make(env_id, **config)


def make_vec(transport, server_url, env_id, n, **config):
    url = server_url if transport == "remote" else None
    return servoarena.make_vec(env_id, n, url=url, **config)


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_both_transports_refuse_the_same_actions_and_move_nothing(server_url, transport):
    env = make(transport, server_url, "ThreePoints-FreeCamera-v1")
    reference = servoarena.make("ThreePoints-FreeCamera-v1")
    env.reset(seed=3)
    reference.reset(seed=3)
    bad = [
        0.05,  # a scalar is not spread over the axes
        np.zeros((2, 3)),
        np.zeros(5),
        ["0.01"] * 6,
        b"\x01" * 6,
        "abcdef",
        [float("nan")] * 6,
        # Finite, but past what the bounds' scaling keeps finite.
        [0.0, 0.0, 0.0, 1.5e308, 0.0, 0.0],
        None,
    ]
    for action in bad:
        with pytest.raises(ValueError):
            env.step(action)
    a = np.full(6, 0.1, dtype=np.float32)
    assert env.step(a)[0].tobytes() == reference.step(a)[0].tobytes()
    env.close()


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_bad_seeds_are_refused_and_leave_np_random_alone(server_url, transport):
    env = make(transport, server_url, "Sphere-FreeCamera-v1")
    env.reset(seed=5)
    for seed in (-1, 2**64):
        with pytest.raises(ValueError, match="seed"):
            env.reset(seed=seed)
    for seed in (1.5, "3", True):
        with pytest.raises(TypeError, match="seed"):
            env.reset(seed=seed)
    with pytest.raises(ValueError):
        env.reset(seed=9, options={"no_such_option": 1})
    assert env.np_random_seed == 5
    env.reset(seed=2**64 - 1)
    env.close()


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_a_closed_env_refuses_every_call(server_url, transport):
    env = make(transport, server_url, "Sphere-FreeCamera-v1", render_mode="rgb_array")
    env.reset(seed=0)
    step = env.step
    env.close()
    for call in (lambda: env.reset(seed=0), lambda: env.step(np.zeros(6)), lambda: step(np.zeros(6)), env.render):
        with pytest.raises(RuntimeError, match="closed"):
            call()
    v = make_vec(transport, server_url, "Sphere-FreeCamera-v1", 2)
    v.reset(seed=0)
    v.close()
    for call in (lambda: v.reset(seed=0), lambda: v.step(np.zeros((2, 6)))):
        with pytest.raises(RuntimeError, match="closed"):
            call()


def test_configs_that_would_give_nan_are_refused_and_leave_no_session(server_url):
    before = open_sessions(server_url)
    bad = [
        {"camera": {"px": 0, "py": 600, "u0": 320, "v0": 240}},
        {"camera": {"px": 600, "py": 600, "u0": 320, "v0": 240, "xi": 1.0, "phi": 1.0}},
        {"target": {"kind": "sphere", "radius": -0.05}},
    ]
    for config in bad:
        for transport in TRANSPORTS:
            with pytest.raises(ValueError):
                make(transport, server_url, "Sphere-FreeCamera-v1", **config)
    assert open_sessions(server_url) == before


def urdf_loop(kind):
    joint = (
        "<joint name='{n}' type='" + kind + "'><parent link='{p}'/><child link='{c}'/><axis xyz='0 0 1'/>"
        "<limit lower='-1' upper='1' effort='10' velocity='1'/></joint>"
    )
    joints = joint.format(n="j", p="tool0", c="base") + joint.format(n="k", p="base", c="tool0")
    return f"<robot name='r'><link name='base'/><link name='tool0'/>{joints}</robot>"


@pytest.mark.parametrize("kind", ["revolute", "fixed"])
def test_a_urdf_whose_joints_loop_is_refused_at_once(server_url, kind):
    """Refused before it is built: following its loop would exhaust memory or never end."""
    plant = {"kind": "arm", "urdf": {"text": urdf_loop(kind)}}
    for transport in TRANSPORTS:
        with pytest.raises(ValueError, match="loop"):
            make(transport, server_url, "Sphere-Arm-v1", plant=plant)
    # The server is still there.
    env = servoarena.remote(server_url, "Sphere-Arm-v1")
    env.reset(seed=0)
    env.close()


def test_a_remote_env_used_from_two_threads_refuses_and_stays_usable(server_url):
    before = open_sessions(server_url)
    env = servoarena.remote(server_url, "Sphere-FreeCamera-v1")
    env.reset(seed=0)
    refused, errors = [], []

    def hammer():
        for _ in range(200):
            try:
                _, _, terminated, truncated, _ = env.step(np.zeros(6, dtype=np.float32))
                if terminated or truncated:
                    break
            except RuntimeError as e:
                refused.append(e)
            except Exception as e:  # anything else is a failure of the test
                errors.append(e)

    threads = [threading.Thread(target=hammer) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    assert refused, "the two threads met"
    assert all("another thread" in str(e) or "episode" in str(e) for e in refused)
    # The connection is not left with an unread answer: one thread goes on as before.
    env.reset(seed=1)
    env.step(np.zeros(6, dtype=np.float32))
    env.close()
    assert open_sessions(server_url) == before


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_bad_vector_arguments_are_refused(server_url, transport):
    url = server_url if transport == "remote" else None
    for n in (0, -1, 10**9):
        with pytest.raises(ValueError, match="num_envs"):
            servoarena.make_vec("Sphere-FreeCamera-v1", n, url=url)
    for n in (True, 2.0, "2"):
        with pytest.raises(TypeError, match="num_envs"):
            servoarena.make_vec("Sphere-FreeCamera-v1", n, url=url)
    v = make_vec(transport, server_url, "Sphere-FreeCamera-v1", 2)
    v.reset(seed=0)
    for actions in (np.zeros(12), np.zeros((2, 6, 1)), np.zeros((2, 5)), [[float("inf")] * 6] * 2):
        with pytest.raises(ValueError):
            v.step(actions)
    for mask in ([1, 0], ["x", ""], np.array([True, False, True]), np.array([[True], [False]])):
        with pytest.raises(ValueError, match="reset_mask"):
            v.reset(options={"reset_mask": mask})
    for seed in (2**64 - 1, [-1, 0], [0, 2**64]):
        with pytest.raises(ValueError, match="seed"):
            v.reset(seed=seed)
    for seed in (1.5, [0, "1"]):
        with pytest.raises(TypeError, match="seed"):
            v.reset(seed=seed)
    _, _, _, _, info = v.step(np.zeros((2, 6), dtype=np.float32))
    assert list(info["step"]) == [1, 1]
    v.close()


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_a_refused_vector_reset_resets_no_member(server_url, transport):
    v = make_vec(transport, server_url, "ThreePoints-FreeCamera-v1", 2, **NARROW)
    v.reset(seed=[1, 1])
    still = np.zeros((2, 6), dtype=np.float32)
    v.step(still)
    with pytest.raises(ValueError, match="member 1: no initial pose"):
        v.reset(seed=[1, 3])
    _, _, _, _, info = v.step(still)
    assert list(info["step"]) == [2, 2]
    v.close()
