#!/usr/bin/env python3
"""The vector env beside a busy learner: env-steps/s of servoarena's in-process vector env at
n = 1, 16, 64 and 256 on the three plants, beside one env stepped serially, gymnasium's
SyncVectorEnv and EnvPool's Reacher-v5, idle, beside one CPU-bound process and beside one per
core. The busy processes are started and stopped here, at this process's priority; every
figure is the median of the rounds, which interleave every case so that drift touches all alike.

Used by scripts/bench-vector.sh, which builds the package and writes docs/benchmarks/bench-vector.md.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
import warnings

import gymnasium
import numpy as np

import bench_report
import servoarena

warnings.simplefilter("ignore")  # v1 ids are "out of date" beside their v2: the same speed

PLANTS = ["ThreePoints-FreeCamera-v1", "ThreePoints-Arm-v1", "ThreePoints-ArmDynamic-v1"]
SIZES = [1, 16, 64, 256]
PEER = "Reacher-v5"
CORES = os.cpu_count() or 1
LOADS = {"idle": 0, "one busy process": 1, f"one per core ({CORES})": CORES}

ABOUT = f"""
env-steps/s (members × vector steps per second) of `servoarena.make_vec` (the native vector env,
in-process) at n = {", ".join(map(str, SIZES))} on the three plants, beside one env stepped in a
loop (`servoarena.make`, "serial") and gymnasium's `SyncVectorEnv` of 16 such envs, and beside
EnvPool's `Reacher-v5` at n = 16, 64 and 256 with `num_threads` = the cores. Three loads: idle,
beside one CPU-bound process (`while True: pass`) and beside one per core, at this process's
priority, started and stopped by the script, as a learner beside the env would be. Random actions
in the action space, drawn beforehand. Each figure is the median of the rounds; a round steps
each case for a fixed time, and the rounds interleave every case.

Targets: beside each load, every n ≥ 16 at least 0.9× serial under the same load, and
beside one busy process at least half its idle rate.
"""


def busy(k):
    """k CPU-bound processes, at this process's priority."""
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(k)]


def timed(step, members, seconds):
    """Env-steps/s of `step()` (one vector step of `members`) over about `seconds`."""
    step()
    n, start = 0, time.perf_counter()
    while True:
        for _ in range(16):
            step()
        n += 16
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return members * n / elapsed


def actions(space, k, seed):
    space.seed(seed)
    return [space.sample() for _ in range(k)]


class Serial:
    def __init__(self, env_id):
        self.env = servoarena.make(env_id)
        self.env.reset(seed=0)
        self.acts = actions(self.env.action_space, 64, 0)
        self.i = 0

    def step(self):
        self.i += 1
        _, _, term, trunc, _ = self.env.step(self.acts[self.i % 64])
        if term or trunc:
            self.env.reset()


class Vector:
    def __init__(self, make, n):
        self.env = make(n)
        self.env.reset(seed=0)
        if self.env.action_space.shape[:1] == (n,):
            self.acts = actions(self.env.action_space, 16, 0)
        else:  # EnvPool's space is one member's
            self.acts = [np.stack(actions(self.env.action_space, n, i)) for i in range(16)]
        self.i = 0

    def step(self):
        self.i += 1
        self.env.step(self.acts[self.i % 16])


def cases(threads):
    """(plant, case, members, stepper) for every case measured."""
    out = []
    for env_id in PLANTS:
        out.append((env_id, "serial", 1, Serial(env_id)))
        for n in SIZES:
            kw = {} if threads is None else {"num_threads": threads}
            out.append((env_id, f"make_vec n={n}", n, Vector(lambda k, e=env_id: servoarena.make_vec(e, k, **kw), n)))
        sync = lambda k, e=env_id: gymnasium.vector.SyncVectorEnv([lambda: servoarena.make(e)] * k)
        out.append((env_id, "SyncVectorEnv n=16", 16, Vector(sync, 16)))
    try:
        import envpool
    except ImportError:
        envpool = None
    if envpool is not None:
        for n in (16, 64, 256):
            make = lambda k: envpool.make_gymnasium(PEER, num_envs=k, num_threads=CORES)
            out.append((f"EnvPool {envpool.__version__} {PEER}", f"n={n}", n, Vector(make, n)))
    return out


def measure(args):
    """{load: {(plant, case): median env-steps/s}}."""
    all_cases = cases(args.num_threads)
    figures = {}
    for load, k in LOADS.items():
        procs = busy(k)
        try:
            time.sleep(0.2)  # let them take their cores
            rounds = {(p, c): [] for p, c, _, _ in all_cases}
            for _ in range(args.rounds):
                for plant, case, members, s in all_cases:
                    rounds[(plant, case)].append(timed(s.step, members, args.seconds))
        finally:
            for p in procs:
                p.kill()
                p.wait()
        figures[load] = {key: statistics.median(v) for key, v in rounds.items()}
        print(json.dumps({"load": load, "figures": {f"{p} {c}": round(v) for (p, c), v in figures[load].items()}}),
              flush=True)
    return figures, [(p, c) for p, c, _, _ in all_cases]


def sections(figures, keys):
    loads = list(LOADS)
    idle = loads[0]
    rows = []
    for plant, case in keys:
        row = [plant, case]
        for load in loads:
            v = figures[load][(plant, case)]
            serial = figures[load].get((plant, "serial"))
            ratio = f" ({v / serial:.2f}× serial)" if serial and case != "serial" and "EnvPool" not in plant else ""
            row.append(f"{v:,.0f}{ratio}")
        kept = figures[loads[1]][(plant, case)] / figures[idle][(plant, case)]
        row.append(f"{kept:.2f}")
        rows.append(row)
    header = ["plant", "case", *[f"{load}" for load in loads], f"{loads[1]} / idle"]
    checks = []
    for plant, case in keys:
        if not case.startswith("make_vec") or int(case.split("=")[1]) < 16:
            continue
        for load in loads[1:]:
            ratio = figures[load][(plant, case)] / figures[load][(plant, "serial")]
            checks.append([plant, case, load, f"{ratio:.2f}× serial", "≥ 0.9×", "yes" if ratio >= 0.9 else "no"])
        kept = figures[loads[1]][(plant, case)] / figures[idle][(plant, case)]
        checks.append([plant, case, f"{loads[1]} / idle", f"{kept:.2f}", "≥ 0.5", "yes" if kept >= 0.5 else "no"])
    return [
        ("env-steps/s (median of the rounds)", bench_report.table(header, rows)),
        ("Targets", bench_report.table(["plant", "case", "under", "figure", "target", "met"], checks)),
    ]


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--seconds", type=float, default=0.25, help="per case per round")
    p.add_argument("--num-threads", type=int, default=None, help="make_vec's num_threads (default: its own)")
    p.add_argument("--write", default="", help="the file to write the figures to (none when empty)")
    p.add_argument("--command", default="", help="the command to name in that file")
    args = p.parse_args()
    load = bench_report.Load()
    figures, keys = measure(args)
    about = ABOUT + f"\nRounds: {args.rounds} of {args.seconds} s per case; gymnasium {gymnasium.__version__}."
    command = args.command or f"scripts/bench_vector.py --rounds {args.rounds} --seconds {args.seconds}"
    bench_report.write(args.write, "The vector env beside a busy learner", about, command, load,
                       sections(figures, keys))


if __name__ == "__main__":
    main()
