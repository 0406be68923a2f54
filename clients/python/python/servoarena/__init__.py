"""servoarena: visual-servoing benchmark envs for gymnasium, simulated in Rust.

``servoarena.make(env_id, **config)`` gives a ``gymnasium.Env`` that steps the Rust env in-process
(the GIL released while it runs). Every env id is also registered with gymnasium as
``servoarena/<env id>``, so ``gymnasium.make("servoarena/ThreePoints-Arm-v1")`` works too.
"""

from ._native import env_ids
from .env import ServoArenaEnv, make

__all__ = ["ServoArenaEnv", "env_ids", "make"]


def _register():
    import gymnasium

    for env_id in env_ids():
        name = f"servoarena/{env_id}"
        if name not in gymnasium.registry:
            gymnasium.register(id=name, entry_point="servoarena.env:ServoArenaEnv", kwargs={"env_id": env_id})


_register()
