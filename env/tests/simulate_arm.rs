//! A servo config run on the kinematic arm (`"arm": {}`) follows the free-flying camera: the arm
//! maps the law's camera twists to joint velocities and tracks them, so the two trajectories agree
//! to within the damped least squares' and the IK start's small errors.

use servoarena_env::{control::simulate, episode::Reason, scenario::ServoConfig};

fn config(name: &str) -> ServoConfig {
    let path = format!("{}/../configs/tro2011/{name}.json", env!("CARGO_MANIFEST_DIR"));
    ServoConfig::from_json(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn a_config_on_the_kinematic_arm_follows_the_free_camera() {
    for name in [
        "arm-rotation",
        "arm-translation",
        "arm-optical-axis",
        "arm-rotation-translation",
        "arm-fish-eye",
    ] {
        let on_arm = config(name);
        assert!(on_arm.arm.is_some());
        let free = ServoConfig {
            arm: None,
            ..on_arm.clone()
        };
        let (a, f) = (simulate(&on_arm).unwrap(), simulate(&free).unwrap());
        assert_eq!(
            (&a.summary.reason, &f.summary.reason),
            (&Some(Reason::Success), &Some(Reason::Success)),
            "{name}"
        );
        let (na, nf) = (a.summary.iterations as f64, f.summary.iterations as f64);
        assert!((na - nf).abs() <= 0.05 * nf + 2.0, "{name}: {na} vs {nf} iterations");
        let gap = a
            .iterations
            .iter()
            .zip(&f.iterations)
            .map(|(x, y)| (0..3).map(|i| (x.pose.t[i] - y.pose.t[i]).powi(2)).sum::<f64>().sqrt())
            .fold(0.0, f64::max);
        assert!(
            gap < 0.005,
            "{name}: the arm's camera strays {gap} m from the free camera's"
        );
    }
}
