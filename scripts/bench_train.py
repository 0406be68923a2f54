#!/usr/bin/env python3
"""A real training run's speed: env-steps/s of ``servoarena.rl.train`` (PPO, 8 envs, the
hyperparameters of its plant but a short rollout) on the native vector env and on
Stable-Baselines3's DummyVecEnv, idle and beside one CPU-bound process, so that the choice the
training entry point makes is measured where it is used. The two give the same run (the same
episodes and weights; tests/test_vec_env.py checks it): only the time differs.

Used by scripts/bench-train.sh, which writes docs/benchmarks/bench-train.md.
"""

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
import warnings

import bench_report
import servoarena.rl

warnings.simplefilter("ignore")

ENVS = ["ThreePoints-FreeCamera-v2", "ThreePoints-ArmDynamic-v2"]
KINDS = ["native", "dummy"]
LOADS = {"idle": 0, "one busy process": 1}

ABOUT = """
env-steps/s of a whole `servoarena.rl.train` run (`python -m servoarena.rl`): PPO on 8 envs,
the plant's hyperparameters with `n_steps` 256 (rollouts of 2,048 steps), its learning updates
(torch on the CPU, its default threads) and one curve point of 2 episodes at the end included:
what a user's training gets. `vec_env` is the training entry point's choice: `native`
(servoarena's vector env behind SB3's VecEnv, `servoarena.rl.vec_env`; the default for an agent
whose card names no wrappers) or `dummy` (SB3's DummyVecEnv over `servoarena.make`). Idle and
beside one CPU-bound process at this process's priority, started and stopped by the script.
Each figure is the median of the rounds; the rounds alternate the two.
"""


def one(env_id, kind, steps):
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        servoarena.rl.train(env_id, "ppo", out=out, steps=steps, seed=0, eval_every=steps, eval_episodes=2,
                            progress_bar=False, overrides={"n_envs": 8, "n_steps": 256}, vec_env=kind)
        return steps / (time.perf_counter() - start)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--steps", type=int, default=8192, help="env steps per training run")
    p.add_argument("--write", default="")
    p.add_argument("--command", default="")
    args = p.parse_args()
    load = bench_report.Load()
    rows = []
    for name, k in LOADS.items():
        procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(k)]
        try:
            for env_id in ENVS:
                rates = {kind: [] for kind in KINDS}
                for _ in range(args.rounds):
                    for kind in KINDS:
                        rates[kind].append(one(env_id, kind, args.steps))
                med = {kind: statistics.median(v) for kind, v in rates.items()}
                print(json.dumps({"load": name, "env": env_id, **{k: round(v) for k, v in med.items()}}), flush=True)
                rows.append([env_id, name, f"{med['native']:,.0f}", f"{med['dummy']:,.0f}",
                             f"{med['native'] / med['dummy']:.2f}×"])
        finally:
            for q in procs:
                q.kill()
                q.wait()
    about = ABOUT + f"\nRounds: {args.rounds} runs of {args.steps:,} env steps per case."
    command = args.command or f"scripts/bench_train.py --rounds {args.rounds} --steps {args.steps}"
    bench_report.write(args.write, "A training run on the native vector env and on DummyVecEnv", about, command, load, [
        ("env-steps/s of the whole run (median of the rounds)",
         bench_report.table(["env", "load", "native", "dummy", "native / dummy"], rows)),
    ])


if __name__ == "__main__":
    main()
