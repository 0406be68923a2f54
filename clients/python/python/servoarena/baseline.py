"""The built-in servo laws of the two papers as policies for an in-process env, so that an agent
and the classics run on the same seeds and the same scoring."""

import numpy as np

from ._native import NativeBaseline


class Baseline:
    """``policy(obs, info=None) -> action`` for ``env``: the law named ``name`` (``"default"``, the feature
    set's own law; a feature-set kind such as ``"s_sp"``, ``"s_pp"``, ``"s"``, ``"s_n"``,
    ``"s_cc"``, ``"pbvs"``, ``"pbvs_pnp"``; or ``"zero"``). A law needs the image and the depths, which the
    observation vector does not carry, so it reads them from the env: ``obs`` must be the env's
    latest observation (it is checked). The action is in the env's action space (normalised to
    [-1, 1] by default, clipped there).
    """

    def __init__(self, name, env):
        self.env = env.unwrapped
        self._native = NativeBaseline(name, self.env.native)
        self.name = self._native.name()
        self._episode = None

    def __call__(self, obs, info=None):
        """The law's action; ``info`` is not needed (the law keeps its own state per episode)."""
        native = self.env.native
        last = native.last_observation()
        if last is None:
            raise RuntimeError("reset the env before asking the baseline for an action")
        if not np.array_equal(np.asarray(obs, dtype=np.float32), last):
            raise ValueError("obs is not the env's latest observation: the baseline acts on the env's current state")
        new_episode = self._episode != self.env._episodes
        self._episode = self.env._episodes
        a = np.asarray(self._native.act(native, new_episode), dtype=np.float64)
        if self.env.normalize_actions:
            return np.clip(a / self.env._bounds, -1.0, 1.0).astype(np.float32)
        return a


def baseline(name, env):
    """A built-in law as a policy for ``env`` (see ``Baseline``)."""
    return Baseline(name, env)
