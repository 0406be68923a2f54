//! T-RO 2011 §IV-A on the FreeCamera: the theorems asserted, the rest recorded in
//! target/results/tro2011-iva.json (which law converges where, final pose errors, cond(L_v)).

use servoarena_env::features::{FeatureSet, Orientation};
use servoarena_env::object::TargetSpec;
use servoarena_env::{
    control::{Run, simulate},
    scenario::ServoConfig,
};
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
    assert_rotation_only(&sp, 0.1 * 0.04);
    let pp = run("rotation-s_pp");
    assert!(
        pp.summary.max_translation_speed > 1e-2,
        "s_pp is coupled: it must translate"
    );
    assert!(pp.summary.path_length > 1e-2);
}

#[test]
fn large_rotation_s_sp_is_rotation_only_even_with_depth_errors() {
    assert_rotation_only(&run("large-rotation-s_sp"), 0.1 * 0.04);
    assert_rotation_only(&run("large-rotation-depth-errors-s_sp"), 0.1 * 0.04);
}

/// Distance of the camera centre from the cylinder's axis (the desired optical axis; radius 0.5 m).
fn from_axis(t: [f64; 3]) -> f64 {
    t[0].hypot(t[1])
}

#[test]
fn large_rotation_s_pp_crosses_the_cylinder_to_another_minimum_only_with_the_points_at_0_30() {
    // Fig. 6(a): with the points at z = 0.30 m s_pp's coupling translates the camera out of the
    // cylinder, where the image error vanishes far from the desired pose; s_sp only rotates.
    let pp = run("large-rotation-s_pp");
    let end = pp.iterations.last().unwrap().pose.t;
    assert!(pp.summary.converged());
    assert!(
        from_axis(pp.iterations[0].pose.t) < 0.5 && from_axis(end) > 0.5,
        "ends at {end:?}"
    );
    assert!(pp.summary.final_translation_error > 0.5);
    assert_rotation_only(&run("large-rotation-s_sp"), 0.1 * 0.04);
    // The other reading of P0 = r(0, 1, 0.30), z = 0.15 m: s_pp reaches the desired pose.
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../configs/tro2011/large-rotation-s_pp.json");
    let mut config = ServoConfig::from_json(&std::fs::read_to_string(path).unwrap()).unwrap();
    config.target = TargetSpec::ThreePoints { r: 0.5, z: Some(0.15) };
    let low = simulate(&config).unwrap().summary;
    assert!(low.converged() && low.final_translation_error < 0.05, "{low:?}");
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

/// What each §IV-A case gives, as docs/core-results.md lists it: (case, iterations to
/// convergence, final |c*t_c| (m), final angle of c*R_c (rad), path length (m)), the figures
/// rounded to 3 decimals there. Every case converges in the image; large-rotation-s_pp and the
/// near-cylinder s_pp runs do so at another global minimum, 0.97 m from the desired pose, which
/// is the point of those cases (Figs. 6 and 9).
const EXPECTED: [(&str, usize, f64, f64, f64); 14] = [
    ("rotation-s_sp", 1104, 0.000, 0.010, 0.000),
    ("rotation-s_pp", 991, 0.016, 0.015, 0.498),
    ("large-rotation-s_sp", 1022, 0.000, 0.010, 0.000),
    ("large-rotation-s_pp", 1063, 0.969, 0.361, 1.407),
    ("large-rotation-depth-errors-s_sp", 1022, 0.000, 0.010, 0.000),
    ("large-rotation-depth-errors-s_pp", 1083, 0.035, 0.018, 0.052),
    ("translation-s_sp", 681, 0.034, 0.003, 0.606),
    ("translation-s_pp", 763, 0.025, 0.000, 0.600),
    ("complex-s_sp", 909, 0.014, 0.011, 0.603),
    ("complex-s_pp", 909, 0.017, 0.009, 0.829),
    ("near-cylinder-s_sp", 1002, 0.009, 0.010, 0.717),
    ("near-cylinder-s_pp", 875, 0.974, 0.372, 1.587),
    ("near-cylinder-depth-errors-s_sp", 1316, 0.037, 0.003, 0.688),
    ("near-cylinder-depth-errors-s_pp", 1735, 0.975, 0.373, 1.310),
];

/// Every case of configs/tro2011 that §IV-A runs ends as docs/core-results.md says, and the
/// summaries are recorded in target/results/tro2011-iva.json.
#[test]
fn every_case_ends_as_the_core_results_list_and_is_recorded() {
    let mut rows = vec![];
    for (case, iterations, t, theta, path) in EXPECTED {
        let r = run(case);
        let s = &r.summary;
        assert!(s.converged(), "{case}: {:?} {:?}", s.reason, s.law_error);
        assert!(s.final_e2 < 1e-4, "{case}: ||e||^2 = {:e}", s.final_e2);
        assert_eq!(s.iterations, iterations, "{case}: iterations");
        for (what, got, want) in [
            ("final |t|", s.final_translation_error, t),
            ("final angle", s.final_rotation_error, theta),
            ("path length", s.path_length, path),
        ] {
            assert!(
                (got - want).abs() <= 5e-4 + 1e-12,
                "{case}: {what} {got:.4}, listed {want:.3}"
            );
        }
        rows.push(serde_json::to_value(s).unwrap());
    }
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/results");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("tro2011-iva.json"),
        serde_json::to_string_pretty(&rows).unwrap(),
    )
    .unwrap();
}
