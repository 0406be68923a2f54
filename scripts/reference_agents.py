#!/usr/bin/env python3
"""Rebuilds every reference agent's runs from the shipped agents (agents/<env id>/): starts
`servoarena serve` on a scratch database, creates a token, and scores each agent through
evaluation sessions on the public and the hidden suite exactly as an outside agent is scored
(`servoarena.evaluate`), beside the best built-in law variant of the same id on the same public
suite (`servoarena eval --all-baselines`, tuned gains included). Writes
docs/benchmarks/reference-agents.md. Run from the repository root after `cargo build --release`
and `pip install './clients/python[rl]'`; pass --url and --token to score on a running server
(its leaderboard keeps the runs) instead, with a token whose hourly cap allows two or three
evaluations per agent (`serve --evaluations-per-hour`)."""
import argparse
import collections
import json
import pathlib
import subprocess
import sys
import tempfile

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import bench_report  # noqa: E402

import servoarena  # noqa: E402
import servoarena.rl  # noqa: E402

BIN = "./target/release/servoarena"
TITLE = "Reference agents"
ABOUT = """
Every shipped agent (agents/<env id>/, trained by `python -m servoarena.rl` with the card's
command) scored through evaluation sessions of a real server, on the public suite and on a hidden
one, beside the best built-in law variant (tuned gains included, ground-truth PBVS aside) on the
same public suite. Success with its 95% Wilson interval, IQM steps over the successes, the mean
path length of the camera and its mean final position error over every episode, and how the
episodes ended. An agent trained on from another agent (`--init`, a tier's from its v1 agent) is
named with its total steps and the id it started from, and that first agent, untrained on the
tier, is scored on the tier's public suite too: what the training on the tier changed. Written by
`scripts/reference_agents.py`.
"""


def cells(a):
    ci = a["success_rate_ci"]
    iqm = "—" if a["iqm_steps"] is None else f"{a['iqm_steps']:.1f}"
    return [f"{a['success_rate']:.2f} [{ci['low']:.2f}, {ci['high']:.2f}]", iqm,
            f"{a['mean_path_length']:.3f}", f"{1000 * a['mean_final_translation_error']:.2f}"]


def ends(episodes):
    c = collections.Counter(e["reason"] or "controller_error" for e in episodes)
    return ", ".join(f"{k} {v}" for k, v in sorted(c.items()))


def best_law(env_id, db):
    out = subprocess.run([BIN, "eval", "--env", env_id, "--all-baselines", "--json", "--db", db],
                         check=True, capture_output=True, text=True).stdout
    runs = [json.loads(line) for line in out.splitlines()]
    # Ground-truth PBVS is the oracle, not a law to beat; PBVS on estimated poses competes.
    runs = [r for r in runs if r["controller"] != "pbvs"]
    key = lambda r: (-r["aggregate"]["successes"], r["aggregate"]["iqm_steps"] or float("inf"))
    return min(runs, key=key)


def main():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--agents", default="agents")
    p.add_argument("--url")
    p.add_argument("--token")
    p.add_argument("--out", default="docs/benchmarks/reference-agents.md")
    args = p.parse_args()
    load = bench_report.Load()
    dirs = sorted(d for d in pathlib.Path(args.agents).iterdir() if (d / "card.json").exists())
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        db = str(pathlib.Path(scratch) / "servoarena.db")
        server = None
        url, token = args.url, args.token
        if url is None:
            # Its own server: two or three scored evaluations per agent, above the default hourly
            # cap of a token.
            server = subprocess.Popen([BIN, "serve", "--bind", "127.0.0.1:0", "--db", db,
                                       "--evaluations-per-hour", "1000"],
                                      stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
            url = server.stdout.readline().strip().rsplit(" ", 1)[-1]
            token = json.loads(subprocess.run([BIN, "token", "create", "--name", "reference-agents",
                                               "--db", db], check=True, capture_output=True,
                                              text=True).stdout)["token"]
        try:
            for d in dirs:
                agent = servoarena.rl.load(d)
                card = agent.card
                # The agent of another id this chain began from (a tier's from its v1 agent); a
                # stage on the same id wrote over its start, which is not there to score.
                start = card.get("init")
                while start and start["env_id"] == card["env_id"]:
                    start = start.get("init")
                name = f"{card['algo']} (servoarena.rl, {card.get('total_steps', card['steps']):,} steps" + (
                    f", from {start['env_id']}'s agent)" if start else ")")
                for suite in ["public", "hidden"]:
                    r = servoarena.evaluate(agent, agent.env_id, url=url, token=token,
                                            controller_name=name, suite=suite, normalize_actions=True,
                                            controller_card=card)
                    rows.append([agent.env_id, name, suite, *cells(r["run"]["aggregate"]), ends(r["episodes"])])
                    print(" | ".join(rows[-1]))
                if start:
                    first = servoarena.rl.load(start["path"])
                    first_name = f"{first.card['algo']} ({start['env_id']}'s agent, not trained on this id)"
                    r = servoarena.evaluate(first, agent.env_id, url=url, token=token,
                                            controller_name=first_name, suite="public",
                                            normalize_actions=True, controller_card=first.card)
                    rows.append([agent.env_id, first_name, "public", *cells(r["run"]["aggregate"]),
                                 ends(r["episodes"])])
                    print(" | ".join(rows[-1]))
                law = best_law(agent.env_id, str(pathlib.Path(scratch) / "laws.db"))
                rows.append([agent.env_id, f"best law: {law['controller']}", "public",
                             *cells(law["aggregate"]), ends(law["episodes"])])
                print(" | ".join(rows[-1]))
        finally:
            if server is not None:
                server.terminate()
                server.wait(timeout=10)
    header = ["env", "controller", "suite", "success [95% CI]", "IQM steps", "path (m)",
              "final position error (mm)", "ended"]
    bench_report.write(args.out, TITLE, ABOUT, "scripts/reference_agents.py", load,
                       [("Agents and the best law", bench_report.table(header, rows))])


if __name__ == "__main__":
    main()
