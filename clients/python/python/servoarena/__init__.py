"""servoarena: visual-servoing benchmark envs for gymnasium, simulated in Rust.

- ``servoarena.make(env_id, **config)``: a ``gymnasium.Env`` stepping the Rust env in-process
  (the GIL released while it runs);
- ``servoarena.remote(url, env_id, **config)``: the same env on a servoarena server, over HTTP;
- ``servoarena.make_vec(env_id, num_envs, autoreset_mode=..., url=None)``: a gymnasium
  ``VectorEnv``, in-process or on the server's batch API;
- ``servoarena.baseline(name, env)``: a built-in servo law as a policy;
- ``servoarena.evaluate(policy, env_id, url=..., token=..., controller_name=...)``: a policy
  through a server-scored evaluation suite, onto the server's leaderboard.

Every env id is registered with gymnasium as ``servoarena/<env id>``, with a vector entry point:
``gymnasium.make("servoarena/ThreePoints-Arm-v1")``, ``gymnasium.make_vec(..., num_envs=4)``.
"""

from ._native import env_ids
from .baseline import Baseline, baseline
from .env import ServoArenaEnv, make, remote
from .evaluate import envelope_points, evaluate
from .vector import ServoArenaVectorEnv, make_vec

__all__ = [
    "Baseline",
    "ServoArenaEnv",
    "ServoArenaVectorEnv",
    "baseline",
    "env_ids",
    "envelope_points",
    "evaluate",
    "make",
    "make_vec",
    "remote",
]


def _register():
    import gymnasium

    for env_id in env_ids():
        name = f"servoarena/{env_id}"
        if name not in gymnasium.registry:
            gymnasium.register(
                id=name,
                entry_point="servoarena.env:ServoArenaEnv",
                vector_entry_point="servoarena.vector:make_vec",
                kwargs={"env_id": env_id},
            )


_register()
