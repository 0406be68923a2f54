"""A trained agent loaded from the directory ``train`` wrote."""

import json
import pickle
from pathlib import Path

import numpy as np

from .wrappers import HISTORY, SCALE, History, entries, kwargs_of, scaled, wrap


class Agent:
    """``agent(obs, info) -> action``: the deterministic policy acting on the plain env, in its
    normalised action space. It replays the wrappers its card names (``env_wrapper``: the action
    scale, and the last actions kept beside the observation, which ``info["step"] == 0``, a
    reset, clears) and the observation statistics saved at the end of training, so its actions
    are those of a stock ``PPO.load`` acting in ``agent.wrap(env)`` behind the saved
    ``VecNormalize``."""

    def __init__(self, path):
        from stable_baselines3 import PPO, SAC

        path = Path(path)
        # What a scored evaluation declares of the agent (`controller_card`): a learning agent.
        self.card = {"kind": "learned", **json.loads((path / "card.json").read_text())}
        self.env_id = self.card["env_id"]
        self.env_wrapper = self.card["hyperparams"].get("env_wrapper", [])
        unknown = [name for name, _ in entries(self.env_wrapper) if name not in (SCALE, HISTORY)]
        if unknown:
            raise ValueError(f"the agent's wrappers {unknown} are not ones it can replay: use a stock model in wrap()")
        algo = {"ppo": PPO, "sac": SAC}[self.card["algo"]]
        self.model = algo.load(path / "model.zip", device="cpu")
        self.scale = float((kwargs_of(self.env_wrapper, SCALE) or {"scale": 1.0})["scale"])
        self.history = int((kwargs_of(self.env_wrapper, HISTORY) or {"k": 0})["k"])
        self.past = History(self.history, self.model.action_space.shape[0])
        norm = path / "vecnormalize.pkl"
        # VecNormalize pickles without its env; its normalize_obs needs none.
        self.norm = pickle.loads(norm.read_bytes()) if norm.exists() else None

    def wrap(self, env):
        """``env`` in the wrappers the agent was trained in: what its model acts on."""
        return wrap(env, self.env_wrapper)

    def __call__(self, obs, info=None):
        obs = np.asarray(obs, dtype=np.float32)
        if self.history:
            if info is None:
                raise ValueError("this agent keeps its last actions: call it with the env's info")
            if info["step"] == 0:
                self.past.clear()
            obs = self.past.observe(obs)
        if self.norm is not None:
            obs = self.norm.normalize_obs(obs)
        action, _ = self.model.predict(obs, deterministic=True)
        action = np.clip(action, -1.0, 1.0)
        if self.history:
            self.past.push(action)
        return scaled(action, self.scale)


def load(path):
    """The agent ``train`` wrote to ``path``."""
    return Agent(path)
