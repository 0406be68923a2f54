//! T-RO 2009 Table I: s_cc against s_n from 100 random starts of the CC target's camera, under
//! two draws. The paper says only "randomly chosen initial poses, some near the visibility
//! boundaries"; `uniform` reads that as any orientation and any position in a box where the
//! target is seen, `orbit` (the narrower draw) as views of the target from other directions.
//! Reported with Wilson intervals, by the start's mark rotation |zeta0|, and with the failures'
//! reasons.

use super::sweeps::{Draw, Rotation, poses};
use crate::plot;
use servoarena_env::eval::wilson;
use servoarena_env::features::{FeatureSet, Marks};
use servoarena_env::geometry::PoseVector;
use servoarena_env::{control::Run, scenario::ServoConfig};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

/// Starts with the target well inside the image, then starts near the visibility boundary.
const INSIDE: usize = 80;
const NEAR: usize = 20;

/// The paper's Table I: successes of s_cc and s_n out of 100, mean paths (m) over s_cc's successes.
const PAPER: (usize, usize, f64, f64) = (51, 100, 1.05, 0.56);

/// Upper edges of the |zeta0| bins (deg).
const BINS: [f64; 6] = [30.0, 60.0, 90.0, 120.0, 150.0, 180.0];

fn base() -> ServoConfig {
    ServoConfig::from_json(include_str!("../../../configs/tro2009/cc-target-s_cc.json"))
        .expect("the built-in configs are valid")
}

/// Each start run with s_cc and with s_n (labels `s_cc/inside/i`, `s_n/near/i`, ...), the law
/// unsaturated; the first `inside` starts are well inside the image.
fn both_laws(starts: Vec<PoseVector>, inside: usize) -> Vec<(String, ServoConfig)> {
    let cc = base();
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
            let region = if i < inside { "inside" } else { "near" };
            out.push((format!("{name}/{region}/{i}"), c));
        }
    }
    out
}

/// Any orientation (uniform over SO(3), any roll about the line of sight) and a camera centre
/// uniform in a +-0.5 m box around the desired one, the ball 1 m ahead of it; kept when the ball
/// and both marks are seen. 80 starts with the target 20 px inside the image and the mark P1 less
/// than 70 deg from face-on, 20 near the boundary (closer to the border, or P1 seen 70 deg or
/// more from face-on, about to go behind the rim); seed 2009.
pub fn uniform() -> Vec<(String, ServoConfig)> {
    uniform_draw(INSIDE, NEAR)
}

fn uniform_draw(inside: usize, near: usize) -> Vec<(String, ServoConfig)> {
    let draw = Draw {
        translation: [0.5; 3],
        rotation: Rotation::Uniform,
        margin: 20.0,
        grazing: Some(70f64.to_radians()),
    };
    both_laws(poses(&base(), &draw, 2009, inside, near), inside)
}

/// Rotations about the ball's centre by up to 90 deg about a uniform axis plus a +-0.3 m
/// translation: the mark frame turns little (the median |zeta0| is far below 90 deg). 80 starts
/// 20 px inside the image, 20 closer to its border; seed 20091.
pub fn orbit() -> Vec<(String, ServoConfig)> {
    let draw = Draw {
        translation: [0.3; 3],
        rotation: Rotation::Bounded {
            max_angle: 90f64.to_radians(),
            orbit: true,
        },
        margin: 20.0,
        grazing: None,
    };
    both_laws(poses(&base(), &draw, 20091, INSIDE, NEAR), INSIDE)
}

/// One start: |zeta0| (deg), whether it is near the visibility boundary, and each law's run.
struct Start<'a> {
    zeta0: f64,
    near: bool,
    cc: &'a Run,
    n: &'a Run,
}

