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

# T-RO 2011 §IV-A: equilateral triangle, r = 0.5 m, its points at z = 0.30 m, c*t_o = (0, 0, 2.35) m;
# lambda = 0.1 and no velocity saturation (configs/README.md says why).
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
        law = {"gain": {"kind": "constant", "lambda": 0.1}}
        law["depth"] = {"kind": "scaled", "a": scale} if scale else {"kind": "true"}
        law["solver"] = "block_triangular" if feature == "s_sp" else "pseudo_inverse"
        law["saturation"] = None
        write(f"configs/tro2011/{case}-{feature}.json", {
            "name": f"tro2011-{case}-{feature}",
            "target": {"kind": "three_points", "r": 0.5, "z": 0.3},
            "feature": {"kind": feature},
            "law": law,
            "dt": 0.04,
            "desired": {"t": [0, 0, 2.35], "tu": [0, 0, 0]},
            "initial": {"t": t, "tu": tu},
            "threshold": 1e-4,
            "max_iterations": 5000,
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

# T-RO 2009 §VI-A3: calibration errors on the controller's camera (+35% px, -47% py, -25% u0,
# +57% v0) converge; p^_x <= 0 diverges (here p^_x = -0.2 px).
SPHERE = {
    "target": {"kind": "sphere", "radius": 0.05},
    "dt": 0.04,
    "desired": {"t": [0, 0, 0.5], "tu": [0, 0, 0]},
    "initial": {"t": [0.1, -0.05, -0.15], "tu": [0.1, -0.1, 0.2]},
    "threshold": 1e-4,
    "max_iterations": 10000,
}
for label, error in [
    ("calibration-errors", {"px": 0.35, "py": -0.47, "u0": -0.25, "v0": 0.57}),
    ("px-negative", {"px": -1.2, "py": 0.0, "u0": 0.0, "v0": 0.0}),
]:
    write(f"configs/tro2009/sphere-{label}.json", {
        "name": f"tro2009-sphere-{label}",
        **SPHERE,
        "calibration_error": error,
        "feature": {"kind": "s"},
        "law": {"gain": {"kind": "constant", "lambda": 0.5}},
    })

# T-RO 2009 §VI-C (Fig. 14): a paracatadioptric camera (xi = 1), the initial image of the ball the
# mirror image of the desired one through the image centre; s against s_p.
for feature in ["s", "s_p"]:
    write(f"configs/tro2009/paracatadioptric-{feature}.json", {
        "name": f"tro2009-paracatadioptric-{feature}",
        "target": {"kind": "sphere", "radius": 0.05},
        "camera": {"px": 400, "py": 400, "u0": 320, "v0": 240, "xi": 1.0, "phi": 2.0},
        "feature": {"kind": feature},
        "law": {"gain": {"kind": "constant", "lambda": 0.5}},
        "dt": 0.04,
        "desired": {"t": [0.2, 0.1, 0.4], "tu": [0, 0, 0]},
        "initial": {"t": [0.4, 0.2, 0.0], "tu": [0, 0, 0]},
        "threshold": 1e-4,
        "max_iterations": 5000,
    })

# T-RO 2009 §VI-D1 (Figs. 16-17): the CC target (a 9.5 cm ball with a tangent mark), s_cc against
# s_n, from one start with a translation and a rotation.
for feature in ["s_cc", "s_n"]:
    f = {"kind": feature} if feature == "s_cc" else {"kind": feature, "marks": "tangent"}
    write(f"configs/tro2009/cc-target-{feature}.json", {
        "name": f"tro2009-cc-target-{feature}",
        "target": {"kind": "cc_target", "radius": 0.095},
        "feature": f,
        "law": {"gain": {"kind": "constant", "lambda": 0.5}},
        "dt": 0.04,
        "desired": {"t": [0, 0, 1.0], "tu": [0, 0, 0]},
        "initial": {"t": [0.1, -0.08, -0.2], "tu": [0.1, 0.08, 0.6]},
        "threshold": 1e-4,
        "max_iterations": 5000,
    })

# T-RO 2009 §VI-D2 (Fig. 18): the special sphere, s_n, R^ = 2R and calibration errors (-25% px,
# +25% py, -47% u0, +20% v0).
write("configs/tro2009/special-sphere-2R-calibration-errors.json", {
    "name": "tro2009-special-sphere-2R-calibration-errors",
    "target": {"kind": "special_sphere", "radius": 0.05},
    "calibration_error": {"px": -0.25, "py": 0.25, "u0": -0.47, "v0": 0.20},
    "feature": {"kind": "s_n", "marks": "surface"},
    "law": {"radius_scale": 2.0, "gain": {"kind": "constant", "lambda": 0.5}},
    "dt": 0.04,
    "desired": {"t": [0, 0, 0.5], "tu": [0, 0, 0]},
    "initial": {"t": [0.05, -0.04, -0.1], "tu": [0.1, -0.1, 0.4]},
    "threshold": 1e-4,
    "max_iterations": 5000,
})

# T-RO 2011 §IV-B on the simulated arm (the UR5e-class arm, kinematic): the registry's triangle
# (r = 0.1 m, points 0.5 m from the desired camera, image plane parallel to them), s_sp with
# L^(P^_z = P*_z), P*_z estimated from the desired image and |P1 - P0| (eq. before Fig. 11); the
# perspective camera (320, 240), (600, 600); then the fish-eye camera through the unified model
# with L at the desired pose.
import math
deg = math.radians
ARM_CASES = {
    "rotation": ([0.0, 0.0, 0.0], [deg(5), deg(-7), deg(45)]),
    "translation": ([-0.1, 0.05, -0.2], [0, 0, 0]),
    "optical-axis": ([0.0, 0.0, -0.2], [0, 0, deg(45)]),
    "rotation-translation": ([0.0, -0.05, -0.2], [deg(5), deg(-7), deg(15)]),
}
for case, (t, tu) in ARM_CASES.items():
    write(f"configs/tro2011/arm-{case}.json", {
        "name": f"tro2011-arm-{case}",
        "target": {"kind": "three_points", "r": 0.1},
        "feature": {"kind": "s_sp"},
        "law": {"gain": {"kind": "constant", "lambda": 0.5}, "depth": {"kind": "desired_from_distance"},
                "solver": "block_triangular"},
        "dt": 0.04,
        "desired": {"t": [0, 0, 0.47], "tu": [0, 0, 0]},
        "initial": {"t": t, "tu": tu},
        "threshold": 1e-4,
        "max_iterations": 2000,
        "arm": {},
    })
# The fish-eye (mirror-like parameter 1.71; (u0, v0) = (315.61, 243.05), (fu, fv) = (722.91,
# 721.65): in the unified model xi = 1.71, phi = xi + 1, so that the focal p (phi - xi) is p).
write("configs/tro2011/arm-fish-eye.json", {
    "name": "tro2011-arm-fish-eye",
    "target": {"kind": "three_points", "r": 0.1},
    "camera": {"px": 722.91, "py": 721.65, "u0": 315.61, "v0": 243.05, "xi": 1.71, "phi": 2.71},
    "feature": {"kind": "s_sp"},
    "law": {"gain": {"kind": "constant", "lambda": 0.5}, "interaction": "desired",
            "depth": {"kind": "desired"}, "solver": "block_triangular"},
    "dt": 0.04,
    "desired": {"t": [0, 0, 0.47], "tu": [0, 0, 0]},
    "initial": {"t": [0.0, -0.05, -0.2], "tu": [deg(5), deg(-7), deg(15)]},
    "threshold": 1e-4,
    "max_iterations": 2000,
    "arm": {},
})
