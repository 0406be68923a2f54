#!/usr/bin/env python3
"""servoarena on Ray, measured on a multi-node cluster on this machine (``ray.cluster_utils``: a
head with no CPUs and worker nodes of one CPU each, every one its own raylet and workers):

- rollouts of the built-in default law over the same episodes on one worker node (the tasks held
  there by a resource only it has) and on two (env steps per second, and the ratio), each figure
  the median of ``--rounds`` rounds, the paths interleaved round by round after a warm-up round;
- the Ray path's overhead per episode over the local path (``rollouts(..., local=True)`` in this
  process, in the same rounds) on one node, with eight episodes and with one per task, and the
  machine's own ceiling for two (two plain processes, each half the episodes, no Ray);
- RLlib's sampling rate (env steps per second of one local env runner of PPO's default module,
  eight envs) on servoarena, whose runner steps the native vector env, beside the same RLlib on
  gymnasium's MuJoCo Reacher-v5, vectorised by gymnasium, interleaved round by round.

``--write FILE`` writes the figures with the machine, the commit and the load during the run
(scripts/bench-ray.sh writes docs/benchmarks/bench-ray.md).
"""

import argparse
import json
import statistics
import time
from concurrent.futures import ProcessPoolExecutor

import ray
from ray.cluster_utils import Cluster

import bench_report
from servoarena.cluster import rollouts
from servoarena.cluster.rllib import ppo_config, register_envs

ENV = "ThreePoints-ArmDynamic-v1"


def same_episodes(a, b):
    """Whether two rollouts' results agree on everything but where they ran."""
    return [{k: v for k, v in r.items() if k != "node_id"} for r in a] == [
        {k: v for k, v in r.items() if k != "node_id"} for r in b
    ]


def timed(f):
    t0 = time.perf_counter()
    out = f()
    return out, time.perf_counter() - t0


