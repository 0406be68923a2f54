"""One policy convention, ``policy(obs, info) -> action``: what ``as_policy`` passes through, what
it adapts and what it refuses, and the built-in law and the rollouts called that way."""

import numpy as np
import pytest

import servoarena
from servoarena.cluster import rollouts
from servoarena.policy import as_policy


def test_a_two_argument_policy_passes_through_and_an_obs_only_one_is_adapted():
    def both(obs, info):
        return ("both", info)

    assert as_policy(both) is both
    assert as_policy(lambda obs: ("obs", obs))("o", {"step": 0}) == ("obs", "o")

    class Agent:
        def __call__(self, obs, info=None):
            return info

    agent = Agent()
    assert as_policy(agent) is agent and as_policy(agent)(0, "i") == "i"
    with pytest.raises(TypeError, match="takes"):
        as_policy(lambda a, b, c: None)
    with pytest.raises(TypeError, match="callable"):
        as_policy("not a policy")


def test_the_built_in_law_takes_obs_and_info_and_acts_alike_with_either():
    env = servoarena.make("ThreePoints-FreeCamera-v1")
    law = servoarena.baseline("s_sp", env)
    obs, info = env.reset(seed=4)
    a = law(obs, info)
    env.reset(seed=4)
    np.testing.assert_array_equal(a, servoarena.baseline("s_sp", env)(obs))


def test_rollouts_call_an_obs_only_callable_and_an_info_reading_one_alike():
    zero_obs = lambda obs: np.zeros(6, np.float32)  # noqa: E731
    zero_info = lambda obs, info: np.zeros(6, np.float32) * info["step"]  # noqa: E731
    episodes = [("ThreePoints-FreeCamera-v1", 5)]
    a, b = rollouts(zero_obs, episodes, local=True), rollouts(zero_info, episodes, local=True)
    assert [r["trajectory_hash"] for r in a] == [r["trajectory_hash"] for r in b]