/// The runs paired by start; |zeta0| is the angle of V0 V*^-1, the norm of s_cc's zeta at the
/// start (T-RO 2009 eq. (25); zeta* = 0).
fn starts(runs: &[(String, Run)]) -> Vec<Start<'_>> {
    let half = runs.len() / 2;
    (0..half)
        .map(|i| {
            let cc = &runs[i].1;
            let zeta = cc
                .iterations
                .first()
                .map_or(f64::NAN, |it| it.s[4..7].iter().map(|x| x * x).sum::<f64>().sqrt());
            Start {
                zeta0: zeta.to_degrees(),
                near: runs[i].0.contains("/near/"),
                cc,
                n: &runs[half + i].1,
            }
        })
        .collect()
}

fn mean(xs: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = xs.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    if n == 0 { f64::NAN } else { sum / n as f64 }
}

/// What Table I measures, for the check and the report.
pub struct Tally {
    pub starts: usize,
    pub cc: usize,
    pub n: usize,
    /// The starts near the visibility boundary, and each law's successes among them.
    pub near: usize,
    pub near_cc: usize,
    pub near_n: usize,
    /// Mean path over s_cc's successes, for each law (the paper's row).
    pub path_cc: f64,
    pub path_n: f64,
}

pub fn tally(runs: &[(String, Run)]) -> Tally {
    let s = starts(runs);
    let ok_cc: Vec<&Start> = s.iter().filter(|x| x.cc.summary.converged()).collect();
    Tally {
        starts: s.len(),
        cc: ok_cc.len(),
        n: s.iter().filter(|x| x.n.summary.converged()).count(),
        near: s.iter().filter(|x| x.near).count(),
        near_cc: s.iter().filter(|x| x.near && x.cc.summary.converged()).count(),
        near_n: s.iter().filter(|x| x.near && x.n.summary.converged()).count(),
        path_cc: mean(ok_cc.iter().map(|x| x.cc.summary.path_length)),
        path_n: mean(
            ok_cc
                .iter()
                .filter(|x| x.n.summary.converged())
                .map(|x| x.n.summary.path_length),
        ),
    }
}

/// The tally in a line, for the check.
pub fn measured(t: &Tally) -> String {
    format!(
        "successes: s_cc {}, s_n {}; mean path over s_cc's successes: s_cc {:.3} m, s_n {:.3} m",
        with_interval(t.cc, t.starts),
        with_interval(t.n, t.starts),
        t.path_cc,
        t.path_n
    )
}

fn with_interval(k: usize, n: usize) -> String {
    let w = wilson(k, n);
    format!("{k}/{n} [{:.2}, {:.2}]", w.low, w.high)
}

