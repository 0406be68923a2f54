"""Episodes of a policy fanned out over a Ray cluster as tasks, returned in the order asked for.

One function, ``run_episodes``, runs a chunk of episodes wherever it is called: in this process
for ``local=True``, in a Ray worker otherwise. Episodes are deterministic (the env's seed fixes
the start, the policy fixes the actions), so a chunk Ray retries after losing its node gives
what the lost one would have: the results are bit for bit the local ones.
"""

import functools
import hashlib
import json
from pathlib import Path

from ..policy import as_policy

# Tasks lost with their node are retried this many times on the nodes left; an exception the
# policy raises is not retried (it would raise again).
MAX_RETRIES = 3


class RolloutError(RuntimeError):
    """A policy or env failed on an episode; the message names the episode."""


def policy_for(policy, env):
    """``policy`` as ``(obs, info) -> action`` on ``env``: a callable (see ``as_policy``), a
    directory that ``servoarena.rl.train`` wrote (its reference agent), or a built-in law's
    name."""
    if callable(policy):
        return as_policy(policy)
    if isinstance(policy, (str, Path)) and (Path(policy) / "card.json").is_file():
        return _agent(str(Path(policy).resolve()))
    if isinstance(policy, str):
        from ..baseline import baseline

        return baseline(policy, env)
    raise TypeError(f"a policy is a callable, a reference agent's directory or a built-in name, not {policy!r}")


@functools.lru_cache(maxsize=8)
def _agent(path):
    from ..rl import load

    return load(path)


@functools.lru_cache(maxsize=64)
def _env(env_id, config_json):
    """One env per id and config in each process, kept across tasks: a reset depends on its seed
    and options only, never on the episodes before it, and building an arm costs milliseconds."""
    from ..env import make

    return make(env_id, **json.loads(config_json))


def run_episodes(policy, env_id, jobs, config=None):
    """Each ``(index, seed)`` of ``jobs`` as one episode of ``env_id`` (this process's env of
    that id and config, reset per episode), a dict per episode: the counts, the outcome, the
    final state hash and a SHA-256 over every step's state hash (the trajectory, bit for bit)."""
    env = _env(env_id, json.dumps(config or {}, sort_keys=True))
    act = policy_for(policy, env)
    return [_episode(env, act, env_id, i, seed) for i, seed in jobs]


def _episode(env, act, env_id, index, seed):
    try:
        obs, info = env.reset(seed=seed)
        trajectory = hashlib.sha256(info["state_hash"].encode())
        steps, ret = 0, 0.0
        while True:
            obs, reward, terminated, truncated, info = env.step(act(obs, info))
            steps += 1
            ret += float(reward)
            trajectory.update(info["state_hash"].encode())
            if terminated or truncated:
                break
    except Exception as e:
        raise RolloutError(f"episode {index} ({env_id}, seed {seed}): {type(e).__name__}: {e}") from e
    return {
        "episode": index,
        "env_id": env_id,
        "seed": seed,
        "steps": steps,
        "return": ret,
        "success": bool(info.get("is_success", False)),
        "reason": info.get("reason"),
        "final_e2": float(info["e2"]),
        "state_hash": info["state_hash"],
        "trajectory_hash": trajectory.hexdigest(),
    }


def _chunks(episodes, size):
    """(env id, [(index, seed), ...]) runs of at most ``size`` consecutive episodes of one id."""
    out = []
    for i, (env_id, seed) in enumerate(episodes):
        if out and out[-1][0] == env_id and len(out[-1][1]) < size:
            out[-1][1].append((i, seed))
        else:
            out.append((env_id, [(i, seed)]))
    return out


def rollouts(policy, episodes, *, episodes_per_task=8, config=None, local=False, task_options=None):
    """``policy`` over ``episodes`` (a list of ``(env_id, seed)``), in that order: one dict per
    episode (see ``run_episodes``), with ``node_id``, the Ray node that ran it (None locally).

    On Ray (``ray.init`` first, or a local Ray is started), episodes go out in tasks of up to
    ``episodes_per_task`` consecutive episodes of one id, one CPU each, spread over the nodes; a
    task whose node dies is retried on the others. ``policy`` is what ``policy_for`` reads; a
    callable is shipped to the workers with cloudpickle, a name or a directory is resolved there
    (the package, and for an agent Stable-Baselines3, installed on every node). A policy that
    raises ends the call with a ``RolloutError`` naming the episode. ``task_options`` go to
    Ray's ``.options`` for every task (``resources``, ``runtime_env``, a scheduling strategy).
    """
    episodes = [(str(e), int(s)) for e, s in episodes]
    chunks = _chunks(episodes, max(1, int(episodes_per_task)))
    if local:
        results = [run_episodes(policy, env_id, jobs, config) for env_id, jobs in chunks]
        return [dict(r, node_id=None) for rs in results for r in rs]

    import ray

    task = remote(_remote_chunk, task_options)
    ref = ray.put(policy)
    try:
        results = ray.get([task.remote(ref, env_id, jobs, config) for env_id, jobs in chunks])
    except ray.exceptions.RayTaskError as e:
        cause = e.as_instanceof_cause()
        if isinstance(cause, RolloutError):
            raise RolloutError(str(cause.args[0]) if cause.args else str(cause)) from None
        raise
    return [r for rs in results for r in rs]


def remote(f, task_options=None):
    """``f`` as a Ray task of one CPU, spread over the nodes, retried where its node dies."""
    import ray

    defaults = {"num_cpus": 1, "max_retries": MAX_RETRIES, "retry_exceptions": False, "scheduling_strategy": "SPREAD"}
    return ray.remote(f).options(**{**defaults, **(task_options or {})})


def _remote_chunk(policy, env_id, jobs, config):
    import ray

    node = ray.get_runtime_context().get_node_id()
    return [dict(r, node_id=node) for r in run_episodes(policy, env_id, jobs, config)]


__all__ = ["MAX_RETRIES", "RolloutError", "policy_for", "rollouts", "run_episodes"]
