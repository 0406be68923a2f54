"""servoarena.cluster on a real multi-node Ray cluster on this machine (``ray.cluster_utils.Cluster``:
a head with no CPUs and worker nodes of one CPU each, every one its own raylet process):
rollouts and sweeps that ran on two nodes and equal the local run bit for bit, a worker node
killed mid-run, a policy that raises, and two RLlib training iterations whose checkpoint acts
as a policy and through a scored evaluation. Run by the test command in the virtualenv with the
``ray`` extra (RLlib's gymnasium pin); the plain virtualenv leaves this file out."""

import json
import os
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import ray
from ray.cluster_utils import Cluster

import servoarena
import servoarena.cluster as sr
import servoarena.rl
from servoarena.cluster import RolloutError, rollouts, sweep

from conftest import BINARY, ROOT, same_episodes

AGENT = os.path.join(ROOT, "agents", "ThreePoints-FreeCamera-v1")
HISTORY_AGENT = os.path.join(ROOT, "agents", "Sphere-FreeCamera-Perturbed-v1")
# The workers cannot import this file: its classes travel by value, as a user's script's do.
ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])


@pytest.fixture(scope="module")
def cluster():
    c = Cluster(initialize_head=True, head_node_args={"num_cpus": 0})
    nodes = [c.add_node(num_cpus=1) for _ in range(2)]
    ray.init(address=c.address, logging_level="warning", log_to_driver=False)
    c.wait_for_nodes()
    yield c, nodes
    ray.shutdown()
    c.shutdown()


def test_the_package_runs_under_rllibs_gymnasium_pin():
    from importlib.metadata import requires, version

    import gymnasium

    pins = [r for r in requires("ray") if r.startswith("gymnasium==") and "rllib" in r]
    assert pins, requires("ray")
    assert gymnasium.__version__ == pins[0].split(";")[0].split("==")[1].strip() == version("gymnasium")


def nodes_of(results):
    return {r["node_id"] for r in results}


def test_rollouts_of_a_builtin_law_ran_on_two_nodes_and_equal_the_local_run(cluster):
    _, nodes = cluster
    episodes = [("ThreePoints-Arm-v1", s) for s in range(12)] + [("Sphere-FreeCamera-v1", s) for s in range(100, 106)]
    local = rollouts("default", episodes, local=True)
    remote = rollouts("default", episodes, episodes_per_task=2)
    assert [(r["env_id"], r["seed"]) for r in remote] == episodes
    assert same_episodes(local, remote)
    assert nodes_of(remote) == {n.node_id for n in nodes}
    assert all(r["success"] for r in local), [r["reason"] for r in local]
    # The comparison can fail: another seed gives another trajectory.
    assert not same_episodes(local[:1], rollouts("default", [("ThreePoints-Arm-v1", 99)], local=True))


def test_rollouts_of_a_callable_and_of_a_reference_agent_equal_the_local_run(cluster):
    episodes = [("ThreePoints-FreeCamera-v1", s) for s in range(8)]
    half = lambda obs: np.full(6, 0.05, dtype=np.float32)  # noqa: E731
    assert same_episodes(rollouts(half, episodes, local=True), rollouts(half, episodes, episodes_per_task=1))
    local = rollouts(AGENT, episodes, local=True)
    remote = rollouts(AGENT, episodes, episodes_per_task=4)
    assert same_episodes(local, remote)
    assert sum(r["success"] for r in remote) >= 7
    # An agent that keeps its last actions reads each step's info: its rollouts are its
    # in-process episodes.
    keeper = servoarena.rl.load(HISTORY_AGENT)
    assert keeper.history
    env = servoarena.make(keeper.env_id)
    for r in rollouts(HISTORY_AGENT, [(keeper.env_id, s) for s in range(2)], episodes_per_task=2):
        obs, info = env.reset(seed=r["seed"])
        while True:
            obs, _, terminated, truncated, info = env.step(keeper(obs, info))
            if terminated or truncated:
                break
        assert (info["step"], info["state_hash"]) == (r["steps"], r["state_hash"])


class SlowZero:
    """The zero action, slow on one node (so that a task there is still running when the node
    is killed): the actions, and so the episodes, are the same on every node."""

    def __init__(self, slow_on=None):
        self.slow_on = slow_on

    def __call__(self, obs):
        if self.slow_on == ray.get_runtime_context().get_node_id():
            time.sleep(0.01)
        return np.zeros(6, dtype=np.float32)


def running(node, task):
    """Whether a worker of ``node`` runs ``task`` (a worker's process title is ``ray::<task>``
    while it does)."""
    raylet = node.all_processes["raylet"][0].process.pid
    for proc in Path("/proc").iterdir():
        try:
            stat = (proc / "stat").read_text()
            parent = int(stat.rsplit(")", 1)[1].split()[1])
            if parent == raylet and (proc / "cmdline").read_bytes().startswith(f"ray::{task}".encode()):
                return True
        except (OSError, ValueError, IndexError):
            continue
    return False