/// The report's section: the counts beside the paper's, success by |zeta0| (a table and, with
/// `figures`, a bar chart written there), and why the failures failed.
pub fn tabulate(runs: &[(String, Run)], figures: Option<&Path>) -> Result<(String, Vec<String>)> {
    let t = tally(runs);
    let s = starts(runs);
    let mut md = String::new();
    let _ = writeln!(
        md,
        "| | s_cc | s_n |\n|---|---|---|\n\
         | successes [Wilson 95%] | {} | {} |\n\
         | of which near the visibility boundary | {}/{} | {}/{} |\n\
         | paper | {}/100 | {}/100 |\n\
         | mean path over s_cc's successes (m) | {:.3} | {:.3} |\n\
         | paper (m) | {:.2} | {:.2} |\n",
        with_interval(t.cc, t.starts),
        with_interval(t.n, t.starts),
        t.near_cc,
        t.near,
        t.near_n,
        t.near,
        PAPER.0,
        PAPER.1,
        t.path_cc,
        t.path_n,
        PAPER.2,
        PAPER.3
    );
    md.push_str("| \\|zeta0\\| (deg) | starts | s_cc successes | s_n successes |\n|---|---|---|---|\n");
    let mut rates = (Vec::new(), Vec::new());
    let mut labels = Vec::new();
    let mut lo = 0.0;
    for hi in BINS {
        // The last bin is closed: a half-turn (180 deg) belongs to it.
        let last = hi == BINS[BINS.len() - 1];
        let bin: Vec<&Start> = s.iter().filter(|x| x.zeta0 >= lo && (x.zeta0 < hi || last)).collect();
        let (cc, n) = (
            bin.iter().filter(|x| x.cc.summary.converged()).count(),
            bin.iter().filter(|x| x.n.summary.converged()).count(),
        );
        let _ = writeln!(md, "| {lo:.0}-{hi:.0} | {} | {cc} | {n} |", bin.len());
        let rate = |k: usize| {
            if bin.is_empty() {
                0.0
            } else {
                k as f64 / bin.len() as f64
            }
        };
        rates.0.push(rate(cc));
        rates.1.push(rate(n));
        labels.push(format!("{lo:.0}-{hi:.0} ({})", bin.len()));
        lo = hi;
    }
    let mut zetas: Vec<f64> = s.iter().map(|x| x.zeta0).collect();
    zetas.sort_by(f64::total_cmp);
    let _ = writeln!(
        md,
        "\nMedian |zeta0| {:.0} deg; starts above 90 deg: {}.\n",
        zetas.get(zetas.len() / 2).copied().unwrap_or(f64::NAN),
        zetas.iter().filter(|z| **z > 90.0).count()
    );
    let mut reasons: BTreeMap<(String, String), usize> = BTreeMap::new();
    for (label, r) in runs {
        if !r.summary.converged() {
            let law = label.split('/').next().unwrap_or("").to_string();
            let why = match (&r.summary.reason, &r.summary.law_error) {
                (Some(reason), _) => match reason.detail() {
                    Some(d) => format!("{}: {d}", reason.code()),
                    None => reason.code().to_string(),
                },
                (None, Some(e)) => format!("law_failed: {e}"),
                (None, None) => "law_failed".to_string(),
            };
            *reasons.entry((law, why)).or_default() += 1;
        }
    }
    md.push_str("| failures | reason | starts |\n|---|---|---|\n");
    if reasons.is_empty() {
        md.push_str("| — | none | 0 |\n");
    }
    for ((law, why), k) in &reasons {
        let _ = writeln!(md, "| {law} | {why} | {k} |");
    }
    let mut names = Vec::new();
    if let Some(dir) = figures {
        let png = plot::bars(
            "Table I: success rate by the start's mark rotation |zeta0| (deg; starts)",
            "success rate",
            &labels,
            &[("s_cc".to_string(), rates.0), ("s_n".to_string(), rates.1)],
        )?;
        std::fs::write(dir.join("success-by-zeta0.png"), png)?;
        names.push("success-by-zeta0.png".to_string());
    }
    Ok((md, names))
}

#[cfg(test)]
mod tests {
    use super::*;
    use servoarena_env::control::simulate;

    #[test]
    fn a_reduced_table_one_fails_s_cc_where_the_marks_turn_far_and_s_n_nowhere() {
        let runs: Vec<(String, Run)> = uniform_draw(40, 10)
            .into_iter()
            .map(|(label, c)| (label, simulate(&c).unwrap()))
            .collect();
        let t = tally(&runs);
        assert_eq!((t.starts, t.near), (50, 10));
        // The paper's claim: s_cc fails on a substantial share, s_n (almost) never, and s_cc's
        // coupling lengthens the path.
        assert!(t.cc <= 42 && t.n >= 48, "s_cc {}/50, s_n {}/50", t.cc, t.n);
        assert!(t.path_cc > 1.5 * t.path_n, "{} vs {}", t.path_cc, t.path_n);
        // Its failures: the mark frame turned far, P1 lost behind the ball's rim.
        for x in starts(&runs).iter().filter(|x| !x.cc.summary.converged()) {
            assert!(x.zeta0 > 60.0, "|zeta0| {}", x.zeta0);
            assert_eq!(x.cc.summary.ending(), "target_lost");
        }
    }
}
