//! T-RO 2009 §IV-A on the FreeCamera: s = O/R converges for every R^ > 0 (global asymptotic
//! stability), faster for an over-estimated radius, and diverges for R^ < 0.

use servoarena_env::{
    control::{Run, simulate},
    scenario::ServoConfig,
};
use std::path::PathBuf;

fn run(case: &str) -> Run {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../configs/tro2009")
        .join(format!("{case}.json"));
    simulate(&ServoConfig::from_json(&std::fs::read_to_string(path).unwrap()).unwrap()).unwrap()
}

#[test]
fn sphere_converges_for_every_positive_radius_estimate_fastest_when_over_estimated() {
    let [r, big, small] = ["sphere-R", "sphere-10R", "sphere-0.1R"].map(run);
    for x in [&r, &big, &small] {
        assert!(x.summary.converged(), "{}: {:?}", x.summary.name, x.summary.reason);
        // The error never grows: L_s L^_s^+ > 0 for R^ > 0.
        for w in x.iterations.windows(2) {
            assert!(
                w[1].e2 <= w[0].e2 * (1.0 + 1e-12),
                "{}: e2 grew at {}",
                x.summary.name,
                w[0].k
            );
        }
    }
    assert!(
        big.summary.iterations < r.summary.iterations,
        "10R {} vs R {}",
        big.summary.iterations,
        r.summary.iterations
    );
    assert!(
        r.summary.iterations < small.summary.iterations,
        "R {} vs 0.1R {}",
        r.summary.iterations,
        small.summary.iterations
    );
}

#[test]
fn sphere_diverges_for_a_negative_radius_estimate() {
    let neg = run("sphere-minus-R");
    assert!(!neg.summary.converged());
    let first = neg.iterations.first().unwrap().e2;
    assert!(
        neg.summary.final_e2 > 100.0 * first,
        "e2 {first} -> {}",
        neg.summary.final_e2
    );
}
