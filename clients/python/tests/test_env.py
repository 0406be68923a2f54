"""The in-process gymnasium env: gymnasium's checker on every env id, exact spaces and types,
and bit-identical trajectories with the Rust binary's."""

import json
import subprocess
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import servoarena

IDS = servoarena.env_ids()
from conftest import BINARY, out_of_date


def test_every_env_id_is_registered():
    # At each version: 5 targets x 3 plants, then the wide tier on the free camera, the roll
    # family, the perturbed tier, the arm's two joints tiers and its wrist tier.
    assert len(IDS) == 66
    for v, ids in (("v1", IDS[:33]), ("v2", IDS[33:])):
        assert all(i.endswith(f"-FreeCamera-Wide-{v}") for i in ids[15:20])
        assert all(i.endswith(f"-FreeCamera-Roll-{v}") for i in ids[20:22])
        assert all(i.endswith(f"-FreeCamera-Perturbed-{v}") for i in ids[22:27])
        assert all(i.endswith(f"-Arm-Joints-{v}") for i in ids[27:29])
        assert all(i.endswith(f"-Arm-JointsPerturbed-{v}") for i in ids[29:31])
        assert all(i.endswith(f"-Arm-Wrist-{v}") for i in ids[31:])
    for env_id in IDS:
        assert f"servoarena/{env_id}" in gymnasium.registry


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env_passes_with_warnings_as_errors(env_id):
    """gymnasium's checker on every env id, in-process, render included: any warning fails."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with out_of_date(env_id):
            env = gymnasium.make(f"servoarena/{env_id}", render_mode="rgb_array")
        check_env(env.unwrapped)
        env.close()


@pytest.mark.parametrize("env_id", ["ThreePoints-Arm-v1", "Sphere-FreeCamera-v1"])
def test_types_and_fresh_buffers(env_id):
    env = servoarena.make(env_id)
    obs, info = env.reset(seed=3)
    assert obs.dtype == np.float32 and obs.shape == env.observation_space.shape
    assert env.observation_space.contains(obs)
    obs2, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert type(reward) is float and type(terminated) is bool and type(truncated) is bool
    assert obs2 is not obs and not np.shares_memory(obs, obs2)
    assert isinstance(info["state_hash"], str)
    env.close()
    env.close()


def test_actions_are_normalised_by_default_and_physical_on_request():
    env = servoarena.make("Sphere-FreeCamera-v1")
    assert env.action_space.low.min() == -1.0 and env.action_space.high.max() == 1.0
    np.testing.assert_allclose(env.physical_action(np.ones(6)), [1, 1, 1, np.pi / 2, np.pi / 2, np.pi / 2])
    raw = servoarena.make("Sphere-FreeCamera-v1", normalize_actions=False)
    assert raw.action_space.dtype == np.float64
    np.testing.assert_allclose(raw.action_space.high, [1, 1, 1, np.pi / 2, np.pi / 2, np.pi / 2])


def test_config_and_errors():
    env = servoarena.make("Sphere-Arm-v1", pixel_noise=0.5)
    assert env.spec_json["pixel_noise"] == 0.5
    with pytest.raises(ValueError):
        servoarena.make("Cube-Arm-v1")
    with pytest.raises(ValueError):
        servoarena.make("Sphere-Arm-v1", max_steps=0)
    with pytest.raises(RuntimeError):
        env.step(np.zeros(6))
    env.reset(seed=0)
    with pytest.raises(ValueError):
        env.step(np.zeros(5))


@pytest.mark.parametrize("env_id", ["ThreePoints-Arm-v1", "SpecialSphere-ArmDynamic-v1", "FourPoints-FreeCamera-v1"])
def test_trajectory_equals_the_rust_binary(env_id):
    """The binary's built-in law, replayed through Python: the same observations and hashes."""
    out = subprocess.run([BINARY, "run", "--env", env_id, "--seed", "5"], check=True, capture_output=True, text=True)
    lines = [json.loads(l) for l in out.stdout.splitlines()]
    trace, summary = lines[:-1], lines[-1]["summary"]
    env = servoarena.make(env_id, normalize_actions=False)
    env.reset(seed=5)
    for step in trace:
        obs, reward, terminated, truncated, info = env.step(np.array(step["action"]))
        assert info["state_hash"] == step["state_hash"]
        assert reward == step["reward"]
        assert obs[: len(step["s"])].tolist() == [np.float32(x) for x in step["s"]]
    assert (terminated or truncated) and info["is_success"] == summary["is_success"]


def test_info_has_the_keys_and_shapes_of_the_http_api():
    env = servoarena.make("Sphere-Arm-v1")
    _, info = env.reset(seed=1)
    keys = {"step", "e2", "reason", "reason_detail", "is_success", "action_clipped", "arm", "state_hash", "spec_hash",
            "settle"}
    assert set(info) == keys and info["reason"] is None and set(info["arm"]) >= {"q", "cond_j"}
    assert info["spec_hash"] == env.spec_hash and info["is_success"] is False
    types = {k: type(v) for k, v in info.items() if v is not None}
    while True:
        _, _, terminated, truncated, info = env.step(np.array([0, 0, 0, 0, 1, 0], dtype=np.float32))
        # One type per key at every step (None only where a value is not there yet), so that
        # gymnasium's vector envs batch the infos.
        assert set(info) == keys
        assert all(type(info[k]) is t for k, t in types.items())
        if terminated or truncated:
            break
    assert info["reason"] == "target_lost" and isinstance(info["reason_detail"], str)
    assert info["is_success"] is False
    assert set(info["arm"]) == {"q", "q_dot", "q_dot_command", "joint_limits", "saturation", "manipulability", "cond_j", "collision"}
    assert len(info["arm"]["q"]) == 6 and info["arm"]["collision"] is None
