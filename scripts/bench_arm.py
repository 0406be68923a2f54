#!/usr/bin/env python3
"""`servoarena-bench bench-envs` beside gymnasium's MuJoCo Reacher-v5, measured in the same run.

Run by scripts/bench-arm.sh in its virtualenv. The peer (scripts/bench_peer.py) runs before and
after ours, and each single-env rate is read against the mean of the two, since the machine's rate
drifts between runs. Prints the peer's JSON line, ours, the peer's again, then one ratio line per
figure; writes the figures with the machine and the commit to --out (nothing when empty).
"""

import argparse
import json
import pathlib
import subprocess
import sys

import bench_report

HERE = pathlib.Path(__file__).resolve().parent

ABOUT = """
`servoarena-bench bench-envs` beside gymnasium's MuJoCo Reacher-v5 (the peer), measured in the same run:
env steps per second in-process for ThreePoints on each plant, and the memory one env holds after
a reset (estimated from the resident memory; exact heap needs `--features alloc-count`). Rows by their actions: `random`, one thread stepping pre-generated actions uniform within
±10% of the bounds, resets timed; `law`, one thread with the env's own feature set and law in the
one episode loop, episode after episode (at least the given steps, whole episodes); `vector4`, four envs of the id stepped together on the machine's cores (`VectorEnv`,
next_step autoreset, a worker kept warm, as in-process Python runs it); `pair`, two threads started
together, each stepping an env of its own with the random actions, counted over the slower thread:
what the cores give two independent envs, the ceiling to read `vector4` against. `random` and
`law` are read against the peer, `vector4` and `pair` against the same env's `random` row.

The peer is `gymnasium.make("Reacher-v5")` stepped through pre-generated random actions, resets
included, before and after ours; the ratio uses the mean of the two. Written by
`scripts/bench-arm.sh` on each run.
"""


def peer(args):
    out = subprocess.run([sys.executable, str(HERE / "bench_peer.py"), "--steps", str(args.steps),
                          "--seed", str(args.seed)], check=True, capture_output=True, text=True)
    print(out.stdout, end="", flush=True)
    return json.loads(out.stdout)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=20000, help="steps of the peer")
    p.add_argument("--seed", type=int, default=0, help="the peer's seed")
    p.add_argument("--envs-steps", type=int, default=100000, help="steps of each bench-envs figure")
    p.add_argument("--bin", required=True, help="the servoarena-bench binary")
    p.add_argument("--out", default="", help="the file to write (nothing when empty)")
    p.add_argument("--command", default="", help="the command to name in the file")
    args = p.parse_args()

    load = bench_report.Load()
    first = peer(args)
    command = [args.bin, "bench-envs", "--json", "--steps", str(args.envs_steps)]
    try:
        ours = subprocess.run(command, check=True, capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError) as e:
        sys.exit(f"error: '{' '.join(command)}' failed: {e}")
    print(ours, end="", flush=True)
    second = peer(args)
    reacher = (first["steps_per_s"] + second["steps_per_s"]) / 2

    rows, single = [], {}
    for row in bench_report.json_lines(ours.splitlines()):
        if "env" not in row or "steps_per_s" not in row:
            continue
        env, kind, rate = row["env"], row.get("actions", ""), row["steps_per_s"]
        if kind in ("vector4", "pair"):
            # Four envs on the machine's cores, and two envs on two threads (the most the cores
            # give): against the same env alone, not the peer.
            ratio = rate / single[env]
            print(f"{env} ({kind}): {rate:.0f} env steps/s = {ratio:.2f}x the single env")
            against = f"{ratio:.2f}x the single env"
        else:
            if kind == "random":
                single[env] = rate
            ratio = rate / reacher
            print(f"{env} ({kind}): {rate:.0f} steps/s = {ratio:.2f}x {first['peer']} ({reacher:.0f})")
            against = f"{ratio:.2f}x {first['peer']}"
        rows.append([env, kind, bench_report.fmt(rate), against, row["episodes"],
                     f"{row['bytes_per_env'] / 1024:.1f}"])

    peer_rows = [[f"{first['peer']}, before ours", bench_report.fmt(first["steps_per_s"]),
                  bench_report.fmt(first["raw_mujoco_env_steps_per_s"])],
                 [f"{first['peer']}, after ours", bench_report.fmt(second["steps_per_s"]),
                  bench_report.fmt(second["raw_mujoco_env_steps_per_s"])],
                 ["mean (the ratios' base)", bench_report.fmt(reacher), ""]]
    bench_report.write(
        args.out, "`servoarena-bench bench-envs` beside MuJoCo Reacher-v5", ABOUT,
        args.command or " ".join(["servoarena-bench", "bench-envs", "--steps", str(args.envs_steps)]),
        load,
        [
            ("Figures", bench_report.table(
                ["env", "actions", "steps/s", "against", "episodes", "KiB per env"], rows)),
            ("The peer", bench_report.table(
                ["run", "env.step steps/s", "raw mj_step, env steps/s"], peer_rows)
             + f"\n\ngymnasium {first['gymnasium']}, MuJoCo {first['mujoco']}; {args.steps} steps "
             "a run (the raw rate: the same actions straight into `mj_step`, frame_skip times "
             "per env step, without gymnasium's wrappers)."),
        ],
    )


if __name__ == "__main__":
    main()
