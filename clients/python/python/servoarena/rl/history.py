"""The policy's last actions, kept beside its observation (the ``history`` hyperparameter)."""

import numpy as np


class History:
    """The last ``k`` actions of an ``n``-dimensional policy, clipped to [-1, 1], newest first,
    zeros at the start of an episode: with latency in the loop, the commands still in flight,
    which the image does not show. Training's env wrapper and a loaded agent keep it alike."""

    def __init__(self, k, n):
        self.past = np.zeros(k * n, np.float32)

    def clear(self):
        self.past[:] = 0.0

    def push(self, action):
        a = np.clip(np.asarray(action, np.float32), -1.0, 1.0)
        self.past = np.concatenate([a, self.past[: -a.size]])

    def observe(self, obs):
        """``obs`` with the kept actions appended."""
        return np.concatenate([np.asarray(obs, np.float32), self.past])
