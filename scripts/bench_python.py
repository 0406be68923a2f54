#!/usr/bin/env python3
"""servoarena through Python against gymnasium's MuJoCo Reacher-v5, in one process.

Every env steps through pre-generated actions, resetting where an episode ends. The figures
are taken in rounds that interleave every env and the peer, and each is the best of its rounds
(as timeit does). The rounds are short and many: on a shared machine slow spells come and go
within seconds, and a round of a few tens of milliseconds falls between them more often than a
long one. Prints one JSON line per figure: the peer, each servoarena plant in-process, the
Python-boundary cost per step (the same actions stepped inside Rust, subtracted), and a 4-env
in-process vector env against the single env, with the same figures inside Rust (what the
members' parallel step gives before Python's share), and what two single envs stepped at once on
two threads give (the machine's own ceiling for the vector figures in that run). Then one line
per target, with whether this run meets it.

``--runs K`` makes K such runs, each in a fresh process, and ends with each target's figure over
them (min, median, max, and in how many runs it was met): on a shared machine a single run can
fall in a slow spell, and the spread tells how often that happens. Each run also says what else
the machine did meanwhile (``machine``: steal and other processes' CPU, from /proc/stat), which
no servoarena figure can make up for: the vector env steps its members in lock-step, and any
thread of it kept off its core holds up the whole step.

The peer and ours are both made by ``gymnasium.make``, so both pay gymnasium's default wrappers
(Reacher-v5: TimeLimit, OrderEnforcing, PassiveEnvChecker; ours: the last two). The boundary is
measured on ``servoarena.make``'s env, without wrappers: it is the binding's own cost.

``--write FILE`` writes the figures, with the machine, the commit and the load during the run,
to FILE (scripts/bench-python.sh writes docs/benchmarks/bench-python.md).
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import threading
import time

import gymnasium
import numpy as np

import servoarena
from servoarena._native import time_steps, time_vector_steps

import bench_report

PLANTS = ["ThreePoints-FreeCamera-v1", "ThreePoints-Arm-v1", "ThreePoints-ArmDynamic-v1"]
VECTOR = ["ThreePoints-ArmDynamic-v1", "ThreePoints-Arm-v1"]
# Members of the vector env: four, two per core of a 2-core machine.
MEMBERS = 4


def loop(env, actions, seed):
    """Seconds for env.step over `actions`, resetting at episode end."""
    env.reset(seed=seed)
    step, reset = env.step, env.reset
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = step(a)
        if terminated or truncated:
            reset()
    return time.perf_counter() - start


def peer(steps, seed):
    env = gymnasium.make("Reacher-v5")
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    loop(env, actions[:500], seed)
    rate = steps / loop(env, actions, seed)
    env.close()
    return rate


def twists(shape, seed):
    """Pre-generated normalised actions: small twists keep most episodes running, as a learning
    agent's early actions would."""
    rng = np.random.default_rng(seed)
    return (0.2 * rng.uniform(-1, 1, size=shape)).astype(np.float32)


def physical_actions(env, actions):
    """`actions` in physical units, as the native env takes them."""
    return np.array([env.physical_action(a) for a in actions])


def warm_in_rust(env, physical, seed):
    """Steps the first 500 physical actions inside Rust, then resets to `seed`."""
    env.reset(seed=seed)
    time_steps(env.native, physical[:500])
    env.reset(seed=seed)


def ours(env_id, steps, seed):
    """(steps/s through gymnasium.make, steps/s through servoarena.make, steps/s of the same
    actions inside Rust)."""
    wrapped = gymnasium.make(f"servoarena/{env_id}")
    env = servoarena.make(env_id)
    actions = twists((steps, env.action_space.shape[0]), seed)
    loop(wrapped, actions[:500], seed)
    gym = steps / loop(wrapped, actions, seed)
    wrapped.close()
    loop(env, actions[:500], seed)
    python = steps / loop(env, actions, seed)
    physical = physical_actions(env, actions)
    warm_in_rust(env, physical, seed)
    rust = steps / time_steps(env.native, physical)
    env.close()
    return gym, python, rust