def warm_node(c):
    """A new worker node with a worker already started (a cold one may start after the work is
    done), so that the scheduler hands it tasks at once."""
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    node = c.add_node(num_cpus=1)
    c.wait_for_nodes()
    here = ray.remote(num_cpus=1)(lambda: ray.get_runtime_context().get_node_id())
    on = NodeAffinitySchedulingStrategy(node.node_id, soft=False)
    assert ray.get(here.options(scheduling_strategy=on).remote()) == node.node_id
    return node


def kill_while_running(c, node, task):
    """Kills ``node`` (SIGKILL, no drain) once one of its workers runs ``task``; the thread's
    ``killed`` says whether it did."""

    def run():
        deadline = time.time() + 120
        while not running(node, task):
            if time.time() > deadline:
                return
            time.sleep(0.02)
        c.remove_node(node, allow_graceful=False)
        t.killed = True

    t = threading.Thread(target=run)
    t.killed = False
    t.start()
    return t


def test_a_worker_node_killed_mid_rollouts_leaves_the_results_complete_and_equal(cluster):
    c, _ = cluster
    victim = warm_node(c)
    episodes = [("ThreePoints-FreeCamera-v1", s) for s in range(24)]
    killer = kill_while_running(c, victim, "_remote_chunk")
    remote = rollouts(SlowZero(slow_on=victim.node_id), episodes, episodes_per_task=1)
    killer.join()
    assert killer.killed, "the node was killed while it ran an episode"
    # Its one episode, five seconds long there, never came back from it: another node ran it.
    assert victim.node_id not in nodes_of(remote)
    assert [(r["env_id"], r["seed"]) for r in remote] == episodes
    assert same_episodes(rollouts(SlowZero(), episodes, local=True), remote)


def test_a_policy_that_raises_ends_the_rollouts_with_an_error_naming_the_episode(cluster):
    def never_acts(obs):
        raise ValueError("no action for this observation")

    episodes = [("Sphere-FreeCamera-v1", s) for s in range(3)]
    with pytest.raises(RolloutError, match=r"episode 0 \(Sphere-FreeCamera-v1, seed 0\): ValueError: no action"):
        rollouts(never_acts, episodes)
    with pytest.raises(ValueError, match="no-such-law"):
        rollouts("no-such-law", episodes, local=True)


def runs_in(db):
    """The stored runs (none where the database was never created)."""
    if not Path(db).exists():
        return []
    with sqlite3.connect(db) as conn:
        return conn.execute("SELECT env_id, controller, episodes FROM runs ORDER BY id").fetchall()


