"""The gymnasium wrappers an agent is trained in, named on its card (``env_wrapper``, as
rl-baselines3-zoo names them), so that a stock ``PPO.load`` in ``wrap(env, card)`` acts as the
agent ``servoarena.rl.load`` gives."""

import importlib

import gymnasium
import numpy as np

SCALE = "servoarena.rl.wrappers.ScaleAction"
HISTORY = "servoarena.rl.wrappers.ActionHistory"


class ScaleAction(gymnasium.ActionWrapper):
    """The policy's action clipped to [-1, 1] and times ``scale``, in the env's normalised action
    space: at scale 1 a step is 1 m/s and 90 deg/s per axis for 40 ms, and a learner swings past a
    sub-millimetre goal."""

    def __init__(self, env, scale):
        super().__init__(env)
        self.scale = float(scale)

    def action(self, action):
        return scaled(action, self.scale)


def scaled(action, scale):
    return np.clip(action, -1.0, 1.0) * scale


class History:
    """The last ``k`` actions of an ``n``-dimensional policy, clipped to [-1, 1], newest first,
    zeros at the start of an episode: with latency in the loop, the commands still in flight,
    which the image does not show."""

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


class ActionHistory(gymnasium.Wrapper):
    """The observation with the policy's last ``k`` actions appended (a ``History``)."""

    def __init__(self, env, k):
        super().__init__(env)
        n = env.action_space.shape[0]
        inner = env.observation_space
        ones = np.ones(n * k, np.float32)
        self.observation_space = gymnasium.spaces.Box(
            np.concatenate([inner.low, -ones]), np.concatenate([inner.high, ones]), dtype=np.float32
        )
        self.history = History(k, n)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.history.clear()
        return self.history.observe(obs), info

    def step(self, action):
        self.history.push(action)
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self.history.observe(obs), reward, terminated, truncated, info


def entries(env_wrapper):
    """``env_wrapper`` (zoo's form: a list of dotted class names, each alone or as a one-key dict
    of its keyword arguments) as ``[(name, kwargs), ...]``."""
    out = []
    for item in env_wrapper or []:
        if isinstance(item, str):
            out.append((item, {}))
        elif isinstance(item, dict) and len(item) == 1:
            (name, kwargs), = item.items()
            out.append((name, dict(kwargs or {})))
        else:
            raise ValueError(f"an env_wrapper entry is a class name or {{name: kwargs}}, got {item!r}")
    return out


def kwargs_of(env_wrapper, name):
    """The keyword arguments of wrapper ``name`` in ``env_wrapper``, or None where it is absent."""
    return next((kw for n, kw in entries(env_wrapper) if n == name), None)


def wrap(env, env_wrapper):
    """``env`` in the wrappers of ``env_wrapper``, the first innermost (as the zoo applies them)."""
    for name, kwargs in entries(env_wrapper):
        module, _, cls = name.rpartition(".")
        env = getattr(importlib.import_module(module), cls)(env, **kwargs)
    return env
