//! How fragile T-RO 2011 §IV-A's outcomes are: every case run under both readings of the points'
//! height (P0 = r(0, 1, 0.30): z = 0.30 r = 0.15 m, or z = 0.30 m), a scan of the gain and with
//! and without velocity saturation, for s_sp and s_pp; reported as where each run ends.

use servoarena_env::law::{Gain, Saturation};
use servoarena_env::object::TargetSpec;
use servoarena_env::{control::Run, scenario::ServoConfig};
use std::fmt::Write as _;

type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

macro_rules! pair {
    ($case:literal) => {
        (
            $case,
            include_str!(concat!("../../../configs/tro2011/", $case, "-s_sp.json")),
            include_str!(concat!("../../../configs/tro2011/", $case, "-s_pp.json")),
        )
    };
}

const CASES: [(&str, &str, &str); 7] = [
    pair!("rotation"),
    pair!("large-rotation"),
    pair!("large-rotation-depth-errors"),
    pair!("translation"),
    pair!("complex"),
    pair!("near-cylinder"),
    pair!("near-cylinder-depth-errors"),
];
const HEIGHTS: [f64; 2] = [0.15, 0.30];
const GAINS: [f64; 5] = [0.05, 0.1, 0.2, 0.5, 1.0];

/// Labels `case/z/lambda/saturation/law`; the iteration cap raised so that the smallest gain can
/// converge (||e|| falls by (1 - lambda dt) per iteration).
pub fn scan() -> Vec<(String, ServoConfig)> {
    let mut out = Vec::new();
    for (case, sp, pp) in CASES {
        for z in HEIGHTS {
            for saturated in [true, false] {
                for lambda in GAINS {
                    for (law, json) in [("s_sp", sp), ("s_pp", pp)] {
                        let mut c = ServoConfig::from_json(json).expect("the built-in configs are valid");
                        c.target = TargetSpec::ThreePoints { r: 0.5, z: Some(z) };
                        c.law.gain = Gain::Constant { lambda };
                        c.law.saturation = saturated.then(Saturation::default);
                        c.max_iterations = 20_000;
                        let sat = if saturated { "saturated" } else { "unsaturated" };
                        out.push((format!("{case}/{z}/{lambda}/{sat}/{law}"), c));
                    }
                }
            }
        }
    }
    out
}

/// Where a run ended: D the desired pose, M another minimum (the image error gone, the camera
/// more than 0.1 m or 0.1 rad away), L the target lost, N no convergence.
pub fn ending(r: &Run) -> char {
    let s = &r.summary;
    match (s.converged(), s.ending()) {
        (true, _) if s.final_translation_error < 0.1 && s.final_rotation_error < 0.1 => 'D',
        (true, _) => 'M',
        (false, "target_lost") => 'L',
        _ => 'N',
    }
}

/// The ending of `case` under one setting, for one law.
pub fn find<'a>(
    runs: &'a [(String, Run)],
    case: &str,
    z: f64,
    lambda: f64,
    saturated: bool,
    law: &str,
) -> Option<&'a Run> {
    let sat = if saturated { "saturated" } else { "unsaturated" };
    let label = format!("{case}/{z}/{lambda}/{sat}/{law}");
    runs.iter().find(|(l, _)| *l == label).map(|(_, r)| r)
}

/// The settings (z, lambda, saturated) under which both Fig. 6 and Fig. 9 come out: s_pp ends at
/// another minimum in the large-rotation and near-cylinder cases, s_sp at the desired pose.
pub fn reproducing(runs: &[(String, Run)]) -> Vec<(f64, f64, bool)> {
    let mut out = Vec::new();
    for z in HEIGHTS {
        for saturated in [true, false] {
            for lambda in GAINS {
                let end = |case, law| find(runs, case, z, lambda, saturated, law).map(ending);
                let figure = |case| end(case, "s_pp") == Some('M') && end(case, "s_sp") == Some('D');
                if figure("large-rotation") && figure("near-cylinder") {
                    out.push((z, lambda, saturated));
                }
            }
        }
    }
    out
}

/// A setting in words.
pub fn setting((z, lambda, saturated): (f64, f64, bool)) -> String {
    format!(
        "z = {z}, λ = {lambda}, {}",
        if saturated { "saturated" } else { "unsaturated" }
    )
}

/// How many runs of `law` ended with `code`, among those of `case` and height `z` (any when None).
pub fn count(runs: &[(String, Run)], case: Option<&str>, z: Option<f64>, law: &str, code: char) -> usize {
    runs.iter()
        .filter(|(label, r)| {
            let parts: Vec<&str> = label.split('/').collect();
            case.is_none_or(|c| parts[0] == c)
                && z.is_none_or(|z| parts[1] == z.to_string())
                && parts[4] == law
                && ending(r) == code
        })
        .count()
}

/// One table per case: rows the height and saturation, columns the gain, cells s_sp / s_pp.
pub fn tabulate(runs: &[(String, Run)], _: Option<&std::path::Path>) -> Result<(String, Vec<String>)> {
    let mut md = String::from(
        "Each cell: where s_sp / s_pp ended. D: the desired pose; M: another minimum (image error \
         below the threshold, the camera more than 0.1 m or 0.1 rad from the desired pose); L: the \
         target lost (a point left the 640 x 480 image); N: no convergence in 20,000 iterations.\n",
    );
    for (case, ..) in CASES {
        let _ = write!(md, "\n**{case}**\n\n| z (m) | saturation |");
        for l in GAINS {
            let _ = write!(md, " λ = {l} |");
        }
        md.push_str("\n|---|---|");
        md.push_str(&"---|".repeat(GAINS.len()));
        md.push('\n');
        for z in HEIGHTS {
            for saturated in [true, false] {
                let _ = write!(md, "| {z} | {} |", if saturated { "1 m/s, 90°/s" } else { "none" });
                for lambda in GAINS {
                    let cell = |law| find(runs, case, z, lambda, saturated, law).map_or('?', ending);
                    let _ = write!(md, " {} / {} |", cell("s_sp"), cell("s_pp"));
                }
                md.push('\n');
            }
        }
    }
    let both: Vec<String> = reproducing(runs).into_iter().map(setting).collect();
    let _ = writeln!(
        md,
        "\nSettings under which both Fig. 6 and Fig. 9 come out (s_pp at another minimum in the \
         large-rotation and near-cylinder cases, s_sp at the desired pose): {}.",
        if both.is_empty() {
            "none".to_string()
        } else {
            both.join("; ")
        }
    );
    Ok((md, Vec::new()))
}
