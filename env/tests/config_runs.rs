//! Every shipped config's run (`servoarena simulate` on each file of `configs/`), pinned by one
//! digest of every number it records: the papers' cases are the reference a refactoring of the
//! episode loop must leave bit for bit as it is.

use servoarena_env::{
    control::{DIVERGED, Summary, simulate},
    episode::Reason,
    scenario::{Fnv1a, ServoConfig},
};
use std::path::PathBuf;

/// The digests of the runs' trajectories (every number but the image coordinates) and of their
/// images.
const PINNED: (&str, &str) = ("2f086dd863cea7e1", "50a8b3baa8c75937");

fn configs() -> Vec<PathBuf> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../configs");
    let mut paths: Vec<PathBuf> = ["tro2009", "tro2011"]
        .iter()
        .flat_map(|d| std::fs::read_dir(root.join(d)).unwrap())
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    paths.sort();
    paths
}

/// How the run ended, in the words these digests were first pinned with.
fn outcome(s: &Summary) -> &'static str {
    match (&s.reason, s.law_error.as_deref()) {
        (Some(Reason::Success), _) => "converged",
        (Some(Reason::TimeLimit), _) => "max_iterations",
        (Some(Reason::TargetLost(_)), _) => "target_lost",
        (_, Some(DIVERGED)) => "diverged",
        _ => "law_failed",
    }
}

#[test]
fn every_shipped_config_runs_as_pinned() {
    let (mut h, mut images) = (Fnv1a::default(), Fnv1a::default());
    let floats = |h: &mut Fnv1a, xs: &[f64]| xs.iter().for_each(|x| h.write(&x.to_bits().to_le_bytes()));
    let paths = configs();
    assert_eq!(paths.len(), 30);
    for path in &paths {
        let config = ServoConfig::from_json(&std::fs::read_to_string(path).unwrap()).unwrap();
        let run = simulate(&config).unwrap();
        h.write(path.file_name().unwrap().as_encoded_bytes());
        for it in &run.iterations {
            h.write(&(it.k as u64).to_le_bytes());
            floats(&mut h, &it.s);
            floats(&mut h, &it.e);
            floats(
                &mut h,
                &[it.e2, it.saturation, it.lambda, it.cond_l, it.cond_lv.unwrap_or(-1.0)],
            );
            floats(&mut h, &it.v);
            floats(&mut h, &it.pose.t);
            floats(&mut h, &it.pose.tu);
            floats(&mut images, &it.pixels.concat());
        }
        let s = &run.summary;
        h.write(outcome(s).as_bytes());
        h.write(&(s.iterations as u64).to_le_bytes());
        floats(
            &mut h,
            &[
                s.final_e2,
                s.final_translation_error,
                s.final_rotation_error,
                s.path_length,
                s.initial_cond_l,
                s.initial_cond_lv.unwrap_or(-1.0),
                s.max_translation_speed,
            ],
        );
    }
    let got = (format!("{:016x}", h.0), format!("{:016x}", images.0));
    assert_eq!((got.0.as_str(), got.1.as_str()), PINNED);
}