def vector(env_id, n, steps, seed):
    """(env steps/s of an n-env in-process vector env through Python, env steps/s of the same
    actions stepped inside Rust), next_step autoreset."""
    env = gymnasium.make_vec(f"servoarena/{env_id}", n)
    actions = twists((steps // n, n, env.single_action_space.shape[0]), seed)
    env.reset(seed=seed)
    for a in actions[:50]:
        env.step(a)
    start = time.perf_counter()
    for a in actions:
        env.step(a)
    python = len(actions) * n / (time.perf_counter() - start)
    native = env.unwrapped._backend.native
    physical = actions.astype(np.float64) * env.unwrapped._bounds
    env.reset(seed=seed)
    time_vector_steps(native, physical[:50])
    rust = len(actions) * n / time_vector_steps(native, physical)
    env.close()
    return python, rust


def pair(env_id, steps, seed):
    """Env steps/s of two single envs stepped inside Rust at the same time, one per thread
    (``time_steps`` releases the GIL): the most two threads of this machine give this work
    just now, with nothing shared between them. The vector env's figures are read against it."""
    envs = [servoarena.make(env_id) for _ in range(2)]
    physical = physical_actions(envs[0], twists((steps, envs[0].action_space.shape[0]), seed))
    for env in envs:
        warm_in_rust(env, physical, seed)
    go = threading.Barrier(3)
    failed = []

    def work(env):
        go.wait()
        try:
            time_steps(env.native, physical)
        except Exception as e:  # raised below, on the main thread: no figure from a failed run
            failed.append(e)

    threads = [threading.Thread(target=work, args=(env,)) for env in envs]
    for t in threads:
        t.start()
    go.wait()
    start = time.perf_counter()
    for t in threads:
        t.join()
    rate = 2 * steps / (time.perf_counter() - start)
    if failed:
        raise failed[0]
    for env in envs:
        env.close()
    return rate


def cpu_ticks():
    """(steal, busy, total, own): clock ticks since boot of all CPUs (from /proc/stat; None
    where there is none) and of this process."""
    own = sum(os.times()[:2]) * os.sysconf("SC_CLK_TCK")
    try:
        with open("/proc/stat") as f:
            t = [int(x) for x in f.readline().split()[1:]]
    except OSError:
        return None
    idle = t[3] + t[4]  # idle, iowait
    steal = t[7] if len(t) > 7 else 0
    return steal, sum(t[:8]) - idle - steal, sum(t[:8]), own


def machine(before, after):
    """What else the machine did during a run, in % of all its CPUs' time: steal (time the
    hypervisor gave the VM's cores to others) and other processes' work. Either keeps the vector
    env and the two-thread ceiling off two full cores."""
    if before is None or after is None:
        return {"cores": os.cpu_count()}
    d = [b - a for a, b in zip(before, after)]
    total = max(d[2], 1)
    return {
        "cores": os.cpu_count(),
        "steal_pct": round(100 * d[0] / total, 1),
        "other_processes_pct": round(max(100 * (d[1] - d[3]) / total, 0.0), 1),
    }


# The targets the figures are held to: (the line's env, whether it is the vector line, figure,
# comparison, bound).
TARGETS = [
    ("ThreePoints-FreeCamera-v1", False, "x_reacher", ">=", 10.0),
    ("ThreePoints-ArmDynamic-v1", False, "x_reacher", ">=", 2.0),
    *((env_id, False, "boundary_us_per_step", "<=", 2.0) for env_id in PLANTS),
    *((env_id, True, "x_single", ">=", 1.6) for env_id in VECTOR),
]


def met(value, comparison, bound):
    return value >= bound if comparison == ">=" else value <= bound


def verdicts(lines):
    """One entry per target: the figure of these lines, and whether it meets its target."""
    out = []
    for env_id, is_vector, key, comparison, bound in TARGETS:
        line = next(x for x in lines if x.get("env") == env_id and ("members" in x) == is_vector)
        name = f"{env_id}{' vector' if is_vector else ''} {key}"
        value = line[key]
        out.append({
            "figure": name,
            "value": value,
            "target": f"{comparison} {bound}",
            "met": met(value, comparison, bound),
        })
    return out


def one_run(args):
    """The figures of one run: best of `args.rounds` interleaved rounds each, and what else the
    machine did meanwhile."""
    best = {}
    start = cpu_ticks()

    def keep(key, value):
        best[key] = max(best.get(key, 0.0), value)

    for _ in range(args.rounds):
        keep("peer", peer(args.steps, args.seed))
        for env_id in PLANTS:
            steps = args.steps * (10 if "FreeCamera" in env_id else 2)
            gym, python, rust = ours(env_id, steps, args.seed)
            keep((env_id, "gymnasium"), gym)
            keep((env_id, "python"), python)
            keep((env_id, "rust"), rust)
        for env_id in VECTOR:
            python, rust = vector(env_id, MEMBERS, MEMBERS * args.steps, args.seed)
            keep((env_id, "vector"), python)
            keep((env_id, "vector_rust"), rust)
            keep((env_id, "pair"), pair(env_id, 2 * args.steps, args.seed))
    reacher = best["peer"]
    lines = [{"machine": machine(start, cpu_ticks())}, {"peer": "Reacher-v5", "steps_per_s": round(reacher)}]
    for env_id in PLANTS:
        gym, python, rust = best[(env_id, "gymnasium")], best[(env_id, "python")], best[(env_id, "rust")]
        lines.append({
            "env": env_id,
            "gymnasium_make_steps_per_s": round(gym),
            "x_reacher": round(gym / reacher, 2),
            "python_steps_per_s": round(python),
            "rust_steps_per_s": round(rust),
            "boundary_us_per_step": round(1e6 / python - 1e6 / rust, 2),
        })
    for env_id in VECTOR:
        four, single, rust = best[(env_id, "vector")], best[(env_id, "python")], best[(env_id, "vector_rust")]
        lines.append({
            "env": env_id,
            "members": MEMBERS,
            "vector_env_steps_per_s": round(four),
            "x_single": round(four / single, 2),
            "rust_vector_env_steps_per_s": round(rust),
            "rust_x_single": round(rust / best[(env_id, "rust")], 2),
            "two_threads_x_single": round(best[(env_id, "pair")] / best[(env_id, "rust")], 2),
            "boundary_us_per_vector_step": round(MEMBERS * (1e6 / four - 1e6 / rust), 2),
        })
    return lines


def many_runs(args):
    """`args.runs` runs, each in a fresh process, one after another, then each target's figure
    over them: on a shared machine one run can fall in a slow spell; the spread says how often."""
    command = [sys.executable, __file__, "--steps", str(args.steps), "--rounds", str(args.rounds),
               "--seed", str(args.seed)]
    runs, machines = [], []
    for i in range(args.runs):
        out = subprocess.run(command, check=True, capture_output=True, text=True).stdout
        lines = [json.loads(x) for x in out.splitlines()]
        for x in lines:
            print(json.dumps({"run": i, **x}), flush=True)
        runs.append([x["target"] for x in lines if "target" in x])
        machines.append(next(x["machine"] for x in lines if "machine" in x))
    summary = []
    for key in ("steal_pct", "other_processes_pct"):
        values = [m[key] for m in machines if key in m]
        if values:
            summary.append({"machine": key, "runs": len(values), "min": min(values), "max": max(values)})
    for k, first in enumerate(runs[0]):
        values = sorted(r[k]["value"] for r in runs)
        summary.append({
            "figure": first["figure"],
            "runs": len(values),
            "min": values[0],
            "median": round(statistics.median(values), 2),
            "max": values[-1],
            "target": first["target"],
            "met_in_runs": sum(r[k]["met"] for r in runs),
        })
    for x in summary:
        print(json.dumps(x))
    return summary


ABOUT = """
`scripts/bench_python.py`: servoarena's Python package against gymnasium's MuJoCo Reacher-v5 in one
process, every env stepping through pre-generated actions and resetting where an episode ends. Each
figure is the best of its rounds, the rounds interleaving every env and the peer. Reacher-v5 and
ours are both made by `gymnasium.make`, so both step through gymnasium's default wrappers. The
boundary is the time per step of `servoarena.make`'s env (no wrappers) minus that of the same
actions stepped inside Rust (`time_steps`, in the wheel built with the `bench` feature). The vector
env is `gymnasium.make_vec(..., 4)` (in-process, next_step autoreset) read against the single env
without wrappers; its actions are also stepped inside Rust (`time_vector_steps`), and two single
envs stepped at once inside Rust, one per thread, give the machine's own ceiling for the vector
figures in the same run. Written by `scripts/bench-python.sh` on each run.
"""


def one_run_sections(lines, checks):
    fmt, table = bench_report.fmt, bench_report.table
    reacher = next(x for x in lines if "peer" in x)
    single = [[x["env"], fmt(x["gymnasium_make_steps_per_s"]), f'{x["x_reacher"]:.2f}x',
               fmt(x["python_steps_per_s"]), fmt(x["rust_steps_per_s"]), f'{x["boundary_us_per_step"]:.2f}']
              for x in lines if "env" in x and "members" not in x]
    vector = [[x["env"], x["members"], fmt(x["vector_env_steps_per_s"]), f'{x["x_single"]:.2f}x',
               fmt(x["rust_vector_env_steps_per_s"]), f'{x["rust_x_single"]:.2f}x',
               f'{x["two_threads_x_single"]:.2f}x', f'{x["boundary_us_per_vector_step"]:.2f}']
              for x in lines if "members" in x]
    targets = [[c["figure"], c["value"], c["target"], "yes" if c["met"] else "no"] for c in checks]
    return [
        ("Single envs", f'Reacher-v5 (gymnasium.make): {fmt(reacher["steps_per_s"])} steps/s.\n\n' + table(
            ["env", "gymnasium.make steps/s", "× Reacher-v5", "servoarena.make steps/s",
             "inside Rust steps/s", "boundary (µs/step)"], single)),
        ("Vector env", table(
            ["env", "members", "env steps/s", "× single env", "inside Rust, env steps/s",
             "inside Rust × single", "two threads × single (ceiling)", "boundary (µs/vector step)"],
            vector)),
        ("Targets", table(["figure", "value", "target", "met"], targets)),
    ]


def runs_sections(summary):
    table = bench_report.table
    machine = [[x["machine"], x["min"], x["max"]] for x in summary if "machine" in x]
    figures = [[x["figure"], x["min"], x["median"], x["max"], x["target"], f'{x["met_in_runs"]} of {x["runs"]}']
               for x in summary if "figure" in x]
    return [
        ("Targets over the runs", table(["figure", "min", "median", "max", "target", "met in"], figures)),
        ("Load, run by run", table(["% of all CPUs' time", "min", "max"], machine)),
    ]


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=2000, help="steps of the peer per round")
    p.add_argument("--rounds", type=int, default=35)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--runs", type=int, default=1,
                   help="runs in fresh processes, then each target's figure over them")
    p.add_argument("--write", default="", help="the file to write the figures to (none when empty)")
    p.add_argument("--command", default="", help="the command to name in that file")
    args = p.parse_args()
    load = bench_report.Load()
    if args.runs > 1:
        sections = runs_sections(many_runs(args))
    else:
        print(json.dumps({"gymnasium": gymnasium.__version__, "rounds": args.rounds}))
        lines = one_run(args)
        for x in lines:
            print(json.dumps(x))
        checks = verdicts(lines)
        for x in checks:
            print(json.dumps({"target": x}))
        sections = one_run_sections(lines, checks)
    try:
        from importlib.metadata import version
        mujoco = f", MuJoCo {version('mujoco')}"
    except Exception:  # the version is only named in the file
        mujoco = ""
    about = ABOUT + (f"\nRounds: {args.rounds} of {args.steps} Reacher steps (ten times as many "
                     "FreeCamera steps, twice as many arm steps)"
                     + (f", in each of {args.runs} runs in fresh processes" if args.runs > 1 else "")
                     + f"; gymnasium {gymnasium.__version__}{mujoco}.")
    command = args.command or f"scripts/bench_python.py --steps {args.steps} --rounds {args.rounds} --runs {args.runs}"
    bench_report.write(args.write, "The Python package beside MuJoCo Reacher-v5", about, command, load, sections)


if __name__ == "__main__":
    main()
