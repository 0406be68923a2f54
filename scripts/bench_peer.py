#!/usr/bin/env python3
"""Benchmark the peer env, gymnasium's MuJoCo Reacher-v5, on this machine.

The servoarena env is compared with Reacher-v5 measured in the same run
(scripts/bench-arm.sh), so that the ratio does not depend on the machine.
Prints one JSON line: gymnasium's env.step rate and the raw mj_step rate.
"""

import argparse
import json
import time

import gymnasium
import mujoco
import numpy as np

PEER = "Reacher-v5"
WARMUP = 500


def run_env(env, actions, seed):
    """Step through `actions`, resetting at episode end; returns seconds."""
    env.reset(seed=seed)
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return time.perf_counter() - start


def run_raw(env, actions):
    """Same actions straight into mj_step, frame_skip times per env step."""
    model, data = env.unwrapped.model, env.unwrapped.data
    frame_skip = env.unwrapped.frame_skip
    mujoco.mj_resetData(model, data)
    start = time.perf_counter()
    for a in actions:
        data.ctrl[:] = a
        for _ in range(frame_skip):
            mujoco.mj_step(model, data)
    return time.perf_counter() - start


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=20000)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    if args.steps <= 0:
        p.error("--steps must be positive")

    env = gymnasium.make(PEER)
    env.action_space.seed(args.seed)
    actions = np.array([env.action_space.sample() for _ in range(args.steps)])

    run_env(env, actions[:WARMUP], args.seed)
    seconds = run_env(env, actions, args.seed)
    run_raw(env, actions[:WARMUP])
    raw_seconds = run_raw(env, actions)
    env.close()

    print(json.dumps({
        "peer": PEER,
        "steps": args.steps,
        "seconds": round(seconds, 6),
        "steps_per_s": round(args.steps / seconds, 1),
        "raw_mujoco_env_steps_per_s": round(args.steps / raw_seconds, 1),
        "gymnasium": gymnasium.__version__,
        "mujoco": mujoco.__version__,
    }))


if __name__ == "__main__":
    main()
