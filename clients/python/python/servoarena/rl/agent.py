"""A trained agent loaded from the directory ``train`` wrote."""

import json
import pickle
from pathlib import Path

import numpy as np

from .history import History


class Agent:
    """``agent(obs, info=None) -> action``: the deterministic policy, on observations normalised
    with the statistics saved at the end of training, its [-1, 1] output shrunk by the card's
    ``action_scale``, so the action is in the env's normalised action space. An agent trained
    with ``history`` (its last actions in its observation) keeps them itself and needs ``info``:
    ``info["step"] == 0`` (a reset) clears them."""

    def __init__(self, path):
        from stable_baselines3 import PPO, SAC

        path = Path(path)
        # What a scored evaluation declares of the agent (`controller_card`): a learning agent.
        self.card = {"kind": "learned", **json.loads((path / "card.json").read_text())}
        self.env_id = self.card["env_id"]
        algo = {"ppo": PPO, "sac": SAC}[self.card["algo"]]
        self.model = algo.load(path / "model.zip", device="cpu")
        self.scale = float(self.card["hyperparams"]["action_scale"])
        self.history = int(self.card["hyperparams"].get("history", 0))
        self.past = History(self.history, self.model.action_space.shape[0])
        norm = path / "vecnormalize.pkl"
        # VecNormalize pickles without its env; its normalize_obs needs none.
        self.norm = pickle.loads(norm.read_bytes()) if norm.exists() else None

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
        return action * self.scale


def load(path):
    """The agent ``train`` wrote to ``path``."""
    return Agent(path)
