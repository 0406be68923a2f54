#!/usr/bin/env python3
"""Runs `servoarena simulate` on every example config and writes docs/core-results.md.

Run from the repository root after `cargo build --release`."""
import glob
import json
import subprocess

rows = []
for path in sorted(glob.glob("configs/tro2011/*.json")) + sorted(glob.glob("configs/tro2009/*.json")):
    out = subprocess.run(["./target/release/servoarena", "simulate", "--summary-only", path],
                         check=True, capture_output=True, text=True).stdout
    s = json.loads(out)["summary"]
    cond = s["initial_cond_lv"]
    ending = s["reason"]["code"] if s["reason"] else "law_failed"
    rows.append("| {} | {} | {} | {} | {:.3f} | {:.3f} | {:.3f} | {:.2e} | {} |".format(
        path.split("/", 1)[1][:-5], s["feature"], ending, s["iterations"],
        s["final_translation_error"], s["final_rotation_error"], s["path_length"],
        s["max_translation_speed"], "—" if cond is None else f"{cond:.1f}"))

with open("docs/core-results.md", "w") as f:
    f.write("# Core cases: every shipped config\n\n")
    f.write("Written by `scripts/core-results.py` (`servoarena simulate` on every file of `configs/`).\n")
    f.write("Final errors are those of c*Tc when the run ends: a run that converges in the image but far\n")
    f.write("from the desired pose has reached another global minimum of the features. The sphere's s\n")
    f.write("constrains 3 DOF only (the camera may end anywhere on the rotations that keep the ball's\n")
    f.write("image): its final pose errors are not errors of the task.\n\n")
    f.write("Outcome: `success` (the law's ||e||^2 below the threshold), `time_limit` (the iteration\n")
    f.write("cap), `target_lost`, `collision` or `singular` (on the arm), or `law_failed`.\n\n")
    f.write("| case | feature | outcome | iterations | final ‖t‖ (m) | final θ (rad) | path (m) | max ‖v‖ (m/s) | cond(L_v) at start |\n")
    f.write("|---|---|---|---|---|---|---|---|---|\n")
    f.write("\n".join(rows) + "\n")
