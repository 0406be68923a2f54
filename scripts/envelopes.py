#!/usr/bin/env python3
"""Writes docs/benchmarks/envelopes.md: every built-in variant's robustness envelope on every
family (`servoarena envelope --all-baselines --json`), each axis's reach with its Wilson interval,
and the wall time of each family's run. Run from the repository root after `cargo build
--release`; the runs go to a scratch database, not the leaderboard's."""
import argparse
import json
import pathlib
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import bench_report  # noqa: E402

BIN = "./target/release/servoarena"
TARGETS = ["ThreePoints", "FourPoints", "Sphere", "CCTarget", "SpecialSphere"]
PLANTS = ["FreeCamera", "Arm", "ArmDynamic"]

TITLE = "Robustness envelopes of the built-in laws"
ABOUT = """
Every built-in variant (`servoarena envelope --all-baselines`, tuned gains included) on the base
scenario of each family below, with one error of a real loop varied at a time over the grid of
docs/eval.md#robustness-envelopes, every other at zero, on the base id's first public starts. An
entry is the largest magnitude up to which every grid point keeps 90% success; in brackets, the
same read from each point's Wilson 95% bounds (how far it surely reaches, how far it cannot be
ruled out); `≥` kept to the grid's end; `none`: the base scenario itself is below 90%. Success is
each id's own criterion (stated per family). `pbvs` is ground-truth PBVS, the oracle: it reads
the true pose, so only latency and the hand-eye error reach it. The wall time is one family's
whole run (every variant, every point) on this machine, the build given below. Written by
`scripts/envelopes.py`.
"""

SPHERE_NOTE = """
T-RO 2009 §VI-A2 servoes the ball with the radius estimated ten times too large and ten times too
small, and sees it converge from one start, faster with the larger R^ (docs/reproduction/report.md,
tro2009-modelling-errors). The `depth` axis asks the same question of every start, with R^ from
0.5 R to 2 R and the settled success: the ball's law `s` at the papers' λ = 0.5 reaches {label}.
"""


def family_ids(version):
    return [f"{t}-{p}-v{version}" for t in TARGETS for p in PLANTS]


def main():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--version", type=int, default=2)
    p.add_argument("--family", action="append", help="only these (<Target>-<Plant>), every one when left out")
    p.add_argument("--out", default="docs/benchmarks/envelopes.md")
    args = p.parse_args()
    families = args.family or [i.rsplit("-v", 1)[0] for i in family_ids(args.version)]
    load = bench_report.Load()
    sections, timing = [], []
    with tempfile.TemporaryDirectory() as scratch:
        db = str(pathlib.Path(scratch) / "envelopes.db")
        for family in families:
            command = [BIN, "envelope", "--family", f"{family}-v{args.version}", "--all-baselines",
                       "--episodes", str(args.episodes), "--json", "--db", db]
            start = time.monotonic()
            out = subprocess.run(command, check=True, capture_output=True, text=True).stdout
            wall = time.monotonic() - start
            entries = [json.loads(line) for line in out.splitlines()]
            axes = [a["axis"] for a in entries[0]["axes"]]
            rows = [[e["controller"], *[a["label"] for a in e["axes"]]] for e in entries]
            points = sum(len(e["run_ids"]) for e in entries)
            timing.append([family, len(entries), points, points * args.episodes, f"{wall:.0f}"])
            print(family, f"{wall:.0f} s", flush=True)
            criterion = describe_criterion(family, args.version)
            text = f"Success: {criterion}.\n\n" + bench_report.table(["controller", *axes], rows)
            law = next((e for e in entries if e["controller"] == "s"), None)
            if family.startswith("Sphere-") and law is not None:
                depth = next(a["label"] for a in law["axes"] if a["axis"] == "depth")
                text += "\n" + SPHERE_NOTE.strip().format(label=depth) + "\n"
            sections.append((f"{family}-v{args.version}", text))
    sections.insert(0, ("Wall time per family", bench_report.table(
        ["family", "variants", "points run", "episodes", "wall (s)"], timing)))
    command = f"scripts/envelopes.py --episodes {args.episodes} --version {args.version}" + \
        "".join(f" --family {f}" for f in (args.family or []))
    bench_report.write(args.out, TITLE, ABOUT, command, load, sections)


def describe_criterion(family, version):
    if version == 1:
        return "v1, the first step with ||e||² < 1e-4"
    if family.startswith("Sphere-"):
        return "v2, the ball's centre within 1 mm of where it is at the desired pose, for 1 s"
    return "v2, the true pose within 1 mm and 0.5° of the desired one, for 1 s"


if __name__ == "__main__":
    main()
