"""servoarena on a Ray cluster (the ``ray`` extra: ``pip install './clients/python[ray]'``, which
brings Ray with RLlib at the version it pins, and with it gymnasium 1.2.2).

- ``rollouts(policy, [(env_id, seed), ...])``: a callable, a built-in law by name or a reference
  agent's directory over the episodes, as Ray tasks spread over the nodes, returned in order and
  bit for bit the same as ``rollouts(..., local=True)``;
- ``sweep(env_ids, db=PATH)``: the built-in variants × ids × public suites as Ray tasks, scored
  in Rust by the runner ``servoarena eval`` uses, then stored by the driver as complete runs,
  all or none;
- ``envelope_sweep(env_id, axes=[...], db=PATH)``: a base id's robustness envelopes, one task per
  built-in variant and point, stored as ``servoarena envelope`` stores them;
- ``register_envs()`` and ``python -m servoarena.cluster.train --env ID --env-runners N
  --envs-per-runner M``: RLlib's PPO with every env runner stepping a servoarena vector env;
  ``load(checkpoint)`` gives the trained policy back for rollouts and scored evaluations.

Ray is imported on first use: ``import servoarena.cluster`` needs only the package.
"""

from .rllib import RllibPolicy, load, register_envs
from .rollouts import RolloutError, rollouts, run_episodes
from .sweeps import envelope_sweep, sweep

__all__ = [
    "RllibPolicy",
    "RolloutError",
    "envelope_sweep",
    "load",
    "register_envs",
    "rollouts",
    "run_episodes",
    "sweep",
]
