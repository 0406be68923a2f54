//! The papers' simulations, each with what the paper reports and a check of the claims it
//! proves. The configs are the repository's `configs/` files, built into the binary.

use servoarena_env::task::Run;

/// One simulation case: runs of one or more feature sets from the same start.
pub struct Case {
    pub name: &'static str,
    /// Paper and section, e.g. "T-RO 2011 §IV-A".
    pub paper: &'static str,
    pub figure: &'static str,
    /// What the paper reports, in our words.
    pub reported: &'static str,
    /// (label, config JSON).
    pub runs: &'static [(&'static str, &'static str)],
    /// Checks a claim the paper proves or shows; `Err` says what failed.
    pub check: fn(&[Run]) -> Check,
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
    matches!(r.summary.outcome, servoarena_env::task::Outcome::Converged)
}

/// s_sp makes no translation for a pure rotation (T-RO 2011 §III: v = 0 when s_t = s_t*).
fn no_translation(runs: &[Run]) -> Check {
    let sp = &runs[0].summary;
    Check {
        claim: "s_sp converges without translating the camera (v = 0 at every iteration)",
        holds: converged(&runs[0]) && sp.max_translation_speed < 1e-9,
        measured: format!(
            "s_sp: {:?} in {} iterations, max ‖v‖ = {:.1e} m/s",
            sp.outcome, sp.iterations, sp.max_translation_speed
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
        runs: &[
            ("s_sp", config!("tro2011/rotation-s_sp.json")),
            ("s_pp", config!("tro2011/rotation-s_pp.json")),
        ],
        check: |runs| {
            let mut c = no_translation(runs);
            let pp = &runs[1].summary;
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
        runs: &[
            ("s_sp", config!("tro2011/large-rotation-s_sp.json")),
            ("s_pp", config!("tro2011/large-rotation-s_pp.json")),
        ],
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
        runs: &[
            ("s_sp", config!("tro2011/large-rotation-depth-errors-s_sp.json")),
            ("s_pp", config!("tro2011/large-rotation-depth-errors-s_pp.json")),
        ],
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
        runs: &[
            ("s_sp", config!("tro2011/translation-s_sp.json")),
            ("s_pp", config!("tro2011/translation-s_pp.json")),
        ],
        check: |runs| {
            let (sp, pp) = (&runs[0].summary, &runs[1].summary);
            let straight = (0.21f64.powi(2) + 0.31f64.powi(2) + 0.5f64.powi(2)).sqrt();
            Check {
                claim: "both converge, and s_sp's camera path is within 10% of the straight line",
                holds: converged(&runs[0]) && converged(&runs[1]) && sp.path_length < 1.1 * straight,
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
        runs: &[
            ("s_sp", config!("tro2011/complex-s_sp.json")),
            ("s_pp", config!("tro2011/complex-s_pp.json")),
        ],
        check: |runs| {
            let (sp, pp) = (&runs[0].summary, &runs[1].summary);
            Check {
                claim: "both converge, s_sp along a shorter camera path than s_pp",
                holds: converged(&runs[0]) && converged(&runs[1]) && sp.path_length < pp.path_length,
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
        runs: &[
            ("s_sp", config!("tro2011/near-cylinder-s_sp.json")),
            ("s_pp", config!("tro2011/near-cylinder-s_pp.json")),
        ],
        check: |runs| {
            let (sp, pp) = (&runs[0].summary, &runs[1].summary);
            Check {
                claim: "s_sp ends at the desired pose, s_pp at another global minimum (far from it)",
                holds: converged(&runs[0]) && sp.final_translation_error < 0.05 && pp.final_translation_error > 0.1,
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
        runs: &[("s_sp", config!("tro2011/near-cylinder-depth-errors-s_sp.json"))],
        check: |runs| {
            let sp = &runs[0].summary;
            Check {
                claim: "s_sp converges with the depths underestimated by half",
                holds: converged(&runs[0]),
                measured: format!(
                    "{:?} in {} iterations, cond(L_v) at the start {:.0}",
                    sp.outcome,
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
];
