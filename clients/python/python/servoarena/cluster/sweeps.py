"""The built-in variants × env ids × public suites fanned out over a Ray cluster, one task per
run, and stored on the leaderboard by the driver; or a base id's robustness envelopes, one task
per variant and point.

The workers score their episodes in Rust (``_native.evaluate_builtin``: the runner and
``Recorder`` of ``servoarena eval``); the driver hands every run to ``servoarena eval
--results``, which re-runs one episode of each on its own build, computes the aggregates and
stores all the runs in one transaction. A sweep lands whole or not at all.
"""

import json
import os
import shutil
import subprocess

from .._native import builtin_variants, envelope_points, evaluate_builtin
from .rollouts import remote


def plan(env_ids, controllers=None):
    """(env id, variant) pairs: ``controllers`` on every id, or every built-in variant of each."""
    return [(e, c) for e in env_ids for c in (controllers if controllers is not None else builtin_variants(e))]


def envelope_plan(env_id, axes=(), controllers=None):
    """(base id, variant, point) triples: every point of the envelope's ``axes`` (all six when
    empty) for ``controllers``, or every built-in variant of the id."""
    points = [p for p, _ in envelope_points(env_id, list(axes))]
    return [(env_id, c, p) for c in (controllers if controllers is not None else builtin_variants(env_id)) for p in points]


def compute(pairs, episodes=100, *, local=False, task_options=None):
    """Each pair's run over the first ``episodes`` public episodes (a triple's: at its envelope
    point): a list of the JSON documents ``servoarena eval --results`` reads, in the order of
    ``pairs`` (``task_options`` as for ``rollouts``)."""
    if local:
        return [json.loads(evaluate_builtin(*job[:2], episodes, *job[2:])) for job in pairs]
    import ray

    task = remote(_remote_run, task_options)
    return ray.get([task.remote(job[0], job[1], episodes, *job[2:]) for job in pairs])


def _remote_run(env_id, controller, episodes, envelope=None):
    import ray

    run = json.loads(evaluate_builtin(env_id, controller, episodes, envelope))
    run["node_id"] = ray.get_runtime_context().get_node_id()
    return run


def store(runs, db, *, binary=None):
    """Stores ``runs`` in the leaderboard database ``db`` with ``servoarena eval --results``
    (``binary``, else ``$SERVOARENA_BIN``, else ``servoarena`` on the PATH): one dict per stored
    run (``run_id``, ``aggregate``, ``episodes``), as ``servoarena eval --json`` prints them."""
    binary = binary or os.environ.get("SERVOARENA_BIN") or shutil.which("servoarena")
    if not binary:
        raise FileNotFoundError("no servoarena binary: pass binary=, set SERVOARENA_BIN or put it on the PATH")
    docs = [{k: v for k, v in r.items() if k != "node_id"} for r in runs]
    done = subprocess.run(
        [binary, "eval", "--results", "-", "--db", str(db), "--json"],
        input=json.dumps(docs),
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        raise RuntimeError(f"servoarena eval --results stored nothing: {done.stderr.strip()}")
    return [json.loads(line) for line in done.stdout.splitlines() if line.strip()]


def sweep(env_ids, *, controllers=None, episodes=100, db, binary=None, local=False, task_options=None):
    """Every (id, variant) of ``plan(env_ids, controllers)`` run on the cluster (``local=True``:
    in this process) and stored in ``db`` only once every run is in: the stored rows, in plan
    order, each with ``node_id`` (where it ran; None locally)."""
    pairs = plan(env_ids, controllers)
    runs = compute(pairs, episodes, local=local, task_options=task_options)
    rows = store(runs, db, binary=binary)
    return [dict(row, node_id=run.get("node_id")) for row, run in zip(rows, runs)]


def envelope_sweep(env_id, *, axes=(), controllers=None, episodes=100, db, binary=None, local=False,
                   task_options=None):
    """The robustness envelopes of ``envelope_plan(env_id, axes, controllers)`` run on the cluster
    (``local=True``: in this process), one task per variant and point, and stored in ``db`` once
    every run is in, as ``servoarena envelope`` stores them: the stored rows, in plan order, each
    with its ``envelope`` point and ``node_id``."""
    jobs = envelope_plan(env_id, axes, controllers)
    runs = compute(jobs, episodes, local=local, task_options=task_options)
    rows = store(runs, db, binary=binary)
    return [dict(row, envelope=run["envelope"], node_id=run.get("node_id")) for row, run in zip(rows, runs)]


__all__ = ["compute", "envelope_plan", "envelope_sweep", "plan", "store", "sweep"]
