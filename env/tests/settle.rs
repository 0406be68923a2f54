//! v2's settled success: a controller that touches the goal and leaves succeeds at v1 and fails
//! at v2 on the same starts; one that stays succeeds; the dwell counts control periods exactly on
//! each plant's dt, judged here from the true pose independently of the env; the report and the
//! reward say what happened.

use nalgebra::{Point3, Vector3};
use servoarena_env::control::{Controller, LawController, Task};
use servoarena_env::episode::{Env, Reason, ResetOptions, Step};
use servoarena_env::scenario::{SettleSpec, fixes_orientation, make_spec};

fn env(id: &str) -> Env {
    Env::new(make_spec(id).unwrap()).unwrap()
}

/// The true error (position m, rotation rad or 0 on the plain ball), computed here from the
/// env's public poses: what v2 says it judges.
fn true_error(e: &Env) -> (f64, f64) {
    let (w_t_c, w_t_d) = (e.camera_pose().unwrap(), e.desired_camera_pose());
    if fixes_orientation(&e.spec().target) {
        let d = w_t_d.inverse() * w_t_c;
        return (d.translation.vector.norm(), d.rotation.angle());
    }
    let centre = e.target_pose().unwrap() * Point3::from(Vector3::from(e.target().ball.as_ref().unwrap().centre));
    let here = w_t_c.inverse_transform_point(&centre);
    let there = w_t_d.inverse_transform_point(&centre);
    ((here - there).norm(), 0.0)
}

fn within(e: &Env, (p, r): (f64, f64)) -> bool {
    let s = e.spec().settle.unwrap_or(SettleSpec::V2);
    p <= s.position && r <= s.rotation
}

/// One episode of the default law from `seed`; with `leave`, once the true pose is within the
/// tolerance the camera backs away at 5 cm/s instead. The steps, and each step's in-tolerance.
fn episode(id: &str, seed: u64, leave: bool) -> (Vec<Step>, Vec<bool>) {
    let mut e = env(id);
    let (mut obs, _) = e.reset(Some(seed), &ResetOptions::default()).unwrap();
    let mut law = LawController::default_for(e.spec().feature.clone());
    let bounds = e.action_bounds();
    law.reset(&Task::of(&e, &bounds).unwrap()).unwrap();
    let (mut steps, mut inside, mut arrived) = (Vec::new(), Vec::new(), false);
    loop {
        let action = if leave && arrived {
            let mut a = vec![0.0; bounds.len()];
            a[2] = -0.05;
            a
        } else {
            law.act(&obs).unwrap()
        };
        let s = e.step(&action).unwrap();
        let now = within(&e, true_error(&e));
        arrived |= now;
        inside.push(now);
        obs = s.obs.clone();
        let end = s.terminated || s.truncated;
        steps.push(s);
        if end {
            return (steps, inside);
        }
    }
}

#[test]
fn a_controller_that_touches_and_leaves_succeeds_at_v1_and_fails_at_v2() {
    for (id, seed) in [
        ("ThreePoints-FreeCamera", 3),
        ("FourPoints-FreeCamera", 8),
        ("CCTarget-FreeCamera", 5),
    ] {
        let (v1, _) = episode(&format!("{id}-v1"), seed, true);
        let (v2, inside) = episode(&format!("{id}-v2"), seed, true);
        assert_eq!(v1[0].obs.s, v2[0].obs.s, "{id}: the same start at both versions");
        assert!(v1.last().unwrap().info.is_success, "{id}: v1 counts the touch");
        let end = v2.last().unwrap();
        assert!(!end.info.is_success, "{id}: v2 does not: {:?}", end.info.reason);
        assert!(inside.iter().any(|&b| b), "{id}: it did reach the tolerance at v2");
        let report = end.info.settle.as_ref().expect("a v2 episode reports at its end");
        assert!(report.first_entry_s.is_some() && report.stabilization_time_s.is_none());
        assert!(report.stay_steps < report.dwell_steps);
        // Passing through pays one step's 1; staying pays more.
        let (stayed, _) = episode(&format!("{id}-v2"), seed, false);
        let ret = |s: &[Step]| s.iter().map(|s| s.reward).sum::<f64>();
        assert!(stayed.last().unwrap().info.is_success, "{id}: the law settles");
        assert!(
            ret(&stayed) > ret(&v2) + 100.0,
            "{id}: {} vs {}",
            ret(&stayed),
            ret(&v2)
        );
    }
}

#[test]
fn the_dwell_counts_control_periods_exactly_on_each_plant() {
    for (id, seed, dwell) in [
        ("ThreePoints-FreeCamera-v2", 1, 25),
        ("Sphere-Arm-v2", 2, 25),
        ("SpecialSphere-ArmDynamic-v2", 4, 50),
    ] {
        let spec = make_spec(id).unwrap();
        assert_eq!(spec.settle.unwrap().dwell_steps(spec.dt()), dwell, "{id}");
        let (steps, inside) = episode(id, seed, false);
        let end = steps.last().unwrap();
        assert_eq!(end.info.reason, Some(Reason::Success), "{id}");
        // Success comes at the first step that closes `dwell` consecutive in-tolerance steps.
        let k = steps.len();
        let first_full = (dwell..=k).find(|&j| inside[j - dwell..j].iter().all(|&b| b));
        assert_eq!(first_full, Some(k), "{id}: ended at {k}");
        let r = end.info.settle.as_ref().unwrap();
        assert_eq!((r.stay_steps, r.dwell_steps), (dwell, dwell), "{id}");
        let dt = spec.dt();
        assert!((r.stabilization_time_s.unwrap() - (k + 1 - dwell) as f64 * dt).abs() < 1e-12);
        let first = inside.iter().position(|&b| b).unwrap() + 1;
        assert!((r.first_entry_s.unwrap() - first as f64 * dt).abs() < 1e-12, "{id}");
        let tol = spec.settle.unwrap();
        assert!(r.steady_position_error.unwrap() <= tol.position);
        assert!(r.overshoot_position.unwrap() >= r.steady_position_error.unwrap());
        // The plain ball fixes no orientation: none is reported.
        assert_eq!(r.steady_rotation_error.is_some(), !id.starts_with("Sphere-"), "{id}");
        assert!(
            steps[..k - 1].iter().all(|s| s.info.settle.is_none()),
            "{id}: only at the end"
        );
    }
}

#[test]
fn v1_reports_no_settle_and_a_settle_spec_is_checked() {
    let (steps, _) = episode("ThreePoints-FreeCamera-v1", 1, false);
    assert!(steps.iter().all(|s| s.info.settle.is_none()));
    let mut spec = make_spec("ThreePoints-FreeCamera-v2").unwrap();
    spec.settle = Some(SettleSpec {
        dwell: 0.05,
        ..SettleSpec::V2
    });
    assert!(spec.validate().is_err(), "a dwell between two periods is refused");
    spec.settle = None;
    assert!(spec.validate().is_err(), "the settle reward needs a settle criterion");
}
