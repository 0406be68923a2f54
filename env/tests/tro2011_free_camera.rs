//! T-RO 2011 §IV-A on the FreeCamera: the theorems asserted, the rest recorded in
//! target/results/tro2011-iva.json (which law converges where, final pose errors, cond(L_v)).

use servoarena_env::features::{FeatureSet, Orientation};
use servoarena_env::task::{Run, ServoConfig, simulate};
use std::path::PathBuf;

fn run(case: &str) -> Run {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../configs/tro2011")
        .join(format!("{case}.json"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    simulate(&ServoConfig::from_json(&text).unwrap()).unwrap()
}

/// Theorem (eq. (23)): for a pure rotation s_t = s_t*, so v = 0 at every iteration, whatever the
/// depth estimates, and w = lambda xi makes xi decrease geometrically (a geodesic).
fn assert_rotation_only(run: &Run, lambda_dt: f64) {
    assert!(
        run.summary.converged(),
        "{}: {:?}",
        run.summary.name,
        run.summary.reason
    );
    for it in &run.iterations {
        let v = (it.v[0].powi(2) + it.v[1].powi(2) + it.v[2].powi(2)).sqrt();
        assert!(v < 1e-9, "{}: |v| = {v:e} at iteration {}", run.summary.name, it.k);
    }
    for w in run.iterations.windows(2) {
        let ratio = w[1].e2.sqrt() / w[0].e2.sqrt();
        assert!(
            (ratio - (1.0 - lambda_dt)).abs() < 1e-9,
            "{}: |e| ratio {ratio} at {}",
            run.summary.name,
            w[0].k
        );
    }
    assert!(run.summary.final_translation_error < 1e-9);
}

#[test]
fn pure_rotation_s_sp_never_translates_and_s_pp_does() {
    let sp = run("rotation-s_sp");
    assert_rotation_only(&sp, 0.5 * 0.04);
    let pp = run("rotation-s_pp");
    assert!(
        pp.summary.max_translation_speed > 1e-2,
        "s_pp is coupled: it must translate"
    );
    assert!(pp.summary.path_length > 1e-2);
}

#[test]
fn large_rotation_s_sp_is_rotation_only_even_with_depth_errors() {
    assert_rotation_only(&run("large-rotation-s_sp"), 0.02);
    assert_rotation_only(&run("large-rotation-depth-errors-s_sp"), 0.02);
}

#[test]
fn near_the_cylinder_uniform_depth_errors_leave_cond_lv_unchanged() {
    // §III-B: with P^_iz = alpha P_iz, L^ = L / alpha, so cond(L_v) is the same.
    let exact = run("near-cylinder-s_sp").summary.initial_cond_lv.unwrap();
    let scaled = run("near-cylinder-depth-errors-s_sp").summary.initial_cond_lv.unwrap();
    assert!((exact - scaled).abs() < 1e-9 * exact, "{exact} vs {scaled}");
}

#[test]
fn xi_and_xi_prime_give_the_same_control() {
    // §II-B: "the corresponding control laws give exactly the same result".
    for case in ["complex-s_sp", "near-cylinder-s_sp", "translation-s_sp"] {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../configs/tro2011")
            .join(format!("{case}.json"));
        let mut config = ServoConfig::from_json(&std::fs::read_to_string(path).unwrap()).unwrap();
        let a = simulate(&config).unwrap();
        config.feature = FeatureSet::SSp {
            orientation: Orientation::XiPrime,
        };
        let b = simulate(&config).unwrap();
        assert_eq!(a.iterations.len(), b.iterations.len(), "{case}");
        for (x, y) in a.iterations.iter().zip(&b.iterations) {
            let d: f64 = x.v.iter().zip(&y.v).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
            assert!(d < 1e-9, "{case}: commands differ by {d:e} at {}", x.k);
        }
    }
}

#[test]
fn record_every_case() {
    let cases = [
        "rotation",
        "large-rotation",
        "large-rotation-depth-errors",
        "translation",
        "complex",
        "near-cylinder",
        "near-cylinder-depth-errors",
    ];
    let mut rows = vec![];
    for case in cases {
        for feature in ["s_sp", "s_pp"] {
            let r = run(&format!("{case}-{feature}"));
            // Every run ends for a reason and reports finite figures.
            assert!(r.summary.final_e2.is_finite() && r.summary.path_length.is_finite());
            rows.push(serde_json::to_value(&r.summary).unwrap());
        }
    }
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/results");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("tro2011-iva.json"),
        serde_json::to_string_pretty(&rows).unwrap(),
    )
    .unwrap();
}
