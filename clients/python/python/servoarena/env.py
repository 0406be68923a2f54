"""The gymnasium.Env over the native (Rust) env."""

import json

import gymnasium
import numpy as np
from gymnasium import spaces

from ._native import NativeEnv


class ServoArenaEnv(gymnasium.Env):
    """One servoarena env in-process.

    Observations are float32 vectors (s, s*, and the joint angles on the arm) with the bounds the
    spec declares. Actions are camera twists (v, w) in the camera frame, or joint velocities; by
    default (``normalize_actions=True``) the action space is [-1, 1]^k and each component is
    scaled by its physical bound (1 m/s and 90 deg/s per axis for twists); with
    ``normalize_actions=False`` the action space is in physical units. ``config`` replaces
    top-level fields of the env's spec (e.g. ``pixel_noise=0.5``).
    """

    metadata = {"render_modes": []}

    def __init__(self, env_id, normalize_actions=True, render_mode=None, **config):
        self._native = NativeEnv(env_id, json.dumps(config) if config else None)
        self.env_id = env_id
        self.spec_json = json.loads(self._native.spec_json())
        self.spec_hash = self._native.spec_hash()
        self.render_mode = render_mode
        low, high = self._native.observation_bounds()
        self.observation_space = spaces.Box(
            low=np.array(low, dtype=np.float32), high=np.array(high, dtype=np.float32), dtype=np.float32
        )
        self._bounds = np.array(self._native.action_bounds(), dtype=np.float64)
        self.normalize_actions = normalize_actions
        if normalize_actions:
            self.action_space = spaces.Box(-1.0, 1.0, shape=self._bounds.shape, dtype=np.float32)
        else:
            self.action_space = spaces.Box(low=-self._bounds, high=self._bounds, dtype=np.float64)

    def physical_action(self, action):
        """The action in physical units (m/s, rad/s) that ``step`` sends for ``action``."""
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        return a * self._bounds if self.normalize_actions else a

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self._native.reset(seed, json.dumps(options) if options else None)

    def step(self, action):
        return self._native.step(self.physical_action(action))


def make(env_id, **config):
    """A ``ServoArenaEnv`` for a registered env id (``servoarena.env_ids()`` lists them)."""
    return ServoArenaEnv(env_id, **config)
