//! Episodes: every env id, gymnasium's semantics, every termination reason provoked on purpose,
//! refused input changes nothing, reset options, determinism within and across processes, and
//! the built-in laws' success rates on the arm.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use servoarena_env::eval::Builtin;
use servoarena_env::geometry::PoseVector;
use servoarena_env::{
    control::{Controller, LawController, Task, run_episode},
    episode::{Env, EnvError, Reason, ResetOptions},
    scenario::{ActionSpec, EnvSpec, Fnv1a, PlantSpec, env_ids, make_spec},
};

fn env(id: &str) -> Env {
    Env::new(make_spec(id).unwrap()).unwrap()
}

fn none() -> ResetOptions {
    ResetOptions::default()
}

#[test]
fn every_env_id_resets_and_steps() {
    let ids = env_ids();
    // At each version: 5 targets x 3 plants, then the wide tier on the free camera, the roll
    // family, the perturbed tier, the arm's two joints tiers and its wrist tier.
    assert_eq!(ids.len(), 66);
    for (v, ids) in ids.chunks(33).enumerate() {
        let v = format!("-v{}", v + 1);
        let tier =
            |range: std::ops::Range<usize>, name: &str| ids[range].iter().all(|id| id.ends_with(&format!("{name}{v}")));
        assert!(tier(0..15, ""));
        assert!(tier(15..20, "-FreeCamera-Wide") && tier(20..22, "-FreeCamera-Roll"));
        assert!(tier(22..27, "-FreeCamera-Perturbed") && tier(27..29, "-Arm-Joints"));
        assert!(tier(29..31, "-Arm-JointsPerturbed") && tier(31..33, "-Arm-Wrist"));
    }
    for id in &ids {
        let mut e = env(id);
        let (obs, info) = e.reset(Some(7), &none()).unwrap();
        assert_eq!(obs.s.len(), obs.s_star.len(), "{id}");
        assert_eq!(obs.q.len(), if id.contains("FreeCamera") { 0 } else { 6 }, "{id}");
        assert_eq!(obs.vector().len(), obs.s.len() * 2 + obs.q.len());
        let (low, high) = e.observation_bounds();
        assert_eq!(low.len(), obs.vector().len());
        assert!(
            obs.vector()
                .iter()
                .zip(low.iter().zip(&high))
                .all(|(x, (l, h))| (*l..=*h).contains(&(*x as f64)))
        );
        assert_eq!((info.step, info.reason.clone(), info.is_success), (0, None, false));
        let mut law = Builtin::parse("default", e.spec()).unwrap().controller();
        let bounds = e.action_bounds();
        law.reset(&Task::of(&e, &bounds).unwrap()).unwrap();
        let mut obs = obs;
        let e2_start = info.e2;
        for k in 1..=20 {
            let s = e.step(&law.act(&obs).unwrap()).unwrap();
            assert_eq!(s.info.step, k);
            assert!(!s.terminated && !s.truncated, "{id}: ended at {k}: {:?}", s.info.reason);
            assert!(s.reward <= 0.0 && s.reward.is_finite());
            assert_eq!(s.info.arm.is_some(), !id.contains("FreeCamera"));
            obs = s.obs;
        }
        let e2 = e.step(&law.act(&obs).unwrap()).unwrap().info.e2;
        assert!(e2 < e2_start, "{id}: the law reduces the error ({e2_start} -> {e2})");
    }
}

#[test]
fn spec_hashes_are_pinned_so_that_a_change_bumps_the_version() {
    // If one of these changes, the env's behaviour changed: add a v2 instead of editing v1.
    let pinned = include_str!("spec_hashes.txt");
    let now: String = env_ids()
        .iter()
        .map(|id| format!("{id} {:016x}\n", make_spec(id).unwrap().hash()))
        .collect();
    assert_eq!(now, pinned);
}

