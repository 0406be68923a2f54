"""Training a Stable-Baselines3 agent on the in-process env, saved with its observation
normalisation, a card and its learning curves (the command line: ``python -m
servoarena.rl``)."""

import argparse
import functools
import json
import os
import platform
import shlex
import sys
import time
from pathlib import Path

import numpy as np

import servoarena

from .._native import PUBLIC_SEED_BASE, env_id_parts
from .wrappers import wrap

#: The curves' held-out seeds start here: above every training seed, below the public suites'.
CURVE_SEED_BASE = 500_000
assert CURVE_SEED_BASE < PUBLIC_SEED_BASE

# The keys train reads itself; the others go to the Stable-Baselines3 algorithm as they are.
_OWN = ("n_envs", "steps", "normalize", "policy", "env_wrapper")
_ALGOS = ("ppo", "sac")


def hyperparams(algo, env_id):
    """The hyperparameters for ``algo`` on ``env_id``, from ``hyperparams/<algo>.json``: those of
    its plant (``FreeCamera``, ``Arm``, ``ArmDynamic``) with the id's own entry over them."""
    if algo not in _ALGOS:
        raise ValueError(f"algo is 'ppo' or 'sac', got {algo!r}")
    table = json.loads((Path(__file__).parent / "hyperparams" / f"{algo}.json").read_text())
    plant = env_id_parts(env_id)["plant"]
    if plant not in table["plants"]:
        raise ValueError(f"no {algo} hyperparameters for the plant of {env_id!r}")
    return {**table["plants"][plant], **table["ids"].get(env_id, {})}


def _make(env_id, env_wrapper):
    """The env as the policy sees it: in the wrappers ``env_wrapper`` names."""
    return wrap(servoarena.make(env_id), env_wrapper)


