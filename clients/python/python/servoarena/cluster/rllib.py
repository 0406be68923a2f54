"""RLlib on servoarena: every env id in Ray's env registry, PPO trained with each env runner
stepping one servoarena vector env (``gym_env_vectorize_mode="vector_entry_point"``: the creator
returns the native vector env, so RLlib does not wrap single envs), and the trained module back
as a policy.

Seeds: the runners' envs start from ``seed`` (0 by default) plus RLlib's per-runner offsets and
go on along their own streams, far below the public suites (from 1,000,000) and never a hidden
suite's 64-bit draw.
"""

import functools
import time
from pathlib import Path

import numpy as np

from .._native import env_ids

PREFIX = "servoarena/"


def _create(env_id, ctx):
    """An RLlib env creator: a vector env of ``num_envs`` members when RLlib asks for one, on
    ``num_threads`` threads (the CPUs its runner was given: more would take other runners' cores)."""
    from ..env import make
    from ..vector import make_vec

    n = ctx.get("num_envs") if ctx else None
    if n is None:
        return make(env_id)
    threads = ctx.get("num_threads")
    return make_vec(env_id, num_envs=int(n), num_threads=None if threads is None else int(threads))


def register_envs():
    """Registers every env id with Ray's registry as ``servoarena/<id>`` (what RLlib's
    ``config.environment(...)`` names); the registry reaches every worker of the cluster."""
    from ray.tune.registry import register_env

    for env_id in env_ids():
        register_env(PREFIX + env_id, functools.partial(_create, env_id))


def ppo_config(env_id, *, env_runners=1, envs_per_runner=8, seed=0, train_batch=4000, minibatch=128, epochs=10):
    """RLlib's PPO (its defaults but the batch sizes) on ``env_id``, on ``env_runners`` runners of
    one CPU each, each stepping a vector env of ``envs_per_runner`` members."""
    from ray.rllib.algorithms.ppo import PPOConfig

    return (
        PPOConfig()
        .environment(PREFIX + env_id, env_config={"num_threads": 1})
        .env_runners(
            num_env_runners=env_runners,
            num_envs_per_env_runner=envs_per_runner,
            num_cpus_per_env_runner=1,
            gym_env_vectorize_mode="vector_entry_point",
        )
        .learners(num_learners=0)
        .training(train_batch_size_per_learner=train_batch, minibatch_size=minibatch, num_epochs=epochs)
        .debugging(seed=seed)
    )


def train(env_id, *, iterations, out, log=print, **config):
    """Trains PPO (``ppo_config(env_id, **config)``) for ``iterations`` iterations, saves the
    algorithm's checkpoint to ``out`` and returns one dict per iteration (env steps so far, the
    runners' mean episode return, seconds)."""
    register_envs()
    algo = ppo_config(env_id, **config).build_algo()
    history = []
    try:
        for i in range(iterations):
            t0 = time.perf_counter()
            r = algo.train()
            runners = r.get("env_runners", {})
            row = {
                "iteration": i + 1,
                "env_steps": int(runners.get("num_env_steps_sampled_lifetime", 0)),
                "episode_return_mean": runners.get("episode_return_mean"),
                "seconds": time.perf_counter() - t0,
            }
            history.append(row)
            log(row)
        algo.save_to_path(str(Path(out).resolve()))
    finally:
        algo.stop()
    return history


class RllibPolicy:
    """``policy(obs, info=None) -> action``: the deterministic action (the Gaussian's mean) of
    the RL module a PPO checkpoint holds, in the env's normalised action space."""

    def __init__(self, checkpoint):
        from ray.rllib.core.rl_module.rl_module import RLModule

        path = Path(checkpoint).resolve() / "learner_group" / "learner" / "rl_module" / "default_policy"
        self.module = RLModule.from_checkpoint(str(path))

    def __call__(self, obs, info=None):
        import torch

        with torch.no_grad():
            out = self.module.forward_inference({"obs": torch.as_tensor(np.asarray(obs, dtype=np.float32)[None])})
        inputs = out["action_dist_inputs"][0].numpy()
        return np.clip(inputs[: inputs.shape[0] // 2], -1.0, 1.0).astype(np.float32)


def load(checkpoint):
    """The policy of a checkpoint ``train`` saved (see ``RllibPolicy``)."""
    return RllibPolicy(checkpoint)