#[test]
fn specs_round_trip_through_json_and_bad_ones_are_refused() {
    for id in env_ids() {
        let spec = make_spec(&id).unwrap();
        let back = EnvSpec::from_json(&serde_json::to_string(&spec).unwrap()).unwrap();
        assert_eq!(back, spec);
        assert_eq!(back.hash(), spec.hash());
    }
    let good = serde_json::to_value(make_spec("Sphere-Arm-v1").unwrap()).unwrap();
    for (field, value) in [
        ("max_steps", serde_json::json!(0)),
        ("threshold", serde_json::json!(-1.0)),
        ("pixel_noise", serde_json::json!(-0.5)),
        ("twist_bounds", serde_json::json!([0.0, 1.0])),
        ("unknown_field", serde_json::json!(1)),
        (
            "initial",
            serde_json::json!({"translation": [0.1, 0.1, 0.1], "rotation": 7.0}),
        ),
        // A camera or target that would make every observation NaN.
        (
            "camera",
            serde_json::json!({"px": 0.0, "py": 600.0, "u0": 320.0, "v0": 240.0}),
        ),
        (
            "camera",
            serde_json::json!({"px": 600.0, "py": 600.0, "u0": 320.0, "v0": 240.0, "xi": 1.0, "phi": 1.0}),
        ),
        (
            "camera",
            serde_json::json!({"px": 600.0, "py": 600.0, "u0": 320.0, "v0": 240.0, "width": 0.0}),
        ),
        (
            "calibration_error",
            serde_json::json!({"px": -1.0, "py": 0.0, "u0": 0.0, "v0": 0.0}),
        ),
        ("target", serde_json::json!({"kind": "sphere", "radius": -0.05})),
        ("target", serde_json::json!({"kind": "three_points", "r": 0.0})),
        ("target", serde_json::json!({"kind": "points", "points": []})),
        (
            "target",
            serde_json::json!({"kind": "special_sphere", "radius": 0.05, "angle": 4.0}),
        ),
    ] {
        let mut bad = good.clone();
        bad[field] = value.clone();
        assert!(EnvSpec::from_json(&bad.to_string()).is_err(), "{field}: {value}");
    }
    // A desired pose at the target's own origin gives no s*: refused when the env is made,
    // rather than at every reset.
    let mut blind = make_spec("Sphere-Arm-v1").unwrap();
    blind.desired.t = [0.0; 3];
    assert!(matches!(Env::new(blind), Err(EnvError::Spec(_))));
    // A mirrored axis in the controller's belief is a calibration error the papers study.
    let mut mirrored = good.clone();
    mirrored["calibration_error"] = serde_json::json!({"px": -2.0, "py": 0.0, "u0": 0.0, "v0": 0.0});
    assert!(EnvSpec::from_json(&mirrored.to_string()).is_ok());
    assert!(make_spec("Sphere-Arm-v9").is_err());
    assert!(make_spec("Cube-Arm-v1").is_err());
    assert!(make_spec("Sphere").is_err());
}

#[test]
fn gymnasium_call_order_is_enforced() {
    let mut e = env("Sphere-FreeCamera-v1");
    assert_eq!(e.step(&[0.0; 6]).unwrap_err(), EnvError::NotReset);
    // Same seed, same start; no seed continues the stream (a different start).
    let a = e.reset(Some(3), &none()).unwrap().0.s;
    let b = e.reset(Some(3), &none()).unwrap().0.s;
    let c = e.reset(None, &none()).unwrap().0.s;
    assert_eq!(a, b);
    assert_ne!(a, c);
    // After the end, step is refused until reset.
    let mut spec = make_spec("Sphere-FreeCamera-v1").unwrap();
    spec.max_steps = 2;
    let mut e = Env::new(spec).unwrap();
    e.reset(Some(0), &none()).unwrap();
    assert!(!e.step(&[0.0; 6]).unwrap().truncated);
    let last = e.step(&[0.0; 6]).unwrap();
    assert!(last.truncated && !last.terminated);
    assert_eq!(last.info.reason, Some(Reason::TimeLimit));
    assert!(!last.info.is_success);
    assert_eq!(e.step(&[0.0; 6]).unwrap_err(), EnvError::EpisodeOver);
    assert!(e.reset(None, &none()).is_ok());
}

#[test]
fn success_ends_the_episode_with_is_success() {
    let mut e = env("ThreePoints-Arm-v1");
    let mut law = LawController::default_for(e.spec().feature.clone());
    let run = run_episode(&mut e, &mut law, 11).unwrap();
    assert_eq!(run.summary.reason, Some(Reason::Success));
    assert!(run.summary.is_success);
    assert!(run.summary.final_e2 < 1e-4);
    assert!(run.summary.steps < 500);
}

