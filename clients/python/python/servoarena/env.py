"""The gymnasium.Env of servoarena, in-process (the Rust env through pyo3) or remote (HTTP)."""

import json

import gymnasium
import numpy as np
from gymnasium import spaces

from ._native import NativeEnv, action_vector, describe, max_seed


class _NativeBackend:
    """The native env with the backends' calls: options as dicts."""

    def __init__(self, env_id, config):
        self.native = NativeEnv(env_id, json.dumps(config) if config else None)
        # Bound straight to the native method: no Python frame between step and Rust.
        self.step = self.native.step
        self.spec = json.loads(self.native.spec_json())
        self.dt = self.native.dt()
        self.spec_hash = self.native.spec_hash
        self.observation_bounds = self.native.observation_bounds
        self.action_bounds = self.native.action_bounds

    def reset(self, seed, options):
        return self.native.reset(seed, json.dumps(options) if options else None)

    def frame(self):
        """What render draws, as the server's GET /v1/sessions/{id}/frame gives it."""
        return json.loads(self.native.frame_json())

    def close(self):
        self.native.close()


def _check_seed(seed, members=1):
    """``seed`` as both transports take it: None, or an int with ``seed + members - 1`` below
    2**64 (a vector env's member i gets ``seed + i``)."""
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"a seed is an int, got {type(seed).__name__}")
    seed = int(seed)
    if not 0 <= seed <= max_seed(members):
        raise ValueError(f"a seed is an int in [0, {max_seed(members)}], got {seed}")
    return seed


def _closed():
    """What a closed env answers, in-process (the native env) and remote alike."""
    return RuntimeError("the env is closed")


def observation_space(low, high):
    """The float32 Box of (s, s*, q) with the spec's per-element bounds."""
    return spaces.Box(low=np.array(low, dtype=np.float32), high=np.array(high, dtype=np.float32), dtype=np.float32)


def action_space(bounds, normalize):
    """[-1, 1]^k (float32) when normalised, else the physical bounds (float64)."""
    if normalize:
        return spaces.Box(-1.0, 1.0, shape=bounds.shape, dtype=np.float32)
    return spaces.Box(low=-bounds, high=bounds, dtype=np.float64)


class ServoArenaEnv(gymnasium.Env):
    """One servoarena env, stepped in-process (``url=None``) or on a server over HTTP.

    Observations are float32 vectors (s, s*, and the joint angles on the arm) with finite
    per-element bounds from the spec. Actions are camera twists (v, w) in the camera frame, or
    joint velocities; by default (``normalize_actions=True``) the action space is [-1, 1]^k and
    each component is scaled by its physical bound (1 m/s and 90 deg/s per axis for twists);
    with ``normalize_actions=False`` the action space is in physical units. ``config`` replaces
    top-level fields of the env's spec (e.g. ``pixel_noise=0.5``). Both transports give
    bit-identical observations and rewards for the same seed and actions.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(self, env_id, url=None, normalize_actions=True, render_mode=None, render_view="camera", **config):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if render_view not in ("camera", "scene"):
            raise ValueError(f"render_view must be 'camera' or 'scene', got {render_view!r}")
        if url is None:
            self._backend = _NativeBackend(env_id, config)
        else:
            from .client import HttpSession

            self._backend = HttpSession(url, env_id, config)
        try:
            self._setup(env_id, url, normalize_actions, render_mode, render_view)
        except BaseException:
            # Nothing is left behind: a remote env's session ends with the failed construction.
            self._backend.close()
            raise

    def _setup(self, env_id, url, normalize_actions, render_mode, render_view):
        self.env_id, self.url = env_id, url
        self.spec_hash = self._backend.spec_hash()
        # The env spec as JSON (the registered one with ``config`` applied).
        self.spec_json = self._backend.spec
        self.render_mode, self.render_view = render_mode, render_view
        # A rendered episode plays at the env's control rate.
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self._backend.dt)}
        low, high = self._backend.observation_bounds()
        self.observation_space = observation_space(low, high)
        self._bounds = np.array(self._backend.action_bounds(), dtype=np.float64)
        self.normalize_actions = normalize_actions
        self.action_space = action_space(self._bounds, normalize_actions)
        if url is None:
            # The native env scales a normalised action itself, and `step` is its method: no
            # numpy work and no Python frame per step here.
            self._backend.native.set_action_scale(self._bounds.tolist() if normalize_actions else None)
            self.step = self._backend.step
        self._episodes = 0
        self._closed = False
        self._described = None

    @property
    def description(self):
        """The env as it describes itself (spaces by block, reward and why, episode end, start
        distribution, arguments), for the spec it runs: the dict the server's
        ``GET /v1/envs/{id}`` gives as ``description``."""
        return json.loads(self._describe()[0])

    @property
    def description_text(self):
        """``description`` as text, in the sections of gymnasium's docstrings (what
        ``servoarena envs --full`` prints)."""
        return self._describe()[1]

    def _describe(self):
        if self._described is None:
            self._described = describe(json.dumps(self.spec_json))
        return self._described

    @property
    def native(self):
        """The native env (in-process only)."""
        if self.url is not None:
            raise RuntimeError("a remote env has no native env: use servoarena.make for in-process features")
        return self._backend.native

    def physical_action(self, action):
        """The action in physical units (m/s, rad/s) that ``step`` sends for ``action``, read as
        the native env reads it (the remote env sends this, so both refuse the same actions)."""
        scale = self._bounds.tolist() if self.normalize_actions else None
        return np.array(action_vector(action, scale), dtype=np.float64)

    def reset(self, *, seed=None, options=None):
        """gymnasium's reset; a refused one changes nothing, ``np_random`` included."""
        seed = _check_seed(seed)
        if self._closed:
            raise _closed()
        obs, info = self._backend.reset(seed, options)
        super().reset(seed=seed)
        self._episodes += 1
        return obs, info

    def step(self, action):
        """The server's step (in-process, ``__init__`` binds the native step instead)."""
        if self._closed:
            raise _closed()
        return self._backend.step(self.physical_action(action))

    def render(self):
        if self._closed:
            raise _closed()
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; make the env with render_mode='rgb_array'")
            return None
        from .render import render

        return render(self._backend.frame(), self.render_view)

    def close(self):
        """Ends the env (deletes the server's session); calling it again does nothing."""
        if not self._closed:
            self._closed = True
            self._backend.close()


def make(env_id, **config):
    """A ``ServoArenaEnv`` stepped in-process, for a registered env id (``servoarena.env_ids()``)."""
    return ServoArenaEnv(env_id, **config)


def remote(url, env_id, **config):
    """A ``ServoArenaEnv`` stepped by the servoarena server at ``url`` (e.g. ``http://127.0.0.1:8000``)."""
    return ServoArenaEnv(env_id, url=url, **config)