def rollout_rounds(episodes, rounds):
    """Seconds of each round of each path, the paths interleaved round by round (so the machine's
    drift hits all alike), after a warm-up round: local, one node with 8 and 1 episodes per task
    (the tasks held to the node by its resource), and two nodes."""
    one = {"resources": {"only_one": 0.001}}
    pool = ProcessPoolExecutor(2)
    halves = [episodes[: len(episodes) // 2], episodes[len(episodes) // 2 :]]
    paths = {
        "local": lambda: rollouts("default", episodes, local=True),
        "two local processes": lambda: [r for h in pool.map(_local, halves) for r in h],
        "one node, 8 per task": lambda: rollouts("default", episodes, episodes_per_task=8, task_options=one),
        "one node, 1 per task": lambda: rollouts("default", episodes, episodes_per_task=1, task_options=one),
        "two nodes, 8 per task": lambda: rollouts("default", episodes, episodes_per_task=8),
    }
    secs = {k: [] for k in paths}
    for r in range(rounds + 1):
        for k, f in paths.items():
            out, s = timed(f)
            if r:
                secs[k].append(s)
    pool.shutdown()
    return secs, out


def _local(episodes):
    return rollouts("default", episodes, local=True)


def sampling_rates(rounds, steps):
    """RLlib's sampling rate on servoarena and on Reacher-v5, round by round."""
    from ray.rllib.algorithms.ppo import PPOConfig

    register_envs()
    ours = ppo_config(ENV.replace("ArmDynamic", "FreeCamera"), env_runners=0, envs_per_runner=8).build_algo()
    peer = (
        PPOConfig()
        .environment("Reacher-v5")
        .env_runners(num_env_runners=0, num_envs_per_env_runner=8)
        .learners(num_learners=0)
        .build_algo()
    )
    runners = {"servoarena ThreePoints-FreeCamera-v1": ours.env_runner, "gymnasium Reacher-v5 (MuJoCo)": peer.env_runner}
    rates = {k: [] for k in runners}
    for r in runners.values():
        r.sample(num_timesteps=steps, random_actions=False)
    for _ in range(rounds):
        for name, r in runners.items():
            _, s = timed(lambda: r.sample(num_timesteps=steps, random_actions=False))
            rates[name].append(steps / s)
    ours.stop()
    peer.stop()
    return rates


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=128)
    p.add_argument("--rounds", type=int, default=7)
    p.add_argument("--sample-steps", type=int, default=4000)
    p.add_argument("--write", default="")
    p.add_argument("--command", default="scripts/bench-ray.sh")
    a = p.parse_args()
    load = bench_report.Load()
    episodes = [(ENV, s) for s in range(a.episodes)]

    local_out = rollouts("default", episodes, local=True)
    steps = sum(r["steps"] for r in local_out)
    c = Cluster(initialize_head=True, head_node_args={"num_cpus": 0})
    c.add_node(num_cpus=1, resources={"only_one": 1})
    c.add_node(num_cpus=1)
    ray.init(address=c.address, logging_level="error", log_to_driver=False)
    c.wait_for_nodes()
    secs, check = rollout_rounds(episodes, a.rounds)
    assert same_episodes(local_out, check), "the cluster's episodes differ from the local ones"
    nodes = len({r["node_id"] for r in check})
    ray.shutdown()
    c.shutdown()

    ray.init(num_cpus=1, logging_level="error", log_to_driver=False)
    sampling = sampling_rates(a.rounds, a.sample_steps)
    ray.shutdown()

    med = statistics.median
    rate = {k: [steps / x for x in v] for k, v in secs.items()}
    ratio = med(rate["two nodes, 8 per task"]) / med(rate["one node, 8 per task"])
    ceiling = med(rate["two local processes"]) / med(rate["local"])
    overhead = {k: 1e3 * (med(v) - med(secs["local"])) / a.episodes for k, v in secs.items() if k.startswith("one node")}
    print(json.dumps({
        "steps_per_s": {k: med(v) for k, v in rate.items()},
        "two_over_one": ratio,
        "machine_two_processes_over_one": ceiling,
        "target_two_over_one": 1.7,
        "met": ratio >= 1.7,
        "overhead_ms_per_episode": overhead,
        "rllib_sampling": {k: med(v) for k, v in sampling.items()},
    }))
    spread = lambda xs: f"{min(xs):,.0f} to {max(xs):,.0f}"  # noqa: E731
    label = {
        "local": "local (this process, one core)",
        "two local processes": "two local processes, no Ray (half the episodes each)",
        "one node, 8 per task": "Ray, 1 worker node of 1 CPU, 8 episodes per task",
        "one node, 1 per task": "Ray, 1 worker node of 1 CPU, 1 episode per task",
        "two nodes, 8 per task": f"Ray, 2 worker nodes of 1 CPU, 8 episodes per task (ran on {nodes})",
    }
    scaling = bench_report.table(
        ["path", "env steps / s (median)", "spread over the rounds"],
        [[label[k], f"{med(v):,.0f}", spread(v)] for k, v in rate.items()],
    )
    scaling += (
        f"\n\nTwo nodes over one: **{ratio:.2f}x** (target 1.7x: {'met' if ratio >= 1.7 else 'not met'}). "
        f"{a.episodes} episodes of {ENV} with its default law, {steps:,} steps, {a.rounds} rounds; "
        f"the episodes equal the local run's. The machine's own ceiling in the same rounds, two plain processes "
        f"over one, no Ray: {ceiling:.2f}x."
    )
    overheads = bench_report.table(
        ["episodes per task", "Ray's overhead per episode over local (ms, medians)"],
        [[k.split(", ")[1].split()[0], f"{v:.2f}"] for k, v in overhead.items()],
    )
    names = list(sampling)
    rllib = bench_report.table(
        ["env", "RLlib env steps / s (median)", "spread"],
        [[k, f"{med(v):,.0f}", spread(v)] for k, v in sampling.items()],
    )
    rllib += (
        f"\n\nservoarena over Reacher-v5: **{med(sampling[names[0]]) / med(sampling[names[1]]):.2f}x**, one local env "
        f"runner of 8 envs, PPO's default module, {a.sample_steps:,} steps a round (the module's inference is in both)."
    )
    bench_report.write(
        a.write,
        "servoarena on Ray",
        __doc__.split("``--write")[0],
        a.command,
        load,
        [("Rollouts: one node and two", scaling), ("Overhead per episode", overheads), ("RLlib sampling", rllib)],
    )


if __name__ == "__main__":
    main()