/// Steps `action` until the episode ends; the last step.
fn until_end(e: &mut Env, action: &[f64]) -> servoarena_env::episode::Step {
    loop {
        let s = e.step(action).unwrap();
        if s.terminated || s.truncated {
            return s;
        }
    }
}

#[test]
fn target_lost_when_the_camera_turns_away() {
    for id in ["ThreePoints-FreeCamera-v1", "Sphere-Arm-v1"] {
        let mut e = env(id);
        e.reset(Some(1), &none()).unwrap();
        let s = until_end(&mut e, &[0.0, 0.0, 0.0, 0.0, 0.5, 0.0]);
        assert!(s.terminated, "{id}");
        assert!(
            matches!(s.info.reason, Some(Reason::TargetLost(_))),
            "{id}: {:?}",
            s.info.reason
        );
        assert!(!s.info.is_success);
        // The episode stops: the cost of the steps left, at least 1 each.
        assert!(s.reward <= -((500 - s.info.step + 1) as f64), "{id}: {}", s.reward);
    }
}

#[test]
fn collision_with_the_target_and_with_the_table() {
    // Straight at the sphere from 20 cm. Its image fills the view 12.5 cm from the centre, so
    // a 0.4 s period carries the camera from a visible target into contact in one step; the
    // contact is checked first.
    let mut spec = make_spec("Sphere-Arm-v1").unwrap();
    if let PlantSpec::Arm(arm) = &mut spec.plant {
        arm.control_period = 0.4;
    }
    let mut e = Env::new(spec).unwrap();
    let close = PoseVector {
        t: [0.0, 0.0, 0.3],
        tu: [0.0; 3],
    };
    e.reset(
        Some(2),
        &ResetOptions {
            initial: Some(close),
            ..none()
        },
    )
    .unwrap();
    let s = until_end(&mut e, &[0.0, 0.0, 0.5, 0.0, 0.0, 0.0]);
    assert_eq!(
        s.info.reason,
        Some(Reason::Collision("target".into())),
        "{:?}",
        s.info.arm
    );
    // The shoulder tips the whole arm down into the table within one 1 s period (joint
    // velocities; the target leaves the image on the way, but contact is checked first).
    let mut spec = make_spec("FourPoints-Arm-v1").unwrap();
    spec.action = ActionSpec::JointVelocities;
    if let PlantSpec::Arm(arm) = &mut spec.plant {
        arm.control_period = 1.0;
    }
    let mut e = Env::new(spec).unwrap();
    e.reset(Some(2), &none()).unwrap();
    let s = until_end(&mut e, &[0.0, 1.2, 0.0, 0.0, 0.0, 0.0]);
    assert_eq!(
        s.info.reason,
        Some(Reason::Collision("table".into())),
        "{:?}",
        s.info.arm
    );
}

#[test]
fn singular_when_the_arm_jacobian_is_ill_conditioned() {
    // The bound is lowered below the condition number of the home posture, so the first step
    // trips it (a wrist singularity cannot be reached without losing the target first).
    let mut spec = make_spec("Sphere-Arm-v1").unwrap();
    spec.max_cond_j = 1.5;
    let mut e = Env::new(spec).unwrap();
    e.reset(Some(0), &none()).unwrap();
    let s = e.step(&[0.0; 6]).unwrap();
    assert_eq!(s.info.reason, Some(Reason::Singular));
    assert!(s.terminated && s.info.arm.unwrap().cond_j > 1.5);
}

#[test]
fn a_joint_limit_is_reported_and_does_not_end_the_episode() {
    let mut spec = make_spec("SpecialSphere-Arm-v1").unwrap();
    spec.action = ActionSpec::JointVelocities;
    let mut e = Env::new(spec).unwrap();
    // Wrist 3 turns the camera about its optical axis: the centred sphere and its marks stay in view.
    let mut q = servoarena_env::plant::arm::UR5E_HOME.to_vec();
    q[5] = 3.0;
    e.reset(Some(0), &ResetOptions { q: Some(q), ..none() }).unwrap();
    let mut reported = false;
    for _ in 0..20 {
        let s = e.step(&[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]).unwrap();
        let arm = s.info.arm.unwrap();
        reported |= arm.joint_limits[5];
        assert!(!s.terminated, "{:?}", s.info.reason);
        assert!(arm.q[5] <= std::f64::consts::PI + 1e-9);
    }
    assert!(reported);
}

