"""The native vector env behind Stable-Baselines3's VecEnv API gives DummyVecEnv's episodes over
servoarena.make exactly (seeds, autoresets, terminal observations, truncation flags), so a
training run on either is the same run: checked step by step and on the trained weights."""

import functools
import warnings

import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

import servoarena
import servoarena.rl
from servoarena.rl.vec_env import NativeVecEnv
from servoarena.rl.wrappers import HISTORY, SCALE, wrap

# A card's wrappers: the action scaled, then the last two actions in the observation.
CARD = [{SCALE: {"scale": 0.5}}, {HISTORY: {"k": 2}}]


def _wrapped(env_id, env_wrapper):
    return wrap(servoarena.make(env_id, max_steps=30), env_wrapper)


@pytest.mark.parametrize("env_id, env_wrapper", [("Sphere-FreeCamera-v1", []), ("ThreePoints-Arm-v2", []),
                                                 ("Sphere-FreeCamera-v1", CARD)])
def test_the_native_vec_env_steps_as_dummy_vec_env(env_id, env_wrapper):
    warnings.simplefilter("ignore", DeprecationWarning)
    n = 4
    dummy = DummyVecEnv([functools.partial(_wrapped, env_id, env_wrapper)] * n)
    native = NativeVecEnv(env_id, n, env_wrapper, max_steps=30)
    assert native.observation_space == dummy.observation_space
    for v in (dummy, native):
        v.seed(11)
    a, b = dummy.reset(), native.reset()
    assert a.dtype == b.dtype and a.tobytes() == b.tobytes()
    rng = np.random.default_rng(0)
    ended = 0
    for t in range(70):
        actions = rng.uniform(-1, 1, size=(n, *dummy.action_space.shape)).astype(np.float32)
        for v in (dummy, native):
            v.step_async(actions)
        (oa, ra, da, ia), (ob, rb, db, ib) = dummy.step_wait(), native.step_wait()
        assert oa.tobytes() == ob.tobytes() and ra.tobytes() == rb.tobytes() and (da == db).all(), t
        for x, y in zip(ia, ib):
            assert x["TimeLimit.truncated"] == y["TimeLimit.truncated"], t
            assert ("terminal_observation" in x) == ("terminal_observation" in y), t
            if "terminal_observation" in x:
                assert x["terminal_observation"].tobytes() == y["terminal_observation"].tobytes(), t
                assert x["is_success"] == y["is_success"]
        ended += int(da.sum())
    assert ended >= n, "every member ended and was reset at least once"
    native.close()


def test_a_wrapper_it_cannot_apply_member_by_member_is_refused():
    with pytest.raises(ValueError, match="DummyVecEnv"):
        NativeVecEnv("Sphere-FreeCamera-v1", 2, ["gymnasium.wrappers.ClipAction"])


def test_ppo_trains_the_same_weights_on_either():
    import torch

    runs = []
    for vec_env in ("dummy", "native"):
        agent = servoarena.rl.training._vec_env("ThreePoints-FreeCamera-v1", 2, CARD, vec_env)
        from stable_baselines3 import PPO

        model = PPO("MlpPolicy", agent, n_steps=64, batch_size=32, n_epochs=1, seed=5, device="cpu")
        model.learn(total_timesteps=128)
        runs.append(torch.cat([p.detach().flatten() for p in model.policy.parameters()]))
        agent.close()
    assert torch.equal(runs[0], runs[1])
