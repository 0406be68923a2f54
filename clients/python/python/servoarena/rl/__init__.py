"""Learning agents on servoarena (the ``rl`` extra: ``pip install './clients/python[rl]'``, which
brings Stable-Baselines3).

- ``servoarena.rl.train(env_id, algo="ppo", out=DIR)``, or ``python -m servoarena.rl --env ID
  --algo {ppo,sac} --steps N --out DIR``: trains on the in-process env with the hyperparameters
  of ``hyperparams/<algo>.json`` for the env's plant and id, in the wrappers they name
  (``servoarena.rl.wrappers``), and writes the model, its normalisation, a card and the learning
  curves to ``DIR``;
- ``servoarena.rl.load(DIR)``: the trained agent as a policy ``agent(obs, info) -> action`` on
  the plain env, in its normalised action space, ready for ``servoarena.evaluate``.

Seeds: training runs on seeds ``seed .. seed + n_envs - 1`` (0 by default) and the streams each
env continues from them; the learning curves are evaluated on the held-out seeds from
``CURVE_SEED_BASE``; the public suites start at 1,000,000 and the hidden suites are 64-bit draws
the server keeps, so no training or curve episode is a suite's.
"""

from .agent import Agent, load
from .training import CURVE_SEED_BASE, hyperparams, train

__all__ = ["CURVE_SEED_BASE", "Agent", "hyperparams", "load", "train"]