#[test]
fn refused_input_changes_nothing() {
    let mut a = env("ThreePoints-Arm-v1");
    let mut b = env("ThreePoints-Arm-v1");
    a.reset(Some(5), &none()).unwrap();
    b.reset(Some(5), &none()).unwrap();
    for bad in [
        vec![0.0; 5],
        vec![f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0],
        vec![0.0, 0.0, f64::INFINITY, 0.0, 0.0, 0.0],
    ] {
        assert!(matches!(a.step(&bad), Err(EnvError::BadAction(_))));
    }
    let bad_options = [
        ResetOptions {
            q: Some(vec![0.0; 3]),
            ..none()
        },
        ResetOptions {
            pixel_noise: Some(-1.0),
            ..none()
        },
        ResetOptions {
            initial: Some(PoseVector {
                t: [f64::NAN, 0.0, 0.0],
                tu: [0.0; 3],
            }),
            ..none()
        },
        // Behind the target: not visible.
        ResetOptions {
            initial: Some(PoseVector {
                t: [0.0, 0.0, 1.0],
                tu: [0.0; 3],
            }),
            ..none()
        },
    ];
    for o in &bad_options {
        assert!(a.reset(Some(9), o).is_err(), "{o:?}");
    }
    // The episode goes on as if nothing had been asked.
    let v = [0.01, -0.02, 0.0, 0.0, 0.05, 0.0];
    for _ in 0..5 {
        assert_eq!(a.step(&v).unwrap().info, b.step(&v).unwrap().info);
    }
    // Out-of-bounds actions are clipped and flagged, or refused where the spec says so.
    let s = a.step(&[5.0, 0.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
    assert!(s.info.action_clipped);
    let mut spec = make_spec("ThreePoints-Arm-v1").unwrap();
    spec.out_of_bounds = servoarena_env::scenario::OutOfBounds::Reject;
    let mut r = Env::new(spec).unwrap();
    r.reset(Some(5), &none()).unwrap();
    assert!(matches!(
        r.step(&[5.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        Err(EnvError::BadAction(_))
    ));
    assert!(!r.step(&[0.5, 0.0, 0.0, 0.0, 0.0, 0.0]).unwrap().info.action_clipped);
}

#[test]
fn reset_options_set_the_start_the_goal_and_the_noise() {
    // An explicit c*Tc: the free camera starts exactly there.
    let mut e = env("Sphere-FreeCamera-v1");
    let initial = PoseVector {
        t: [0.02, -0.01, 0.05],
        tu: [0.0, 0.1, 0.0],
    };
    e.reset(
        Some(0),
        &ResetOptions {
            initial: Some(initial),
            ..none()
        },
    )
    .unwrap();
    let got = PoseVector::from_pose(&e.camera_pose().unwrap());
    for i in 0..3 {
        assert!((got.t[i] - initial.t[i]).abs() < 1e-12 && (got.tu[i] - initial.tu[i]).abs() < 1e-12);
    }
    // The same pose on the arm, reached by inverse kinematics (f32 physics: 1e-5).
    let mut arm = env("Sphere-Arm-v1");
    arm.reset(
        Some(0),
        &ResetOptions {
            initial: Some(initial),
            ..none()
        },
    )
    .unwrap();
    let rel = arm.desired_camera_pose().inverse() * arm.camera_pose().unwrap();
    assert!((rel.translation.vector - nalgebra::Vector3::from(initial.t)).norm() < 1e-5);
    // Starting at the desired pose, the error is zero; a new desired pose moves s*.
    let zero = PoseVector {
        t: [0.0; 3],
        tu: [0.0; 3],
    };
    let (_, info) = e
        .reset(
            Some(0),
            &ResetOptions {
                initial: Some(zero),
                ..none()
            },
        )
        .unwrap();
    assert!(info.e2 < 1e-20);
    let s_star = e.reset(Some(0), &none()).unwrap().0.s_star;
    let desired = PoseVector {
        t: [0.0, 0.0, 0.6],
        tu: [0.0; 3],
    };
    let moved = e
        .reset(
            Some(0),
            &ResetOptions {
                desired: Some(desired),
                ..none()
            },
        )
        .unwrap()
        .0
        .s_star;
    assert_ne!(s_star, moved);
    // Pixel noise: different images, but the same ones for the same seed.
    let noisy = ResetOptions {
        initial: Some(zero),
        pixel_noise: Some(0.5),
        ..none()
    };
    let (o1, i1) = e.reset(Some(4), &noisy).unwrap();
    let (o2, _) = e.reset(Some(4), &noisy).unwrap();
    assert_ne!(o1.s, o1.s_star);
    assert_eq!(o1.s, o2.s);
    // The error that scores the episode is the noise-free one: at the desired pose it is zero.
    assert!(i1.e2 < 1e-20, "{}", i1.e2);
}

/// 100 seeded episodes of 200 random actions (restarting on termination): one digest of every
/// state hash and observation.
fn digest(ids: &[&str]) -> u64 {
    let mut h = Fnv1a::default();
    for id in ids {
        let mut e = env(id);
        let bounds = e.action_bounds();
        for seed in 0..100u64 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let (obs, info) = e.reset(Some(seed), &none()).unwrap();
            h.write(&info.state_hash.to_le_bytes());
            for x in obs.vector() {
                h.write(&x.to_le_bytes());
            }
            for _ in 0..200 {
                let a: Vec<f64> = bounds.iter().map(|b| rng.random_range(-0.1..0.1) * b).collect();
                let s = e.step(&a).unwrap();
                h.write(&s.info.state_hash.to_le_bytes());
                h.write(&s.reward.to_bits().to_le_bytes());
                if s.terminated || s.truncated {
                    e.reset(None, &none()).unwrap();
                }
            }
        }
    }
    h.0
}

const DETERMINISM_IDS: [&str; 3] = [
    "ThreePoints-FreeCamera-v1",
    "SpecialSphere-Arm-v1",
    "Sphere-ArmDynamic-v1",
];

/// The digest of `DETERMINISM_IDS`' episodes: a refactoring that moves one bit of any state,
/// observation or reward changes it. A deliberate change of behaviour bumps the env versions.
const PINNED_DIGEST: &str = "24b0caf2dd272fac";

/// The second process of `determinism_across_runs_and_processes` (ignored in a plain run: it is
/// started with `--ignored` by that test, which checks what it prints).
#[test]
#[ignore = "run by determinism_across_runs_and_processes in a second process"]
fn determinism_child() {
    assert!(
        std::env::var("SERVOARENA_DIGEST").is_ok(),
        "run by determinism_across_runs_and_processes, which sets SERVOARENA_DIGEST"
    );
    println!("DIGEST {:016x}", digest(&DETERMINISM_IDS));
}

#[test]
fn determinism_across_runs_and_processes() {
    let first = digest(&DETERMINISM_IDS);
    assert_eq!(format!("{first:016x}"), PINNED_DIGEST, "the pinned digest");
    assert_eq!(digest(&DETERMINISM_IDS), first, "twice in one process");
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "determinism_child",
            "--ignored",
            "--nocapture",
            "--test-threads",
            "1",
        ])
        .env("SERVOARENA_DIGEST", "1")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let other = text
        .lines()
        .find_map(|l| l.split("DIGEST ").nth(1))
        .map(|d| d.trim())
        .expect("the child prints its digest");
    assert_eq!(other, format!("{first:016x}"), "in another process");
}

/// The fraction of seeds 0..n on which the env's built-in law succeeds.
fn success_rate(id: &str, n: u64) -> f64 {
    let mut e = env(id);
    let mut law = LawController::default_for(e.spec().feature.clone());
    let ok = (0..n)
        .filter(|s| run_episode(&mut e, &mut law, *s).unwrap().summary.is_success)
        .count();
    ok as f64 / n as f64
}

/// Each built-in default law succeeds from at least 95% of 100 seeded starts on the kinematic
/// arm and on the dynamic arm (whose torque limits and inertia the law does not model).
#[test]
fn built_in_laws_converge_on_the_arm_from_95_percent_of_seeded_starts() {
    for id in ["ThreePoints-Arm-v1", "Sphere-Arm-v1", "SpecialSphere-Arm-v1"] {
        for id in [id.to_string(), id.replace("-Arm-", "-ArmDynamic-")] {
            let rate = success_rate(&id, 100);
            assert!(rate >= 0.95, "{id}: {:.0}% of the starts", rate * 100.0);
        }
    }
}

#[test]
fn free_camera_and_kinematic_arm_agree_without_limits() {
    // The arm holds each twist over the period to second order: the same law gives nearly the
    // same episode on both plants.
    let mut free = env("ThreePoints-FreeCamera-v1");
    let mut arm = env("ThreePoints-Arm-v1");
    let start = ResetOptions {
        initial: Some(PoseVector {
            t: [0.03, -0.02, 0.05],
            tu: [0.1, -0.1, 0.2],
        }),
        ..none()
    };
    let (mut of, _) = free.reset(Some(0), &start).unwrap();
    let (mut oa, _) = arm.reset(Some(0), &start).unwrap();
    let mut lf = LawController::default_for(free.spec().feature.clone());
    let mut la = LawController::default_for(arm.spec().feature.clone());
    let b = free.action_bounds();
    lf.reset(&Task::of(&free, &b).unwrap()).unwrap();
    la.reset(&Task::of(&arm, &b).unwrap()).unwrap();
    for _ in 0..50 {
        of = free.step(&lf.act(&of).unwrap()).unwrap().obs;
        oa = arm.step(&la.act(&oa).unwrap()).unwrap().obs;
    }
    let d: f64 = of.s.iter().zip(&oa.s).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(d < 1e-3, "s differs by {d}");
}

#[test]
fn a_fish_eye_camera_pixel_noise_and_calibration_errors_are_spec_options() {
    // The unified model with xi = 0.8 (a fish-eye) and 0.5 px of noise: the sphere law converges
    // (to ||e||^2 < 1e-3: noise keeps e from 1e-4).
    let mut spec = make_spec("Sphere-Arm-v1").unwrap();
    spec.camera.xi = 0.8;
    spec.camera.phi = 1.8;
    spec.camera.intrinsics.px = 300.0;
    spec.camera.intrinsics.py = 300.0;
    spec.pixel_noise = 0.5;
    spec.threshold = 1e-3;
    let rate = |spec: &EnvSpec| {
        let mut e = Env::new(spec.clone()).unwrap();
        let mut law = LawController::default_for(e.spec().feature.clone());
        (0..10)
            .filter(|s| run_episode(&mut e, &mut law, *s).unwrap().summary.is_success)
            .count()
    };
    assert_eq!(rate(&spec), 10);
    // Focal lengths believed 10% / 5% off on the perspective camera: the image the controller
    // reads changes (s* with it), and the law still converges (T-RO 2009 §VI-B), more slowly:
    // the gain the law believes is off, so it gets 60 s instead of 20.
    let mut spec = make_spec("Sphere-Arm-v1").unwrap();
    spec.max_steps = 1500;
    let exact = Env::new(spec.clone()).unwrap().reset(Some(0), &none()).unwrap().0;
    spec.calibration_error = Some(servoarena_env::camera::Intrinsics {
        px: 0.1,
        py: -0.05,
        u0: 0.0,
        v0: 0.0,
    });
    let off = Env::new(spec.clone()).unwrap().reset(Some(0), &none()).unwrap().0;
    assert_ne!(exact.s_star, off.s_star);
    assert_eq!(rate(&spec), 10);
}

#[test]
fn a_users_urdf_runs_through_an_env_spec() {
    // The built-in arm's URDF passed as a user's text, with its home given explicitly, gives the
    // built-in env's episode bit for bit (the spec hash differs: the text is part of the spec).
    let builtin = make_spec("ThreePoints-Arm-v1").unwrap();
    let mut user = builtin.clone();
    if let PlantSpec::Arm(arm) = &mut user.plant {
        arm.urdf = servoarena_env::plant::arm::UrdfSource::Text(servoarena_env::plant::arm::UR5E_URDF.into());
        arm.home = Some(servoarena_env::plant::arm::UR5E_HOME.to_vec());
    }
    assert_ne!(user.hash(), builtin.hash());
    let run = |spec: EnvSpec| {
        let mut e = Env::new(spec).unwrap();
        let mut law = LawController::default_for(e.spec().feature.clone());
        run_episode(&mut e, &mut law, 3).unwrap().trace
    };
    assert_eq!(run(user), run(builtin));
}

/// Every component of `obs` within the declared bounds, as a float32 Box would check it.
fn assert_in_bounds(e: &Env, obs: &servoarena_env::episode::Observation, what: &str) {
    let (lo, hi) = e.observation_bounds();
    let v = obs.vector();
    assert_eq!(v.len(), lo.len(), "{what}");
    for (i, x) in v.iter().enumerate() {
        assert!(lo[i].is_finite() && hi[i].is_finite(), "{what}: row {i} unbounded");
        assert!(
            (lo[i] as f32) <= *x && *x <= (hi[i] as f32),
            "{what}: row {i} = {x} outside [{}, {}]",
            lo[i],
            hi[i]
        );
    }
}

#[test]
fn observations_stay_within_the_declared_bounds() {
    use servoarena_env::features::FeatureSet;
    let features: Vec<FeatureSet> = serde_json::from_str(
        r#"[{"kind": "s_pp"}, {"kind": "s_t"}, {"kind": "xi"}, {"kind": "s_sp"}, {"kind": "s"},
            {"kind": "s_p"}, {"kind": "s_n", "marks": "surface"}, {"kind": "s_n", "marks": "tangent"},
            {"kind": "s_n_st"}, {"kind": "s_cc"}, {"kind": "pbvs"}, {"kind": "pbvs_pnp"}]"#,
    )
    .unwrap();
    let mut specs: Vec<(String, EnvSpec)> = env_ids()
        .iter()
        .map(|id| (id.clone(), make_spec(id).unwrap()))
        .collect();
    // Every feature set on every free-camera target, with the T-RO 2009 §VI-B calibration errors
    // and 1 px of noise, and with a fish-eye.
    for id in env_ids().iter().filter(|id| id.contains("FreeCamera")) {
        for f in &features {
            let mut spec = make_spec(id).unwrap();
            spec.feature = f.clone();
            spec.pixel_noise = 1.0;
            spec.calibration_error = Some(servoarena_env::camera::Intrinsics {
                px: 0.35,
                py: -0.47,
                u0: -0.25,
                v0: 0.57,
            });
            specs.push((format!("{id} {f:?} calibration"), spec.clone()));
            spec.calibration_error = None;
            spec.camera.xi = 0.8;
            spec.camera.phi = 1.8;
            spec.camera.intrinsics.px = 300.0;
            spec.camera.intrinsics.py = 300.0;
            specs.push((format!("{id} {f:?} fish-eye"), spec));
        }
    }
    let (mut checked, mut steps) = (0, 0);
    for (what, spec) in specs {
        let Ok(mut e) = Env::new(spec) else { continue };
        let bounds = e.action_bounds();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for seed in 0..10 {
            let Ok((obs, _)) = e.reset(Some(seed), &none()) else {
                break;
            };
            assert_in_bounds(&e, &obs, &what);
            checked += 1;
            // A random walk with a drift, so that some episodes end far from the target; every
            // other one slow, so that it lasts.
            let k = if seed % 2 == 0 { 0.5 } else { 0.05 };
            let drift: Vec<f64> = bounds.iter().map(|b| k * rng.random_range(-1.0..1.0) * b).collect();
            for _ in 0..300 {
                let a: Vec<f64> = bounds
                    .iter()
                    .zip(&drift)
                    .map(|(b, d)| d + k * rng.random_range(-1.0..1.0) * b)
                    .collect();
                let s = e.step(&a).unwrap();
                assert_in_bounds(&e, &s.obs, &what);
                steps += 1;
                if s.terminated || s.truncated {
                    break;
                }
            }
        }
    }
    assert!(
        checked > 500 && steps > 20_000,
        "{checked} episodes, {steps} steps checked"
    );
}

#[test]
fn the_episode_ends_beyond_max_range() {
    let mut e = env("Sphere-FreeCamera-v1");
    e.reset(Some(0), &none()).unwrap();
    // Straight back along the optical axis: the ball stays centred and shrinks.
    let s = until_end(&mut e, &[0.0, 0.0, -1.0, 0.0, 0.0, 0.0]);
    match &s.info.reason {
        Some(Reason::TargetLost(d)) => assert!(d.contains("max_range"), "{d}"),
        r => panic!("{r:?}"),
    }
    // 2 m at 4 cm a step from about 0.5 m.
    assert!((35..=40).contains(&s.info.step), "{}", s.info.step);
}