def test_a_sweep_of_every_variant_ran_on_two_nodes_and_stores_what_eval_stores(cluster, tmp_path):
    _, nodes = cluster
    env_id = "FourPoints-FreeCamera-v1"
    rows = sweep([env_id], episodes=3, db=tmp_path / "ray.db", binary=BINARY)
    variants = servoarena._native.builtin_variants(env_id)
    assert [r["controller"] for r in rows] == variants and len(variants) > 10
    assert {r["node_id"] for r in rows} == {n.node_id for n in nodes}
    stored = subprocess.run(
        [BINARY, "eval", "--env", env_id, "--all-baselines", "--episodes", "3", "--json", "--db", tmp_path / "cli.db"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    cli = [json.loads(line) for line in stored.splitlines()]
    strip = lambda r: {k: r[k] for k in ["env_id", "controller", "suite", "aggregate", "episodes"]}  # noqa: E731
    assert [strip(r) for r in rows] == [strip(r) for r in cli]
    assert runs_in(tmp_path / "ray.db") == runs_in(tmp_path / "cli.db")


def test_an_envelope_sweep_ran_on_two_nodes_and_stores_what_servoarena_envelope_stores(cluster, tmp_path):
    _, nodes = cluster
    env_id, laws = "ThreePoints-FreeCamera-v2", ["s_pp/mean/lambda=32", "pbvs"]
    rows = sr.envelope_sweep(env_id, axes=["latency", "hand_eye"], controllers=laws, episodes=3, db=tmp_path / "ray.db",
                             binary=BINARY)
    assert len(rows) == 2 * (1 + 4 + 5) and {r["node_id"] for r in rows} == {n.node_id for n in nodes}
    for law in laws:
        subprocess.run([BINARY, "envelope", "--family", env_id, "--controller", law, "--axis", "latency", "--axis",
                        "hand_eye", "--episodes", "3", "--db", tmp_path / "cli.db"], check=True, capture_output=True)

    def stored(db):
        with sqlite3.connect(db) as conn:
            return sorted(conn.execute("SELECT controller, envelope, spec_hash, aggregate FROM runs").fetchall())

    assert stored(tmp_path / "ray.db") == stored(tmp_path / "cli.db")
    assert {r["envelope"] for r in rows} >= {"base", "latency=4", "hand_eye=10"}


def test_a_sweep_with_a_node_killed_stores_every_run_once_and_equal(cluster, tmp_path):
    c, _ = cluster
    victim = warm_node(c)
    ids = ["ThreePoints-Arm-v1", "Sphere-Arm-v1", "CCTarget-Arm-v1"]
    controllers = ["default", "zero"]
    killer = kill_while_running(c, victim, "_remote_run")
    rows = sweep(ids, controllers=controllers, episodes=20, db=tmp_path / "ray.db", binary=BINARY)
    killer.join()
    assert killer.killed, "the node was killed while it ran a run"
    local = sweep(ids, controllers=controllers, episodes=20, db=tmp_path / "local.db", binary=BINARY, local=True)
    stored = runs_in(tmp_path / "ray.db")
    assert len(stored) == len(ids) * len(controllers) and stored == runs_in(tmp_path / "local.db")
    assert [r["episodes"] for r in rows] == [r["episodes"] for r in local]


def test_a_sweep_that_fails_on_a_worker_stores_nothing(cluster, tmp_path):
    db = tmp_path / "ray.db"
    with pytest.raises(ray.exceptions.RayTaskError, match="no-such-law"):
        sweep(["ThreePoints-FreeCamera-v1"], controllers=["s_sp", "no-such-law"], episodes=2, db=db, binary=BINARY)
    assert runs_in(db) == []


def test_eval_results_refuses_a_tampered_run_and_stores_none_of_the_file(tmp_path):
    runs = sr.sweeps.compute([("ThreePoints-FreeCamera-v1", "s_sp"), ("ThreePoints-FreeCamera-v1", "s_pp")], 2, local=True)
    runs[1]["episodes"][0]["steps"] += 1
    with pytest.raises(RuntimeError, match="re-run here it scores differently"):
        sr.sweeps.store(runs, tmp_path / "t.db", binary=BINARY)
    assert runs_in(tmp_path / "t.db") == []


def test_rllib_trains_two_iterations_on_the_cluster_and_its_checkpoint_acts(cluster, tmp_path, server_url, server_db):
    out = tmp_path / "ppo"
    history = sr.rllib.train(
        "ThreePoints-FreeCamera-v1",
        iterations=2,
        out=out,
        log=lambda row: None,
        env_runners=2,
        envs_per_runner=2,
        train_batch=256,
        minibatch=64,
        epochs=1,
    )
    assert [h["iteration"] for h in history] == [1, 2]
    assert history[1]["env_steps"] >= 2 * 256 > history[0]["env_steps"] >= 256
    policy = sr.load(out)
    env = servoarena.make("ThreePoints-FreeCamera-v1")
    obs, _ = env.reset(seed=0)
    a = policy(obs)
    assert a.shape == (6,) and a.dtype == np.float32 and np.all(np.abs(a) <= 1)
    assert same_episodes(rollouts(policy, [("ThreePoints-FreeCamera-v1", 3)], local=True), rollouts(policy, [("ThreePoints-FreeCamera-v1", 3)]))
    token = json.loads(
        subprocess.run([BINARY, "token", "create", "--name", "rllib", "--db", server_db], check=True, capture_output=True, text=True).stdout
    )["token"]
    run = servoarena.evaluate(
        policy,
        "ThreePoints-FreeCamera-v1",
        url=server_url,
        token=token,
        controller_name="rllib-ppo-2-iterations",
        episodes=2,
        normalize_actions=True,
    )
    assert run["run"]["controller"] == "rllib-ppo-2-iterations" and run["run"]["episodes"] == 2


def test_the_training_command_line_trains_on_the_cluster_and_saves_a_checkpoint(cluster, tmp_path):
    c, _ = cluster
    out = tmp_path / "cli-ppo"
    done = subprocess.run(
        [sys.executable, "-m", "servoarena.cluster.train", "--env", "Sphere-FreeCamera-v1", "--env-runners", "2",
         "--envs-per-runner", "2", "--iterations", "1", "--train-batch", "128", "--minibatch", "64", "--epochs", "1",
         "--address", c.address, "--out", str(out)],
        capture_output=True, text=True, timeout=300,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    rows = [json.loads(line) for line in done.stdout.splitlines() if line.startswith("{")]
    assert [r["iteration"] for r in rows] == [1] and rows[0]["env_steps"] >= 128
    env = servoarena.make("Sphere-FreeCamera-v1")
    obs, _ = env.reset(seed=1)
    assert env.action_space.contains(sr.load(out)(obs))
