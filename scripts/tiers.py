#!/usr/bin/env python3
"""Writes docs/benchmarks/tiers.md: every built-in variant on the public suite of every tier id
(`servoarena eval --all-baselines --json`), with its success rate and Wilson interval, IQM steps
and how the episodes ended. Run from the repository root after `cargo build --release`; the runs
go to a scratch database, not the leaderboard's."""
import argparse
import collections
import json
import pathlib
import subprocess
import sys
import tempfile

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import bench_report  # noqa: E402

BIN = "./target/release/servoarena"

TITLE = "The built-in laws on the tiers"
ABOUT = """
Every built-in variant (`servoarena eval --all-baselines`) on the public suite of every tier id of
one version (v1: success at the first touch of ‖e‖² < 1e-4; v2: the true pose settled) (docs/envs.md
says how each tier draws, rejects and certifies its starts). `pbvs` is ground-truth PBVS, the
reference that certifies every start: its row is the oracle, not a competitor. `pbvs_pnp` is PBVS as
a camera runs it, on poses estimated from the images with the believed camera (its depth estimates,
true or desired, start each estimate): it competes. Written by `scripts/tiers.py`; success with its
95% Wilson interval, IQM steps over the successful episodes with its bootstrap interval, the count
of each way the episodes ended and, on the arm, of the episodes in which a joint was stopped at its
limit.
"""

GOAL = """
Each tier is meant to rank: its best built-in variant (tuned gains included, the oracle aside)
succeeds on at most 90% of the public episodes, and on 30% or more. Per tier, that variant:

"""


def tier_ids(version):
    out = subprocess.run([BIN, "envs"], check=True, capture_output=True, text=True).stdout
    ids = [line.split()[0] for line in out.splitlines() if line.strip()]
    return [i for i in ids if len(i.split("-")) == 4 and i.endswith(f"-v{version}")]


def main():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--version", type=int, default=1, help="the tiers of this version (v1: the first-touch success, "
                   "v2: the settled success)")
    p.add_argument("--out", help="docs/benchmarks/tiers.md for v1, tiers-v<N>.md after it")
    args = p.parse_args()
    args.out = args.out or ("docs/benchmarks/tiers.md" if args.version == 1 else
                            f"docs/benchmarks/tiers-v{args.version}.md")
    load = bench_report.Load()
    rows = []
    best = {}  # env id -> (successes, controller) of the best variant, the oracle aside
    with tempfile.TemporaryDirectory() as scratch:
        db = str(pathlib.Path(scratch) / "tiers.db")
        for env_id in tier_ids(args.version):
            out = subprocess.run(
                [BIN, "eval", "--env", env_id, "--all-baselines", "--episodes", str(args.episodes),
                 "--json", "--db", db],
                check=True, capture_output=True, text=True).stdout
            for line in out.splitlines():
                run = json.loads(line)
                a = run["aggregate"]
                ci, steps = a["success_rate_ci"], a["iqm_steps_ci"]
                ends = collections.Counter(e["reason"] or "controller_error" for e in run["episodes"])
                iqm = "—" if a["iqm_steps"] is None else \
                    f"{a['iqm_steps']:.1f} [{steps['low']:.1f}, {steps['high']:.1f}]"
                if run["controller"] != "pbvs" and a["successes"] > best.get(env_id, (-1, ""))[0]:
                    best[env_id] = (a["successes"], run["controller"], a["episodes"])
                at_limit = "—" if "-FreeCamera-" in env_id else \
                    sum(e["joint_limit_steps"] > 0 for e in run["episodes"])
                rows.append([env_id, run["controller"], a["episodes"],
                             f"{a['success_rate']:.2f} [{ci['low']:.2f}, {ci['high']:.2f}]", iqm,
                             ", ".join(f"{k} {v}" for k, v in sorted(ends.items())), at_limit])
                print(" | ".join(str(c) for c in rows[-1]))
    header = ["env", "controller", "n", "success [95% CI]", "IQM steps [95% CI]", "ended",
              "at a joint limit"]
    goal = [[env_id, controller, f"{k / n:.2f}",
             "met" if 0.30 <= k / n <= 0.90 else ("too easy" if k / n > 0.90 else "too hard")]
            for env_id, (k, controller, n) in best.items()]
    bench_report.write(args.out, f"{TITLE} at v{args.version}", ABOUT, f"scripts/tiers.py --episodes {args.episodes} --version {args.version}", load,
                       [("The design goal", GOAL + bench_report.table(
                           ["env", "best variant (oracle aside)", "success", "goal"], goal)),
                        ("Public suites", bench_report.table(header, rows))])

if __name__ == "__main__":
    main()
