//! The papers' simulations, each with what the paper reports and a check of the claims it
//! proves. The configs are the repository's `configs/` files, built into the binary.
//!
//! One file past 500 lines on purpose: it is the table of cases, one entry per figure of the
//! papers, read top to bottom beside them; its functions are the few checks the entries share.

use super::sweeps::{Draw, poses};
use servoarena_env::features::{FeatureSet, Marks};
use servoarena_env::task::{Run, ServoConfig};

/// What a case runs.
pub enum Runs {
    /// Configs from `configs/` (label, JSON): each run is reported and plotted.
    Fixed(&'static [(&'static str, &'static str)]),
    /// Configs drawn by a documented, seeded protocol (label, config): reported as counts per
    /// label group (the label up to its last '/'), summaries only.
    Sweep(fn() -> Vec<(String, ServoConfig)>),
}

/// One simulation case: runs of one or more feature sets from the same start, or a sweep.
pub struct Case {
    pub name: &'static str,
    /// Paper and section, e.g. "T-RO 2011 §IV-A".
    pub paper: &'static str,
    pub figure: &'static str,
    /// What the paper reports, in our words.
    pub reported: &'static str,
    pub runs: Runs,
    /// Checks a claim the paper proves or shows, on the (label, run) pairs.
    pub check: fn(&[(String, Run)]) -> Check,
    /// Where our result differs from the paper's, and the reason found.
    pub differs: Option<&'static str>,
}

/// A claim and whether the run bears it out.
pub struct Check {
    pub claim: &'static str,
    pub holds: bool,
    pub measured: String,
}

macro_rules! config {
    ($file:literal) => {
        include_str!(concat!("../../../configs/", $file))
    };
}

fn converged(r: &Run) -> bool {
    r.summary.converged()
}

/// A run on the arm converged, near the desired pose.
fn arm_converges(runs: &[(String, Run)], claim: &'static str) -> Check {
    let sp = &runs[0].1.summary;
    Check {
        claim,
        holds: converged(&runs[0].1) && sp.final_translation_error < 0.02,
        measured: format!(
            "{} in {} iterations, final ‖c*t_c‖ {:.4} m, path {:.3} m",
            sp.ending(),
            sp.iterations,
            sp.final_translation_error,
            sp.path_length
        ),
    }
}

/// A config built into the binary.
fn builtin(json: &str) -> ServoConfig {
    ServoConfig::from_json(json).expect("the built-in configs are valid")
}

/// The label's group: everything before its last '/'.
fn group(label: &str) -> &str {
    label.rsplit_once('/').map_or(label, |(g, _)| g)
}

/// Per group, in order of first appearance: (group, runs, converged, mean path of the converged).
pub fn groups(runs: &[(String, Run)]) -> Vec<(String, usize, usize, f64)> {
    let mut out: Vec<(String, usize, usize, f64)> = Vec::new();
    for (label, r) in runs {
        let g = group(label);
        let i = match out.iter().position(|(name, ..)| name == g) {
            Some(i) => i,
            None => {
                out.push((g.to_string(), 0, 0, 0.0));
                out.len() - 1
            }
        };
        out[i].1 += 1;
        if converged(r) {
            out[i].2 += 1;
            out[i].3 += r.summary.path_length;
        }
    }
    for g in &mut out {
        g.3 /= g.2.max(1) as f64;
    }
    out
}

/// Every run of the sweep converged.
fn all_converge(claim: &'static str) -> impl Fn(&[(String, Run)]) -> Check {
    move |runs| {
        let gs = groups(runs);
        Check {
            claim,
            holds: !runs.is_empty() && gs.iter().all(|(_, n, ok, _)| n == ok),
            measured: gs
                .iter()
                .map(|(g, n, ok, _)| format!("{g}: {ok}/{n}"))
                .collect::<Vec<_>>()
                .join(", "),
        }
    }
}

/// sin of the angle between the ball's centre and the optical axis, from s = O/R or from
/// s_p = (rho, theta, s_z): how far the centre's image is from the image centre, where a
/// paracatadioptric camera is blind.
fn off_axis(feature: &str, s: &[f64]) -> f64 {
    let (rho, z) = match feature {
        "s_p" => (s[0], s[2]),
        _ => ((s[0] * s[0] + s[1] * s[1]).sqrt(), s[2]),
    };
    rho / (rho * rho + z * z).sqrt()
}

/// The smallest off-axis value over a run, relative to its start.
fn closest_to_axis(r: &Run) -> f64 {
    let f = r.summary.feature.as_str();
    let start = r.iterations.first().map_or(f64::NAN, |i| off_axis(f, &i.s));
    r.iterations
        .iter()
        .map(|i| off_axis(f, &i.s))
        .fold(f64::INFINITY, f64::min)
        / start
}

/// T-RO 2009 §IV-A: s converges for every R^ > 0, from initial poses anywhere the ball is seen.
fn radius_sweep() -> Vec<(String, ServoConfig)> {
    let base = builtin(config!("tro2009/sphere-R.json"));
    let draw = Draw {
        translation: [0.2, 0.2, 0.25],
        max_angle: 60f64.to_radians(),
        margin: 10.0,
        orbit: false,
    };
    let starts = poses(&base, &draw, 2009, 4, 2);
    let mut out = Vec::new();
    for scale in [0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0] {
        for (i, p) in starts.iter().enumerate() {
            let mut c = base.clone();
            c.law.radius_scale = scale;
            c.initial = *p;
            c.max_iterations = 40_000;
            out.push((format!("R^ = {scale} R/{i}"), c));
        }
    }
    out
}

/// T-RO 2009 §V-B: s_n converges locally for R^ > 0 (near the desired pose).
fn s_n_local_sweep() -> Vec<(String, ServoConfig)> {
    let mut base = builtin(config!("tro2009/special-sphere-2R-calibration-errors.json"));
    base.calibration_error = None;
    let draw = Draw {
        translation: [0.03, 0.03, 0.05],
        max_angle: 10f64.to_radians(),
        margin: 10.0,
        orbit: false,
    };
    let starts = poses(&base, &draw, 2010, 5, 0);
    let mut out = Vec::new();
    for scale in [0.5, 1.0, 2.0, 5.0] {
        for (i, p) in starts.iter().enumerate() {
            let mut c = base.clone();
            c.law.radius_scale = scale;
            c.initial = *p;
            c.max_iterations = 20_000;
            out.push((format!("R^ = {scale} R/{i}"), c));
        }
    }
    out
}

/// T-RO 2009 Table I: 100 initial poses of the CC target's camera, 80 with the target at least
/// 20 px inside the image and 20 near the visibility boundary (in the image, but closer than
/// 20 px to its border); each run with s_cc and with s_n.
fn table_one() -> Vec<(String, ServoConfig)> {
    let cc = builtin(config!("tro2009/cc-target-s_cc.json"));
    let draw = Draw {
        translation: [0.3, 0.3, 0.3],
        max_angle: 90f64.to_radians(),
        margin: 20.0,
        orbit: true,
    };
    let starts = poses(&cc, &draw, 20091, 80, 20);
    let mut out = Vec::new();
    for (name, feature) in [
        ("s_cc", FeatureSet::SCc),
        ("s_n", FeatureSet::SN { marks: Marks::Tangent }),
    ] {
        for (i, p) in starts.iter().enumerate() {
            let mut c = cc.clone();
            c.feature = feature.clone();
            c.initial = *p;
            c.law.saturation = None;
            out.push((format!("{name}/{i}"), c));
        }
    }
    out
}

/// s_sp makes no translation for a pure rotation (T-RO 2011 §III: v = 0 when s_t = s_t*).
fn no_translation(runs: &[(String, Run)]) -> Check {
    let sp = &runs[0].1.summary;
    Check {
        claim: "s_sp converges without translating the camera (v = 0 at every iteration)",
        holds: converged(&runs[0].1) && sp.max_translation_speed < 1e-9,
        measured: format!(
            "s_sp: {} in {} iterations, max ‖v‖ = {:.1e} m/s",
            sp.ending(),
            sp.iterations,
            sp.max_translation_speed
        ),
    }
}

pub const CASES: &[Case] = &[
    Case {
        name: "tro2011-rotation",
        paper: "T-RO 2011 §IV-A",
        figure: "Fig. 5",
        reported: "A rotation of theta-u = (-0.20, 0.17, 0.79) rad: s_sp causes no translation and its rotation \
                   velocities decay exponentially; s_pp generates translation velocities with oscillations.",
        runs: Runs::Fixed(&[
            ("s_sp", config!("tro2011/rotation-s_sp.json")),
            ("s_pp", config!("tro2011/rotation-s_pp.json")),
        ]),
        check: |runs| {
            let mut c = no_translation(runs);
            let pp = &runs[1].1.summary;
            c.claim = "s_sp does not translate the camera; s_pp does";
            c.holds &= pp.max_translation_speed > 1e-3;
            c.measured += &format!("; s_pp: max ‖v‖ = {:.3} m/s", pp.max_translation_speed);
            c
        },
        differs: None,
    },
    Case {
        name: "tro2011-large-rotation",
        paper: "T-RO 2011 §IV-A",
        figure: "Fig. 6",
        reported: "A large rotation, theta-u = (0.21, -0.31, 0.47) rad: s_pp crosses the cylinder of singularities \
                   and converges to another global minimum; s_sp converges ideally, without translation.",
        runs: Runs::Fixed(&[
            ("s_sp", config!("tro2011/large-rotation-s_sp.json")),
            ("s_pp", config!("tro2011/large-rotation-s_pp.json")),
        ]),
        check: no_translation,
        differs: Some(
            "Here s_pp reaches the desired pose (final error 0.023 m, 0.009 rad) instead of another minimum. \
             The configuration (points, depths, gain, the 640 x 480 image) follows the paper as printed; the \
             paper gives neither its gain nor its iteration count, and ViSP's simulator may not bound the \
             image. Near the cylinder (Fig. 9's case) s_pp does reach another minimum here.",
        ),
    },
    Case {
        name: "tro2011-large-rotation-depth-errors",
        paper: "T-RO 2011 §IV-A",
        figure: "Fig. 6(b), (c)",
        reported: "The same rotation with depth estimates 0.5, 0.3 and 0.75 times the true depths: s_sp shows the \
                   same ideal behaviour, rotation only.",
        runs: Runs::Fixed(&[
            ("s_sp", config!("tro2011/large-rotation-depth-errors-s_sp.json")),
            ("s_pp", config!("tro2011/large-rotation-depth-errors-s_pp.json")),
        ]),
        check: |runs| {
            let mut c = no_translation(runs);
            c.claim = "with depth errors, s_sp still converges without translating the camera";
            c
        },
        differs: None,
    },
    Case {
        name: "tro2011-translation",
        paper: "T-RO 2011 §IV-A",
        figure: "Fig. 7",
        reported: "A translation c*t_c = (0.21, 0.31, -0.5) m: both sets converge with errors decaying \
                   exponentially; s_sp's Cartesian trajectory is satisfactory despite a small early oscillation \
                   of v_x.",
        runs: Runs::Fixed(&[
            ("s_sp", config!("tro2011/translation-s_sp.json")),
            ("s_pp", config!("tro2011/translation-s_pp.json")),
        ]),
        check: |runs| {
            let (sp, pp) = (&runs[0].1.summary, &runs[1].1.summary);
            let straight = (0.21f64.powi(2) + 0.31f64.powi(2) + 0.5f64.powi(2)).sqrt();
            Check {
                claim: "both converge, and s_sp's camera path is within 10% of the straight line",
                holds: converged(&runs[0].1) && converged(&runs[1].1) && sp.path_length < 1.1 * straight,
                measured: format!(
                    "s_sp path {:.3} m, s_pp path {:.3} m, straight line {straight:.3} m",
                    sp.path_length, pp.path_length
                ),
            }
        },
        differs: None,
    },
    Case {
        name: "tro2011-complex",
        paper: "T-RO 2011 §IV-A",
        figure: "Fig. 8",
        reported: "c*t_c = (0.29, 0.16, -0.52) m, theta-u = (0.21, -0.21, 0.30) rad: s_sp gives a better, nearly \
                   straight Cartesian trajectory and velocities without the oscillations of s_pp.",
        runs: Runs::Fixed(&[
            ("s_sp", config!("tro2011/complex-s_sp.json")),
            ("s_pp", config!("tro2011/complex-s_pp.json")),
        ]),
        check: |runs| {
            let (sp, pp) = (&runs[0].1.summary, &runs[1].1.summary);
            Check {
                claim: "both converge, s_sp along a shorter camera path than s_pp",
                holds: converged(&runs[0].1) && converged(&runs[1].1) && sp.path_length < pp.path_length,
                measured: format!("s_sp path {:.3} m, s_pp path {:.3} m", sp.path_length, pp.path_length),
            }
        },
        differs: None,
    },
    Case {
        name: "tro2011-near-cylinder",
        paper: "T-RO 2011 §IV-A",
        figure: "Fig. 9",
        reported: "A start near the cylinder of singularities (cond(L_v) almost 70 at the start): s_pp crosses the \
                   cylinder and converges to another global minimum; s_sp converges to the desired pose.",
        runs: Runs::Fixed(&[
            ("s_sp", config!("tro2011/near-cylinder-s_sp.json")),
            ("s_pp", config!("tro2011/near-cylinder-s_pp.json")),
        ]),
        check: |runs| {
            let (sp, pp) = (&runs[0].1.summary, &runs[1].1.summary);
            Check {
                claim: "s_sp ends at the desired pose, s_pp at another global minimum (far from it)",
                holds: converged(&runs[0].1) && sp.final_translation_error < 0.05 && pp.final_translation_error > 0.1,
                measured: format!(
                    "final |c*t_c|: s_sp {:.3} m, s_pp {:.3} m",
                    sp.final_translation_error, pp.final_translation_error
                ),
            }
        },
        differs: Some(
            "cond(L_v) at the start is 279 here against the paper's 'almost 70'. Readings tried (the points' \
             plane at z = 0.15, 0.30 or 0; the inverse pose convention) give 264-293, or 27 with the points \
             outside the image; the gap is not explained by them.",
        ),
    },
    Case {
        name: "tro2011-near-cylinder-depth-errors",
        paper: "T-RO 2011 §IV-A",
        figure: "Fig. 10",
        reported: "The same start with depth estimates 0.5 times the true depths: s_sp converges despite cond(L_v) \
                   of almost 200 at the start, along a satisfactory trajectory.",
        runs: Runs::Fixed(&[("s_sp", config!("tro2011/near-cylinder-depth-errors-s_sp.json"))]),
        check: |runs| {
            let sp = &runs[0].1.summary;
            Check {
                claim: "s_sp converges with the depths underestimated by half",
                holds: converged(&runs[0].1),
                measured: format!(
                    "{} in {} iterations, cond(L_v) at the start {:.0}",
                    sp.ending(),
                    sp.iterations,
                    sp.initial_cond_lv.unwrap_or(f64::NAN)
                ),
            }
        },
        differs: Some(
            "cond(L_v) at the start is 279 here, the same as without depth errors: T-RO 2011 §III-B shows \
             that a uniform depth error scales L by 1/alpha, which leaves cond unchanged, so the paper's \
             'almost 200' cannot be the condition number of the same matrix.",
        ),
    },
    Case {
        name: "tro2011-arm-rotation",
        paper: "T-RO 2011 §IV-B",
        figure: "Fig. 11",
        reported: "On a 6-DOF arm with the perspective camera and L^(P^_z = P*_z): a rotation of (5, -7, 45) deg; \
                   the control converges, with very small translation velocities that the paper puts down to \
                   hand-eye calibration errors.",
        runs: Runs::Fixed(&[("s_sp", config!("tro2011/arm-rotation.json"))]),
        check: |runs| {
            let sp = &runs[0].1.summary;
            Check {
                claim: "s_sp converges on the arm, its translation command all but zero",
                holds: converged(&runs[0].1) && sp.max_translation_speed < 1e-5,
                measured: format!(
                    "{} in {} iterations, max ‖v‖ = {:.1e} m/s",
                    sp.ending(),
                    sp.iterations,
                    sp.max_translation_speed
                ),
            }
        },
        differs: Some(
            "The hand-eye transform is exact here; the residual translation command (below 1e-6 m/s) comes from \
             the arm's start, placed by inverse kinematics to within its tolerance of the pure rotation.",
        ),
    },
    Case {
        name: "tro2011-arm-translation",
        paper: "T-RO 2011 §IV-B",
        figure: "Fig. 12",
        reported: "A translation c*t_c = (-0.1, 0.05, -0.2) m on the arm: the control converges; the image \
                   trajectories are almost straight lines.",
        runs: Runs::Fixed(&[("s_sp", config!("tro2011/arm-translation.json"))]),
        check: |runs| arm_converges(runs, "s_sp converges on the arm from a pure translation"),
        differs: None,
    },
    Case {
        name: "tro2011-arm-optical-axis",
        paper: "T-RO 2011 §IV-B",
        figure: "Fig. 13",
        reported: "45 deg about and 20 cm along the optical axis, on the arm: the control performs adequately.",
        runs: Runs::Fixed(&[("s_sp", config!("tro2011/arm-optical-axis.json"))]),
        check: |runs| {
            arm_converges(
                runs,
                "s_sp converges on the arm from 45 deg about and 20 cm along the optical axis",
            )
        },
        differs: None,
    },
    Case {
        name: "tro2011-arm-rotation-translation",
        paper: "T-RO 2011 §IV-B",
        figure: "Fig. 14",
        reported: "c*t_c = (0, -0.05, -0.2) m and (5, -7, 15) deg on the arm: the control converges \
                   satisfactorily (Cartesian trajectory).",
        runs: Runs::Fixed(&[("s_sp", config!("tro2011/arm-rotation-translation.json"))]),
        check: |runs| arm_converges(runs, "s_sp converges on the arm from a rotation and a translation"),
        differs: Some(
            "It converges, but not as smoothly as the paper's Fig. 14: with P^_z = P*_z the depths are 0.2 m \
             short at the start, and around iteration 10 the rotation block of eq. (20) overshoots (omega_y \
             saturates and changes sign twice), so the camera path is 0.44 m against 0.20 m with the true \
             depths. The free camera does the same from this start, so the arm is not the cause; s_pp with the \
             same depth estimate does not converge in 2000 iterations.",
        ),
    },
    Case {
        name: "tro2011-arm-fish-eye",
        paper: "T-RO 2011 §IV-B",
        figure: "Fig. 15",
        reported: "A fish-eye camera (mirror-like parameter 1.71, (u0, v0) = (315.61, 243.05), (fu, fv) = (722.91, \
                   721.65)) through the unified model, with the interaction matrix at the desired pose, \
                   L(s*_sp, P*_z): the control converges with a satisfactory behaviour (LAS).",
        runs: Runs::Fixed(&[("s_sp", config!("tro2011/arm-fish-eye.json"))]),
        check: |runs| arm_converges(runs, "s_sp with L* converges on the arm through the fish-eye camera"),
        differs: Some(
            "The paper does not give this experiment's displacement; it is the previous case's here. The fish-eye \
             is the unified model with xi = 1.71 and phi = xi + 1 (so that the focal p (phi - xi) is the \
             paper's), and three points of the triangle are used as in the paper.",
        ),
    },
    Case {
        name: "tro2009-modelling-errors",
        paper: "T-RO 2009 §VI-A2",
        figure: "Figs. 7-9",
        reported: "A ball servoed with s = O/R (lambda = 0.5): with R^ = R the error decays exponentially; with \
                   R^ = 10R the system converges fast (50 iterations) with high translation speeds; with \
                   R^ = 0.1R it converges slowly (500 iterations). Eq. (42): v scales with R^.",
        runs: Runs::Fixed(&[
            ("R", config!("tro2009/sphere-R.json")),
            ("10R", config!("tro2009/sphere-10R.json")),
            ("0.1R", config!("tro2009/sphere-0.1R.json")),
            ("minus-R", config!("tro2009/sphere-minus-R.json")),
        ]),
        check: |runs| {
            let it = |i: usize| runs[i].1.summary.iterations;
            Check {
                claim: "R^ = R, 10R and 0.1R converge, faster with the larger R^; R^ = -R does not",
                holds: runs[..3].iter().all(|(_, r)| converged(r))
                    && it(1) < it(0)
                    && it(0) < it(2)
                    && !converged(&runs[3].1),
                measured: format!(
                    "iterations: 10R {}, R {}, 0.1R {}; -R: {} after {} iterations",
                    it(1),
                    it(0),
                    it(2),
                    runs[3].1.summary.ending(),
                    it(3)
                ),
            }
        },
        differs: Some(
            "The paper's figures are robot experiments (a 2 cm ball): 50 and 500 iterations there against 195 \
             and 2954 here from this simulated start (a 5 cm ball at 0.5 m, saturation 1 m/s and 90 deg/s). \
             The ordering and the ratio of roughly ten between 0.1R and R are the same.",
        ),
    },
    Case {
        name: "tro2009-radius-sweep",
        paper: "T-RO 2009 §IV-A",
        figure: "Theorem (GAS for R^ > 0)",
        reported: "With s, the classical law is globally asymptotically stable for any R^ > 0 (a modelling error \
                   on the radius only scales the gain), with a perspective or paracatadioptric camera.",
        runs: Runs::Sweep(radius_sweep),
        check: |runs| all_converge("s converges for every R^ in 0.1R..20R from every drawn start")(runs),
        differs: None,
    },
    Case {
        name: "tro2009-calibration-errors",
        paper: "T-RO 2009 §VI-A3",
        figure: "Fig. 10",
        reported: "Errors of +35% on p_x, -47% on p_y, -25% on u0 and +57% on v0: the system still converges \
                   (only local stability is proved); with p^_x <= 0 or p^_y <= 0 it diverges.",
        runs: Runs::Fixed(&[
            ("calibration-errors", config!("tro2009/sphere-calibration-errors.json")),
            ("px-negative", config!("tro2009/sphere-px-negative.json")),
        ]),
        check: |runs| Check {
            claim: "converges with the four calibration errors; diverges with p^_x < 0",
            holds: converged(&runs[0].1) && !converged(&runs[1].1),
            measured: format!(
                "errors: {} in {} iterations; p^_x < 0: {} after {} iterations",
                runs[0].1.summary.ending(),
                runs[0].1.summary.iterations,
                runs[1].1.summary.ending(),
                runs[1].1.summary.iterations
            ),
        },
        differs: None,
    },
    Case {
        name: "tro2009-paracatadioptric",
        paper: "T-RO 2009 §VI-C",
        figure: "Fig. 14",
        reported: "A paracatadioptric camera, the initial image of the ball the mirror image of the desired one: \
                   s draws a straight line through the image centre (the sensor's dead angle, where a real \
                   target is lost); s_p = (rho, theta, s_z) draws a circle around it.",
        runs: Runs::Fixed(&[
            ("s", config!("tro2009/paracatadioptric-s.json")),
            ("s_p", config!("tro2009/paracatadioptric-s_p.json")),
        ]),
        check: |runs| {
            let (s, sp) = (closest_to_axis(&runs[0].1), closest_to_axis(&runs[1].1));
            Check {
                claim: "both converge; the centre's image passes the image centre with s and stays off it with s_p",
                holds: converged(&runs[0].1) && converged(&runs[1].1) && s < 0.05 && sp > 0.5,
                measured: format!("closest approach to the optical axis, relative to the start: s {s:.3}, s_p {sp:.3}"),
            }
        },
        differs: None,
    },
    Case {
        name: "tro2009-cc-target",
        paper: "T-RO 2009 §VI-D1",
        figure: "Figs. 16-17",
        reported: "The CC target from one start: the trajectories with s_n = (o_s / r, theta-u) are shorter than \
                   with s_cc = (r, o_s, zeta), in the image and in Cartesian space; s_n's rotation velocities \
                   decrease exponentially with fewer overshoots in translation.",
        runs: Runs::Fixed(&[
            ("s_cc", config!("tro2009/cc-target-s_cc.json")),
            ("s_n", config!("tro2009/cc-target-s_n.json")),
        ]),
        check: |runs| {
            let (cc, n) = (&runs[0].1.summary, &runs[1].1.summary);
            Check {
                claim: "both converge, s_n along a shorter camera path than s_cc",
                holds: converged(&runs[0].1) && converged(&runs[1].1) && n.path_length < cc.path_length,
                measured: format!("path: s_cc {:.3} m, s_n {:.3} m", cc.path_length, n.path_length),
            }
        },
        differs: Some(
            "Figs. 16-17 are robot experiments with a 9.5 cm ball; this is the same comparison on the simulated \
             camera, from a start chosen here (0.8 m from the ball, 37 deg of rotation).",
        ),
    },
    Case {
        name: "tro2009-special-sphere",
        paper: "T-RO 2009 §VI-D2",
        figure: "Fig. 18",
        reported: "The special sphere with s_n, R^ = 2R and calibration errors of -25% on p_x, +25% on p_y, -47% on \
                   u0 and +20% on v0: the system converges.",
        runs: Runs::Fixed(&[("s_n", config!("tro2009/special-sphere-2R-calibration-errors.json"))]),
        check: |runs| Check {
            claim: "s_n converges with R^ = 2R and the four calibration errors",
            holds: converged(&runs[0].1),
            measured: format!(
                "{} in {} iterations, final |c*t_c| {:.4} m",
                runs[0].1.summary.ending(),
                runs[0].1.summary.iterations,
                runs[0].1.summary.final_translation_error
            ),
        },
        differs: None,
    },
    Case {
        name: "tro2009-s_n-local",
        paper: "T-RO 2009 §V-B",
        figure: "Local stability of s_n",
        reported: "With s_n, the law is locally asymptotically stable for R^ > 0 (a radius error scales the \
                   translation part only).",
        runs: Runs::Sweep(s_n_local_sweep),
        check: |runs| all_converge("s_n converges for R^ = 0.5R..5R from starts near the desired pose")(runs),
        differs: None,
    },
    Case {
        name: "tro2009-table-1",
        paper: "T-RO 2009 §VI-D1",
        figure: "Table I",
        reported: "100 random initial poses, some near the visibility boundary, one desired pose: s_cc succeeds \
                   51 times (the coupling of orientation and translation swings the camera sideways and mark \
                   P1 leaves the image), s_n 100 times; over s_cc's successes the mean camera path is 1.05 m \
                   against 0.56 m for s_n.",
        runs: Runs::Sweep(table_one),
        check: |runs| {
            let gs = groups(runs);
            let (cc, n) = (&gs[0], &gs[1]);
            // Mean paths over the starts where both succeed.
            let half = runs.len() / 2;
            let both: Vec<(f64, f64)> = (0..half)
                .filter(|&i| converged(&runs[i].1) && converged(&runs[half + i].1))
                .map(|i| (runs[i].1.summary.path_length, runs[half + i].1.summary.path_length))
                .collect();
            let mean = |f: fn(&(f64, f64)) -> f64| both.iter().map(f).sum::<f64>() / both.len().max(1) as f64;
            let (p_cc, p_n) = (mean(|p| p.0), mean(|p| p.1));
            Check {
                claim: "s_n succeeds at least as often as s_cc, along a shorter mean path where both succeed",
                holds: n.2 >= cc.2 && p_n < p_cc,
                measured: format!(
                    "successes: s_cc {}/{}, s_n {}/{}; mean path where both succeed ({}): s_cc {p_cc:.3} m, \
                     s_n {p_n:.3} m",
                    cc.2,
                    cc.1,
                    n.2,
                    n.1,
                    both.len()
                ),
            }
        },
        differs: Some(
            "s_cc fails here on 1 start of 100 against 49 in the paper, though its coupling does lengthen the \
             path. Draw regions tried: rotations about the camera centre up to 60 and 120 deg with the target \
             at 1 m, a translation box of +-0.3 m with the target at 0.5 m, and views of the target from other \
             directions up to 90 deg (the protocol kept); with and without velocity saturation: s_cc failed 0 \
             or 1 times in each. The image is bounded and the ball hides marks behind it. The paper gives \
             neither its region, its gain nor its mark length (R/2 here); the gap is not explained by these.",
        ),
    },
];