def _vec_env(env_id, n_envs, env_wrapper, kind):
    """The training envs, each in the wrappers of ``env_wrapper``: ``native`` (the native vector
    env behind SB3's VecEnv; one Rust call a step) or ``dummy`` (SB3's DummyVecEnv over
    ``servoarena.make``). Both give the same episodes."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    if kind == "dummy":
        return DummyVecEnv([functools.partial(_make, env_id, env_wrapper) for _ in range(n_envs)])
    if kind != "native":
        raise ValueError(f"vec_env is 'native' or 'dummy', got {kind!r}")
    from .vec_env import NativeVecEnv

    return NativeVecEnv(env_id, n_envs, env_wrapper)


def _curve_point(model, vec_env, env_id, env_wrapper, episodes):
    """The deterministic policy on the held-out seeds: success rate, median final ||e|| and
    mean episode length."""
    env = _make(env_id, env_wrapper)
    successes, errors, lengths = 0, [], []
    try:
        for j in range(episodes):
            obs, info = env.reset(seed=CURVE_SEED_BASE + j)
            steps = 0
            while True:
                o = vec_env.normalize_obs(obs) if hasattr(vec_env, "normalize_obs") else obs
                a, _ = model.predict(o, deterministic=True)
                obs, _, terminated, truncated, info = env.step(a)
                steps += 1
                if terminated or truncated:
                    break
            successes += bool(info["is_success"])
            errors.append(float(np.sqrt(info["e2"])))
            lengths.append(steps)
    finally:
        env.close()
    return {
        "success_rate": successes / episodes,
        "median_final_error": float(np.median(errors)),
        "mean_length": float(np.mean(lengths)),
    }


def _plot(curve, env_id, algo, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = [p["steps"] for p in curve]
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    for ax, key, label in zip(
        axes,
        ["success_rate", "median_final_error", "mean_length"],
        ["success rate", "median final ||e||", "mean episode length (steps)"],
    ):
        ax.plot(steps, [p[key] for p in curve], marker="o")
        ax.set_xlabel("env steps")
        ax.set_title(label)
        if key == "median_final_error":
            ax.set_yscale("log")
        if key == "success_rate":
            ax.set_ylim(-0.05, 1.05)
    fig.suptitle(f"{algo} on {env_id}: held-out seeds from {CURVE_SEED_BASE}")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def train(
    env_id,
    algo="ppo",
    *,
    out,
    steps=None,
    seed=0,
    init=None,
    eval_every=None,
    eval_episodes=10,
    progress_bar=True,
    overrides=None,
    force=False,
    vec_env=None,
):
    """Trains ``algo`` (``"ppo"`` or ``"sac"``) on ``env_id`` for ``steps`` env steps (the
    hyperparameters' default when None) and writes ``out``: ``model.zip``, ``vecnormalize.pkl``,
    ``card.json`` (command, seed, hyperparameters, wall time, machine, versions, the curve) and
    ``curves.png``. ``overrides`` replaces hyperparameters. ``init``, an agent's directory,
    starts from that agent's model and its normalisation, frozen, instead of a fresh policy (a
    curriculum: a tier's agent from its v1 agent); the card counts this run's steps and time,
    and the chain's in ``total_steps`` and ``total_wall_s``. A directory that already holds an
    agent (a ``model.zip`` or ``card.json``) is written over only with ``force``: the shipped
    agents live in such directories. PPO collects whole rollouts (``n_envs * n_steps`` steps),
    so ``steps`` rounds up to a multiple of one; the rounding is printed, and the card counts
    the steps taken. ``vec_env`` picks the training envs: ``native`` (the native vector env,
    the default) or ``dummy`` (DummyVecEnv): the same run either way, the native one faster. Returns ``out`` as a Path."""
    import stable_baselines3
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecNormalize

    hp = {**hyperparams(algo, env_id), **(overrides or {})}
    steps = int(steps or hp["steps"])
    hp["steps"] = steps
    n_envs, env_wrapper = int(hp["n_envs"]), hp.get("env_wrapper", [])
    if not 0 <= seed <= CURVE_SEED_BASE - n_envs:
        raise ValueError(f"the training seeds must stay below {CURVE_SEED_BASE}, the curves' seeds")
    eval_every = int(eval_every or max(steps // 20, 1))
    out = Path(out)
    held = [name for name in ("model.zip", "card.json") if (out / name).exists()]
    if held and not force:
        raise FileExistsError(f"{out} holds an agent ({', '.join(held)}); pass force=True (--force) to write over it")
    taken = _steps_taken(algo, steps, n_envs, hp)
    if taken != steps:
        rollout = n_envs * int(hp.get("n_steps", 2048))
        print(f"ppo collects whole rollouts of {rollout:,} steps ({n_envs} envs x n_steps {rollout // n_envs}): "
              f"{steps:,} steps round up to {taken:,}", file=sys.stderr, flush=True)
    out.mkdir(parents=True, exist_ok=True)

    kind = vec_env or "native"
    vec_env = _vec_env(env_id, n_envs, env_wrapper, kind)
    kwargs = {k: v for k, v in hp.items() if k not in _OWN}
    cls = {"ppo": PPO, "sac": SAC}[algo]
    start = None
    if init is None:
        if hp["normalize"]:
            vec_env = VecNormalize(vec_env, norm_obs=True, norm_reward=True, gamma=hp.get("gamma", 0.99))
        model = cls(hp["policy"], vec_env, seed=seed, device="cpu", verbose=0, **kwargs)
    else:
        init = Path(init)
        start = json.loads((init / "card.json").read_text())
        pairs = {"algo": (algo, start["algo"])}
        pairs.update({k: (hp.get(k), start["hyperparams"].get(k)) for k in ("env_wrapper", "normalize")})
        for key, (mine, theirs) in pairs.items():
            if mine != theirs:
                raise ValueError(f"{key} is {mine!r} here but {theirs!r} for the agent in {init}")
        first = _make(start["env_id"], env_wrapper)
        # The bounds may differ (a miscalibrated camera's wider image); the layout may not.
        shapes = [(x.shape, x.dtype) for x in (first.observation_space, first.action_space)]
        first.close()
        if shapes != [(x.shape, x.dtype) for x in (vec_env.observation_space, vec_env.action_space)]:
            raise ValueError(f"{env_id} and {start['env_id']} (the agent in {init}) have different spaces")
        if hp["normalize"]:
            # Frozen: updated on the wider starts, the statistics would shift every input of the
            # trained network (a Roll agent fell from 8/10 to 0/10 in 75k steps; frozen, it rose).
            vec_env = VecNormalize.load(str(init / "vecnormalize.pkl"), vec_env)
            vec_env.training, vec_env.norm_reward = False, True
        spaces = {"observation_space": vec_env.observation_space, "action_space": vec_env.action_space}
        # The network (policy_kwargs) is the agent's; the other keys apply to this run.
        kwargs.pop("policy_kwargs", None)
        model = cls.load(init / "model.zip", env=vec_env, device="cpu", custom_objects=spaces, **kwargs)
        model.set_random_seed(seed)

    curve = []

    class Curve(BaseCallback):
        """A point of the learning curve every ``eval_every`` env steps, and one at the end."""

        def __init__(self):
            super().__init__()
            self.next = eval_every

        def _on_step(self):
            if self.num_timesteps >= self.next:
                self.next += eval_every
                curve.append({"steps": self.num_timesteps, **_curve_point(model, vec_env, env_id, env_wrapper, eval_episodes)})
                if not progress_bar:  # a log line per point instead of the bar
                    p = curve[-1]
                    print(f"{p['steps']} steps: success {p['success_rate']:.2f}, median final ||e|| "
                          f"{p['median_final_error']:.3g}, mean length {p['mean_length']:.1f}", file=sys.stderr, flush=True)
            return True

    started = time.time()
    model.learn(total_timesteps=steps, callback=Curve(), progress_bar=progress_bar)
    wall = time.time() - started
    if not curve or curve[-1]["steps"] != model.num_timesteps:
        curve.append({"steps": model.num_timesteps, **_curve_point(model, vec_env, env_id, env_wrapper, eval_episodes)})

    model.save(out / "model.zip")
    if hp["normalize"]:
        vec_env.save(str(out / "vecnormalize.pkl"))
    vec_env.close()
    before = start or {}  # the chain this run continues (empty from a fresh policy)
    card = {
        "kind": "learned",
        "env_id": env_id,
        "algo": algo,
        "seed": seed,
        "steps": model.num_timesteps,
        "hyperparams": hp,
        "vec_env": kind,
        "command": "python -m servoarena.rl "
        + shlex.join(
            ["--env", env_id, "--algo", algo, "--steps", str(steps), "--seed", str(seed)]
            + (["--init", str(init)] if init is not None else [])
            + [x for k, v in (overrides or {}).items() for x in ("--hyper", f"{k}={json.dumps(v)}")]
            + ["--vec-env", kind]
            + ["--out", str(out)]
            + (["--force"] if force else [])
        ),
        "wall_s": round(wall, 1),
        # The start's command and its own start: the whole chain reruns from this card, even
        # where a run wrote over the agent it started from.
        "init": None
        if start is None
        else {k: start.get(k) for k in ("env_id", "steps", "command", "init")} | {"path": str(init)},
        "total_steps": model.num_timesteps + before.get("total_steps", before.get("steps", 0)),
        "total_wall_s": round(wall + before.get("total_wall_s", before.get("wall_s", 0)), 1),
        "machine": {"node": platform.node(), "cpus": os.cpu_count(), "platform": platform.platform()},
        "versions": {
            "servoarena": getattr(servoarena, "__version__", "0.1.0"),
            "stable_baselines3": stable_baselines3.__version__,
            "torch": torch.__version__,
            "python": sys.version.split()[0],
        },
        "curve_seeds": [CURVE_SEED_BASE, CURVE_SEED_BASE + eval_episodes],
        "curve": curve,
    }
    (out / "card.json").write_text(json.dumps(card, indent=2) + "\n")
    _plot(curve, env_id, algo, out / "curves.png")
    return out


def _steps_taken(algo, steps, n_envs, hp):
    """The env steps ``learn(total_timesteps=steps)`` takes: PPO stops only after a whole
    rollout of ``n_envs * n_steps`` (Stable-Baselines3's default n_steps is 2048); SAC steps
    all of its envs at once, ``n_envs`` at a time."""
    chunk = n_envs * int(hp.get("n_steps", 2048)) if algo == "ppo" else n_envs
    return -(-steps // chunk) * chunk


def _value(text):
    """A ``--hyper`` value: JSON where it parses (numbers, true, lists), else the string."""
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m servoarena.rl", description="Trains a Stable-Baselines3 agent on a servoarena env.")
    p.add_argument("--env", required=True, choices=servoarena.env_ids(), metavar="ID")
    p.add_argument("--algo", choices=["ppo", "sac"], default="ppo")
    p.add_argument("--steps", type=int, help="env steps (the default in hyperparams/ALGO.json)")
    p.add_argument("--out", required=True, help="the agent's directory (created; one holding an agent needs --force)")
    p.add_argument("--force", action="store_true", help="write over the agent already in --out")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--init", metavar="DIR", help="start from the agent in DIR (its model and normalisation)")
    p.add_argument("--eval-every", type=int, help="env steps between curve points (steps / 20)")
    p.add_argument("--eval-episodes", type=int, default=10)
    p.add_argument("--hyper", action="append", default=[], metavar="KEY=VALUE", help="override a hyperparameter")
    p.add_argument("--no-progress", action="store_true", help="a line on stderr per curve point instead of the bar")
    p.add_argument("--vec-env", choices=["native", "dummy"],
                   help="the training envs (native by default, or SB3's DummyVecEnv: the same run either way)")
    args = p.parse_args(argv)
    overrides = {}
    for item in args.hyper:
        key, sep, value = item.partition("=")
        if not sep:
            p.error(f"--hyper takes KEY=VALUE, got {item!r}")
        overrides[key] = _value(value)
    try:
        out = train(
            args.env,
            args.algo,
            out=args.out,
            steps=args.steps,
            seed=args.seed,
            init=args.init,
            eval_every=args.eval_every,
            eval_episodes=args.eval_episodes,
            progress_bar=not args.no_progress,
            overrides=overrides,
            force=args.force,
            vec_env=args.vec_env,
        )
    except FileExistsError as e:
        p.error(str(e))
    print(out)
