//! `servoarena-bench bench`: ns per feature + L evaluation and per FreeCamera env step under the law,
//! for every feature set. Figures are printed, never asserted: speed is measured here, not by
//! timed tests. `scripts/bench.sh` writes them, with the machine and the commit, to
//! docs/benchmarks/bench.md.

use servoarena_env::camera::View;
use servoarena_env::{
    control::{Event, LawController, drive},
    episode::{Env, ResetOptions},
    scenario::ServoConfig,
};
use std::hint::black_box;
use std::time::Instant;

/// One case per feature set, on its natural target, as a servo config.
fn cases() -> Vec<(&'static str, String)> {
    let three = r#""target": {"kind": "three_points"}, "desired": {"t": [0, 0, 2.35], "tu": [0, 0, 0]}, "initial": {"t": [0.05, -0.03, -0.1], "tu": [0.05, -0.04, 0.1]}"#;
    let four = r#""target": {"kind": "four_points"}, "desired": {"t": [0, 0, 0.75], "tu": [0, 0, 0]}, "initial": {"t": [0.02, -0.01, -0.05], "tu": [0.05, -0.04, 0.1]}"#;
    let ball = |kind: &str| {
        format!(
            r#""target": {{"kind": "{kind}", "radius": 0.1}}, "desired": {{"t": [0, 0, 0.8], "tu": [0, 0, 0]}}, "initial": {{"t": [0.02, -0.01, -0.03], "tu": [0.03, -0.02, 0.05]}}"#
        )
    };
    let special = ball("special_sphere");
    let cc = ball("cc_target");
    let off_axis = r#""target": {"kind": "sphere", "radius": 0.1}, "desired": {"t": [0.2, 0.12, 1.0], "tu": [0, 0, 0]}, "initial": {"t": [0.02, -0.01, -0.03], "tu": [0.03, -0.02, 0.05]}"#;
    let c = |feature: &str, solver: &str, rest: &str| {
        format!(r#"{{"feature": {feature}, "law": {{"solver": "{solver}"}}, {rest}}}"#)
    };
    vec![
        (
            "s_sp (eq. 20 closed form)",
            c(r#"{"kind": "s_sp"}"#, "block_triangular", three),
        ),
        (
            "s_sp (pseudo-inverse)",
            c(r#"{"kind": "s_sp"}"#, "pseudo_inverse", three),
        ),
        ("s_pp, 3 points", c(r#"{"kind": "s_pp"}"#, "pseudo_inverse", three)),
        ("s_pp, 4 points", c(r#"{"kind": "s_pp"}"#, "pseudo_inverse", four)),
        ("pbvs", c(r#"{"kind": "pbvs"}"#, "pseudo_inverse", four)),
        (
            "pbvs_pnp, 4 points",
            c(r#"{"kind": "pbvs_pnp"}"#, "pseudo_inverse", four),
        ),
        ("s (sphere)", c(r#"{"kind": "s"}"#, "pseudo_inverse", &ball("sphere"))),
        ("s_p (sphere)", c(r#"{"kind": "s_p"}"#, "pseudo_inverse", off_axis)),
        (
            "s_n (special sphere)",
            c(r#"{"kind": "s_n", "marks": "surface"}"#, "pseudo_inverse", &special),
        ),
        (
            "s_n_st (special sphere)",
            c(r#"{"kind": "s_n_st", "marks": "surface"}"#, "pseudo_inverse", &special),
        ),
        ("s_cc (CC target)", c(r#"{"kind": "s_cc"}"#, "pseudo_inverse", &cc)),
    ]
}

/// Mean ns per step of `episode` (which runs one and counts its steps), over episodes until at
/// least `n` steps, best of three rounds.
fn time_steps(
    n: usize,
    mut episode: impl FnMut() -> Result<usize, Box<dyn std::error::Error>>,
) -> Result<f64, Box<dyn std::error::Error>> {
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let t = Instant::now();
        let mut steps = 0;
        while steps < n {
            steps += black_box(episode()?);
        }
        best = best.min(t.elapsed().as_nanos() as f64 / steps as f64);
    }
    Ok(best)
}

/// Mean ns of `f` over `n` calls, best of three rounds.
fn time(n: usize, mut f: impl FnMut()) -> f64 {
    (0..3)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..n {
                f();
            }
            t.elapsed().as_nanos() as f64 / n as f64
        })
        .fold(f64::INFINITY, f64::min)
}

pub fn run(iterations: usize) -> Result<(), Box<dyn std::error::Error>> {
    println!("{:<28} {:>16} {:>16}", "feature set", "measure s,L ns", "law step ns");
    for (label, json) in cases() {
        let config = ServoConfig::from_json(&json)?;
        let target = config.target();
        let feature = config.feature(&target);
        let cam = config.camera;
        let reference = View::capture(&cam, &cam, &config.desired_pose(), &target)?;
        let pose = config.initial_pose();
        let view = View::capture(&cam, &cam, &pose, &target)?;
        let law = config.law(&target)?;
        let est = law.estimates(&target.depths(&pose));
        let measure = time(iterations, || {
            black_box(feature.measure(black_box(&view), &reference, &est).ok());
        });
        // A full step of the case's env under its law (image formation, features, L, law,
        // saturation, exp-map integration) through the one episode loop, episode after episode
        // from the case's start; the resets are timed too, spread over the episodes' steps.
        let mut env = Env::new(config.spec())?;
        let mut controller = LawController::new(config.feature.clone(), config.law.clone());
        let start = ResetOptions {
            initial: Some(config.initial),
            ..Default::default()
        };
        let step = time_steps(iterations, || {
            let mut steps = 0;
            let end = drive(&mut env, &mut controller, 0, &start, |_, event| {
                if let Event::Step(..) = event {
                    steps += 1;
                }
            })?;
            match end.controller_error {
                Some(e) => Err(format!("{label}: the law failed: {e}; a failing step is not a timing").into()),
                None if steps == 0 => Err(format!("{label}: an episode of no steps").into()),
                None => Ok(steps),
            }
        })?;
        if feature.measure(&view, &reference, &est).is_err() {
            return Err(format!("{label}: the feature cannot be measured; a failure is not a timing").into());
        }
        println!("{label:<28} {measure:>16.0} {step:>16.0}");
    }
    Ok(())
}
