//! The papers' simulations, each with what the paper reports and a check of the claims it
//! proves. The configs are the repository's `configs/` files, built into the binary.
//!
//! One file past 500 lines on purpose: it is the table of cases, one entry per figure of the
//! papers, read top to bottom beside them; its functions are the few checks the entries share.

use super::sweeps::{Draw, Rotation, poses};
use super::{readings, table_one};
use servoarena_env::{control::Run, scenario::ServoConfig};
use std::fmt::Write as _;
use std::path::Path;

/// What a case runs.
pub enum Runs {
    /// Configs from `configs/` (label, JSON): each run is reported and plotted.
    Fixed(&'static [(&'static str, &'static str)]),
    /// Configs drawn by a documented, seeded protocol (label, config), kept as summaries (and
    /// each run's first iteration) and reported by `tabulate`.
    Sweep {
        draw: fn() -> Vec<(String, ServoConfig)>,
        tabulate: Tabulate,
    },
}

/// A sweep's section of the report: markdown, and the figures it wrote into the folder it was
/// given (none without one).
pub type Tabulate = fn(&[(String, Run)], Option<&Path>) -> Result<(String, Vec<String>), Box<dyn std::error::Error>>;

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

/// The runs counted per label group: how many converged, and their mean path.
fn counts(runs: &[(String, Run)], _: Option<&Path>) -> Result<(String, Vec<String>), Box<dyn std::error::Error>> {
    let mut md = String::from("| runs | drawn | converged | mean path of the converged (m) |\n|---|---|---|---|\n");
    for (group, n, ok, path) in groups(runs) {
        let _ = writeln!(md, "| {group} | {n} | {ok} | {path:.3} |");
    }
    Ok((md, Vec::new()))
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
        rotation: Rotation::Bounded {
            max_angle: 60f64.to_radians(),
            orbit: false,
        },
        margin: 10.0,
        grazing: None,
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
        rotation: Rotation::Bounded {
            max_angle: 10f64.to_radians(),
            orbit: false,
        },
        margin: 10.0,
        grazing: None,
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

/// The camera centre's distance from the axis of the cylinder of singularities at the start and
/// at the end: the axis is the desired optical axis (c*t_o = (0, 0, 2.35), the points' plane
/// parallel to the image), the radius the circumradius, 0.5 m.
fn from_axis(r: &Run) -> (f64, f64) {
    let d = |t: [f64; 3]| t[0].hypot(t[1]);
    let at = |i: Option<&servoarena_env::control::Iteration>| i.map_or(f64::NAN, |i| d(i.pose.t));
    (at(r.iterations.first()), at(r.iterations.last()))
}

/// s_pp crosses the cylinder (r = 0.5 m) and its image error vanishes far from the desired pose.
fn crosses_to_another_minimum(r: &Run) -> (bool, String) {
    let (start, end) = from_axis(r);
    let s = &r.summary;
    (
        converged(r) && s.final_translation_error > 0.1 && start < 0.5 && end > 0.5,
        format!(
            "s_pp: {} in {} iterations, {:.3} m from the desired pose; from the cylinder's axis {start:.2} m at the \
             start, {end:.2} m at the end",
            s.ending(),
            s.iterations,
            s.final_translation_error
        ),
    )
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
        check: |runs| {
            let mut c = no_translation(runs);
            let (crossed, pp) = crosses_to_another_minimum(&runs[1].1);
            c.claim = "s_sp converges without translating the camera; s_pp crosses the cylinder of singularities \
                       and ends at another global minimum";
            c.holds &= crossed;
            c.measured += &format!("; {pp}");
            c
        },
        differs: Some(
            "It comes out with the points at z = 0.30 m only; with z = 0.15 m (the other reading of P0 = r(0, 1, \
             0.30)) s_pp reaches the desired pose under every gain and saturation tried (case tro2011-readings).",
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
            let sp = &runs[0].1.summary;
            let (crossed, pp) = crosses_to_another_minimum(&runs[1].1);
            Check {
                claim: "s_sp ends at the desired pose; s_pp crosses the cylinder and ends at another global minimum",
                holds: converged(&runs[0].1) && sp.final_translation_error < 0.05 && crossed,
                measured: format!("s_sp {:.3} m from the desired pose; {pp}", sp.final_translation_error),
            }
        },
        differs: Some(
            "cond(L_v) at the start is 293 here against the paper's 'almost 70'; the points' plane at z = 0.15 m \
             or 0 and the inverse pose convention give 264-279, or 27 with the points outside the image. The \
             cause is unknown. s_pp's ending here is fragile: it flips between the desired pose and another \
             minimum with the gain and the saturation under either reading (case tro2011-readings).",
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
            "cond(L_v) at the start is 293 here, the same as without depth errors: T-RO 2011 §III-B shows \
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
             The ordering and the ratio of roughly ten between 0.1R and R are the same. The same question over \
             a hundred starts of the settled task is the depth axis of the Sphere family's robustness envelope \
             (R^ from 0.5R to 2R; docs/benchmarks/envelopes.md).",
        ),
    },
    Case {
        name: "tro2009-radius-sweep",
        paper: "T-RO 2009 §IV-A",
        figure: "Theorem (GAS for R^ > 0)",
        reported: "With s, the classical law is globally asymptotically stable for any R^ > 0 (a modelling error \
                   on the radius only scales the gain), with a perspective or paracatadioptric camera.",
        runs: Runs::Sweep {
            draw: radius_sweep,
            tabulate: counts,
        },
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
             camera, from a start chosen here (0.8 m from the ball, 37 deg of rotation). s_cc's zeta rows are the \
             exact derivative of the theta-u of V V*^-1, [-L_w L_wv, L_w] (T-RO 2011 eqs. (6), (10)-(11)); eq. \
             (26) prints [L_wv, -I], with -I in place of L_w, the value L_w takes at zeta = 0 (the desired \
             pose). No run here uses the printed rows.",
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
        runs: Runs::Sweep {
            draw: s_n_local_sweep,
            tabulate: counts,
        },
        check: |runs| all_converge("s_n converges for R^ = 0.5R..5R from starts near the desired pose")(runs),
        differs: None,
    },
    Case {
        name: "tro2009-table-1",
        paper: "T-RO 2009 §VI-D1",
        figure: "Table I",
        reported: TABLE_ONE,
        runs: Runs::Sweep {
            draw: table_one::uniform,
            tabulate: table_one::tabulate,
        },
        check: |runs| {
            let t = table_one::tally(runs);
            Check {
                claim: "s_cc fails on a substantial share (at least 15%), s_n on almost none (at most 5%), \
                        s_cc's mean path is longer",
                holds: t.cc * 100 <= 85 * t.starts && t.n * 100 >= 95 * t.starts && t.path_cc > t.path_n,
                measured: table_one::measured(&t),
            }
        },
        differs: Some(
            "The paper's region is not given; this draw reads \"randomly chosen initial poses\" as any orientation \
             and a camera anywhere in a +-0.5 m box that sees the target \
             (server/src/reproduce/table_one.rs). s_cc succeeds 73 times against the paper's 51, which lies outside the Wilson interval: \
             a gap whose cause is unknown (the paper's region, share of starts near the boundary, gain and mark \
             length are not given; the law here is unsaturated, lambda = 0.5, the mark R/2). What is measured: \
             s_cc's failures are the starts whose mark frame is turned far (|zeta0| above 90 deg, table above), \
             and every one is the mark P1 going behind the ball's rim, not P1 leaving the image as the paper \
             writes; the ball hides the mark before the image border is reached.",
        ),
    },
    Case {
        name: "tro2009-table-1-orbit",
        paper: "T-RO 2009 §VI-D1",
        figure: "Table I, a narrower draw",
        reported: TABLE_ONE,
        runs: Runs::Sweep {
            draw: table_one::orbit,
            tabulate: table_one::tabulate,
        },
        check: |runs| {
            let t = table_one::tally(runs);
            Check {
                claim: "s_n succeeds at least as often as s_cc, s_cc's mean path is longer",
                holds: t.n >= t.cc && t.path_cc > t.path_n,
                measured: table_one::measured(&t),
            }
        },
        differs: Some(
            "A draw that rotates the camera about the ball (up to 90 deg) barely turns the mark frame: the median \
             |zeta0| is 25 deg and one start in 100 exceeds 90 deg, so s_cc fails once. This is why this draw \
             cannot give the paper's count; tro2009-table-1 draws any orientation.",
        ),
    },
    Case {
        name: "tro2011-readings",
        paper: "T-RO 2011 §IV-A",
        figure: "Figs. 5-10, their settings",
        reported: "The paper gives the points as P0 = r(0, 1, 0.30) with r = 0.5 m, and neither its gain nor \
                   whether the velocities were bounded.",
        runs: Runs::Sweep {
            draw: readings::scan,
            tabulate: readings::tabulate,
        },
        check: |runs| {
            let sp = readings::count(runs, None, None, "s_sp", 'D');
            let total = runs.len() / 2;
            let large = |z| readings::count(runs, Some("large-rotation"), Some(z), "s_pp", 'M');
            let configs = (0.3, 0.1, false);
            let both = readings::reproducing(runs);
            Check {
                claim: "s_sp reaches the desired pose under every reading, gain and saturation; s_pp ends at another \
                        minimum in the large-rotation case only with z = 0.30 m, and in both Figs. 6 and 9 under \
                        the configs' setting (z = 0.30 m, λ = 0.1, unsaturated)",
                holds: sp == total && large(0.15) == 0 && large(0.3) > 0 && both.contains(&configs),
                measured: format!(
                    "s_sp at the desired pose in {sp}/{total} runs; s_pp at another minimum in the large-rotation \
                     case in {}/10 settings with z = 0.15, {}/10 with z = 0.30; both figures under {} of 20 \
                     settings",
                    large(0.15),
                    large(0.3),
                    both.len()
                ),
            }
        },
        differs: None,
    },
];

const TABLE_ONE: &str = "100 random initial poses, some near the visibility boundary, one desired pose: s_cc succeeds \
                         51 times (the coupling of orientation and translation swings the camera sideways and mark \
                         P1 leaves the image), s_n 100 times; over s_cc's successes the mean camera path is 1.05 m \
                         against 0.56 m for s_n.";
