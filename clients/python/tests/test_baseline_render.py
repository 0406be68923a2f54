"""The built-in laws as Python policies, and rgb_array rendering."""

import json
import subprocess

import numpy as np
import pytest

import servoarena
from conftest import BINARY


@pytest.mark.parametrize(
    "env_id, name",
    [("ThreePoints-Arm-v1", "default"), ("CCTarget-FreeCamera-v1", "default"), ("FourPoints-FreeCamera-v1", "pbvs_pnp")],
)
def test_a_baseline_acts_exactly_as_the_binarys_built_in_law(env_id, name):
    """`servoarena run --controller NAME` and `servoarena.baseline(NAME, env)` give the same
    actions bit for bit (physical units), so the same episode."""
    out = subprocess.run(
        [BINARY, "run", "--env", env_id, "--controller", name, "--seed", "3"],
        check=True,
        capture_output=True,
        text=True,
    )
    lines = [json.loads(line) for line in out.stdout.splitlines()]
    trace, summary = lines[:-1], lines[-1]["summary"]
    env = servoarena.make(env_id, normalize_actions=False)
    policy = servoarena.baseline(name, env)
    obs, _ = env.reset(seed=3)
    for step in trace:
        action = policy(obs)
        assert action.tolist() == step["action"]
        obs, _, terminated, truncated, info = env.step(action)
        assert info["state_hash"] == step["state_hash"]
    assert (terminated or truncated) and info["is_success"] == summary["is_success"] is True


def test_baselines_converge_on_normalised_actions_and_refuse_misuse():
    env = servoarena.make("ThreePoints-ArmDynamic-v1")
    policy = servoarena.baseline("s_sp", env)
    assert policy.name == "s_sp"
    with pytest.raises(RuntimeError):
        policy(np.zeros(env.observation_space.shape, dtype=np.float32))
    successes = 0
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        # A new episode re-teaches the law the desired image.
        while True:
            action = policy(obs)
            assert env.action_space.contains(action)
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        successes += info["is_success"]
    assert successes == 5
    with pytest.raises(ValueError):
        policy(obs + 1)
    with pytest.raises(ValueError):
        servoarena.baseline("no_such_law", env)


@pytest.mark.parametrize("env_id", ["ThreePoints-Arm-v1", "CCTarget-FreeCamera-v1", "SpecialSphere-ArmDynamic-v1"])
def test_rgb_array_frames_show_the_target_and_follow_the_episode(env_id):
    env = servoarena.make(env_id, render_mode="rgb_array")
    assert env.metadata["render_modes"] == ["rgb_array"] and env.metadata["render_fps"] in (25, 50)
    obs, _ = env.reset(seed=0)
    first = env.render()
    assert first.shape == (480, 640, 3) and first.dtype == np.uint8
    # Something other than the background is drawn: the desired (green) and current image.
    assert (first[..., 1] > 150).sum() > 50 and (first[..., 0] > 200).sum() > 20
    policy = servoarena.baseline("default", env)
    for _ in range(30):
        obs, *_ = env.step(policy(obs))
    assert not np.array_equal(first, env.render())
    env.render_view = "scene"
    scene = env.render()
    assert scene.shape == (480, 480, 3) and (scene != scene[0, 0]).any(axis=2).sum() > 500
    env.close()
    with pytest.raises(ValueError):
        servoarena.make(env_id, render_mode="human")
