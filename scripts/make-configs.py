#!/usr/bin/env python3
"""Writes the example configs of the core cases (configs/tro2011, configs/tro2009).

The set-ups are those of T-RO 2011 §IV-A and T-RO 2009 §VI; the readings chosen where the papers
are silent are documented in configs/README.md. Run from the repository root."""
import json
import os

def write(path, cfg):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        json.dump(cfg, f, indent=2)
        f.write("\n")

# T-RO 2011 §IV-A: equilateral triangle, r = 0.5 m, c*t_o = (0, 0, 2.35) m.
CASES = {
    "rotation": ([0, 0, 0], [-0.20, 0.17, 0.79], None),
    "large-rotation": ([0, 0, 0], [0.21, -0.31, 0.47], None),
    "large-rotation-depth-errors": ([0, 0, 0], [0.21, -0.31, 0.47], [0.5, 0.3, 0.75]),
    "translation": ([0.21, 0.31, -0.5], [0, 0, 0], None),
    "complex": ([0.29, 0.16, -0.52], [0.21, -0.21, 0.30], None),
    "near-cylinder": ([-0.29, -0.37, -0.48], [-0.26, 0.17, -0.52], None),
    "near-cylinder-depth-errors": ([-0.29, -0.37, -0.48], [-0.26, 0.17, -0.52], [0.5, 0.5, 0.5]),
}
for case, (t, tu, scale) in CASES.items():
    for feature in ["s_sp", "s_pp"]:
        law = {"gain": {"kind": "constant", "lambda": 0.5}}
        law["depth"] = {"kind": "scaled", "a": scale} if scale else {"kind": "true"}
        law["solver"] = "block_triangular" if feature == "s_sp" else "pseudo_inverse"
        write(f"configs/tro2011/{case}-{feature}.json", {
            "name": f"tro2011-{case}-{feature}",
            "target": {"kind": "three_points", "r": 0.5},
            "feature": {"kind": feature},
            "law": law,
            "dt": 0.04,
            "desired": {"t": [0, 0, 2.35], "tu": [0, 0, 0]},
            "initial": {"t": t, "tu": tu},
            "threshold": 1e-4,
            "max_iterations": 2000,
        })

# T-RO 2009 §VI-A: a sphere, s* = (0, 0, tau*); modelling errors R^ = R, 10R, 0.1R and R^ < 0.
for label, scale in [("R", 1.0), ("10R", 10.0), ("0.1R", 0.1), ("minus-R", -1.0)]:
    write(f"configs/tro2009/sphere-{label}.json", {
        "name": f"tro2009-sphere-{label}",
        "target": {"kind": "sphere", "radius": 0.05},
        "feature": {"kind": "s"},
        "law": {"radius_scale": scale, "gain": {"kind": "constant", "lambda": 0.5}},
        "dt": 0.04,
        "desired": {"t": [0, 0, 0.5], "tu": [0, 0, 0]},
        "initial": {"t": [0.1, -0.05, -0.15], "tu": [0.1, -0.1, 0.2]},
        "threshold": 1e-4,
        "max_iterations": 10000,
    })
