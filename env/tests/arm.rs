//! The arm plant: the URDF against the published DH table, the camera Jacobian against finite
//! differences, exact tracking in kinematic mode, limits in both modes, collisions, user URDFs.

use nalgebra::{DMatrix, DVector, Matrix4, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use servoarena_env::geometry::{Pose, log_twist};
use servoarena_env::plant::arm::{ArmError, TaskJacobian, UR5E_HOME, UR5E_URDF, UrdfSource};
use servoarena_env::plant::{Arm, ArmCommand, ArmConfig, ArmModel, Dynamics};
use std::sync::Arc;

fn model() -> Arc<ArmModel> {
    Arc::new(ArmModel::load(&UrdfSource::Ur5e, "tool0").unwrap())
}

/// The plants under test: kinematic; dynamic at a 0.04 s period (two 20 ms Rapier steps); and
/// dynamic at 0.02 s (one step), as the ArmDynamic envs run it.
fn plants() -> Vec<(&'static str, ArmConfig)> {
    let dynamic = |control_period| ArmConfig {
        dynamics: Dynamics::Dynamic,
        control_period,
        ..ArmConfig::default()
    };
    vec![
        ("kinematic", ArmConfig::default()),
        ("dynamic 0.04 s", dynamic(0.04)),
        ("dynamic 0.02 s", dynamic(0.02)),
    ]
}

fn arm(dynamics: Dynamics, q: &[f64]) -> Arm {
    let config = ArmConfig {
        dynamics,
        ..ArmConfig::default()
    };
    Arm::new(model(), config, &[], q).unwrap()
}

/// The UR5e flange pose from Universal Robots' published (standard) DH parameters, in f64.
fn dh_flange(q: &[f64]) -> Matrix4<f64> {
    let a = [0.0, -0.425, -0.3922, 0.0, 0.0, 0.0];
    let d = [0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996];
    let alpha = [
        std::f64::consts::FRAC_PI_2,
        0.0,
        0.0,
        std::f64::consts::FRAC_PI_2,
        -std::f64::consts::FRAC_PI_2,
        0.0,
    ];
    let mut t = Matrix4::identity();
    for i in 0..6 {
        let (ct, st, ca, sa) = (q[i].cos(), q[i].sin(), alpha[i].cos(), alpha[i].sin());
        #[rustfmt::skip]
        let ti = Matrix4::new(
            ct, -st * ca, st * sa, a[i] * ct,
            st, ct * ca, -ct * sa, a[i] * st,
            0.0, sa, ca, d[i],
            0.0, 0.0, 0.0, 1.0,
        );
        t *= ti;
    }
    t
}

fn random_q(rng: &mut ChaCha8Rng) -> Vec<f64> {
    (0..6).map(|_| rng.random_range(-3.0..3.0)).collect()
}

/// The constant body twist that takes pose a to pose b in unit time.
fn delta(a: &Pose, b: &Pose) -> Vector6<f64> {
    log_twist(&(a.inverse() * b))
}

#[test]
fn urdf_forward_kinematics_matches_the_published_dh_table() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut arm = arm(Dynamics::Kinematic, &UR5E_HOME);
    for _ in 0..100 {
        let q = random_q(&mut rng);
        arm.set_configuration(&q);
        let flange = arm.end_effector_pose().to_homogeneous();
        let dh = dh_flange(&q);
        assert!((flange - dh).abs().max() < 2e-6, "q {q:?}\nurdf {flange}\ndh {dh}");
    }
}

#[test]
fn camera_jacobian_equals_finite_differences_on_random_configurations() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut arm = arm(Dynamics::Kinematic, &UR5E_HOME);
    let h = 1e-2;
    for _ in 0..100 {
        let q = random_q(&mut rng);
        arm.set_configuration(&q);
        let j = arm.jacobian().j.clone();
        let c0 = arm.camera_pose();
        for k in 0..6 {
            let mut qp = q.clone();
            qp[k] += h;
            arm.set_configuration(&qp);
            let plus = delta(&c0, &arm.camera_pose());
            qp[k] -= 2.0 * h;
            arm.set_configuration(&qp);
            let minus = delta(&c0, &arm.camera_pose());
            let fd = (plus - minus) / (2.0 * h);
            let col = j.column(k);
            assert!(
                (fd - col).norm() <= 1e-4 * (1.0 + col.norm()),
                "q {q:?} joint {k}: fd {fd} vs J {col}"
            );
        }
        arm.set_configuration(&q);
    }
}

/// Yoshikawa's manipulability and cond(J) against their definitions through the SVD: on the
/// arm's square J (where the manipulability is also |det J|), and on a short and a redundant J;
/// damped least squares against its normal equations.
#[test]
fn manipulability_condition_and_dls_match_their_definitions() {
    let check = |j: &DMatrix<f64>| {
        let (w, cond) = TaskJacobian { j: j.clone() }.manipulability_and_condition();
        let sv = j.clone().singular_values();
        let (max, min) = (sv.max(), sv.min());
        let product: f64 = sv.iter().product();
        assert!((w - product).abs() <= 1e-9 * (1.0 + product), "w {w} vs {product}");
        assert!(
            (cond - max / min).abs() <= 1e-6 * max / min,
            "cond {cond} vs {}",
            max / min
        );
        (w, cond)
    };
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut arm = arm(Dynamics::Kinematic, &UR5E_HOME);
    for _ in 0..100 {
        arm.set_configuration(&random_q(&mut rng));
        let j = arm.jacobian().j.clone();
        let (w, _) = check(&j);
        let det = j.determinant().abs();
        assert!((w - det).abs() <= 1e-9 * (1.0 + det), "w {w} vs |det J| {det}");
    }
    for cols in [5, 7] {
        check(&DMatrix::from_fn(6, cols, |_, _| rng.random_range(-1.0..1.0)));
    }
    // Damped least squares solves its normal equations (J^T J + mu^2 I) q_dot = J^T v, on the
    // fixed-size path (six joints) and the general one.
    for cols in [5, 6, 7] {
        let j = DMatrix::from_fn(6, cols, |_, _| rng.random_range(-1.0..1.0));
        let v = Vector6::from_fn(|_, _| rng.random_range(-1.0..1.0));
        let mu = 0.05;
        let q_dot = TaskJacobian { j: j.clone() }.dls(&v, mu);
        let lhs = (j.transpose() * &j + DMatrix::identity(cols, cols) * mu * mu) * &q_dot;
        let rhs = j.transpose() * DVector::from_column_slice(v.as_slice());
        assert!((lhs - &rhs).norm() <= 1e-9 * (1.0 + rhs.norm()), "{cols} joints");
    }
    // A singular J: infinite condition, zero manipulability.
    let mut j = DMatrix::from_fn(6, 6, |_, _| rng.random_range(-1.0..1.0));
    let c0 = j.column(0).clone_owned();
    j.set_column(1, &c0);
    let (w, cond) = TaskJacobian { j }.manipulability_and_condition();
    assert!(w < 1e-6 && cond > 1e6, "w {w} cond {cond}");
}

#[test]
fn kinematic_mode_tracks_the_commanded_camera_twist() {
    // The default period and damping: the plant holds the twist over the period (midpoint rule).
    let mut arm = arm(Dynamics::Kinematic, &UR5E_HOME);
    let dt = arm.config.control_period;
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut worst = 0.0f64;
    for _ in 0..50 {
        let v = Vector6::from_fn(|i, _| rng.random_range(-1.0..1.0) * if i < 3 { 0.1 } else { 0.3 });
        let before = arm.camera_pose();
        let report = arm.step(&ArmCommand::CameraTwist(v));
        assert!(report.saturation == 1.0 && !report.joint_limits.iter().any(|h| *h));
        let measured = delta(&before, &arm.camera_pose()) / dt;
        worst = worst.max((measured - v).norm() / v.norm());
        assert!(
            (measured - v).norm() <= 1e-3 * v.norm(),
            "measured {measured} vs commanded {v}"
        );
    }
    eprintln!("kinematic twist tracking: worst relative error {worst:.2e}");
}

fn joints(v: &[f64]) -> ArmCommand {
    ArmCommand::JointVelocities(DVector::from_row_slice(v))
}

#[test]
fn joint_position_limits_hold_in_both_modes_under_commands_past_them() {
    for (dynamics, config) in plants() {
        // Start 0.2 rad inside the upper limits.
        let mut arm = Arm::new(model(), config, &[], &UR5E_HOME).unwrap();
        let limits = arm.model().limits.clone();
        let start: Vec<f64> = limits.iter().map(|l| l.upper - 0.2).collect();
        arm.set_configuration(&start);
        let mut hit = vec![false; 6];
        let mut worst = 0.0f64;
        for _ in 0..100 {
            let r = arm.step(&joints(&[3.0; 6]));
            for (h, x) in hit.iter_mut().zip(&r.joint_limits) {
                *h |= *x;
            }
            for (q, l) in r.q.iter().zip(&limits) {
                worst = worst.max(q - l.upper).max(l.lower - q);
            }
        }
        eprintln!("{dynamics}: worst overshoot past a limit {worst:.2e} rad");
        assert!(worst <= 0.01, "{dynamics}: overshoot {worst} rad");
        assert!(
            hit.iter().all(|h| *h),
            "{dynamics}: every joint was pushed into its limit: {hit:?}"
        );
        // And back down past the lower limits.
        for _ in 0..200 {
            let r = arm.step(&joints(&[-3.0; 6]));
            for (q, l) in r.q.iter().zip(&limits) {
                assert!(*q >= l.lower - 0.01, "{dynamics}: q {q} below {}", l.lower);
            }
        }
        let q = arm.q();
        assert!(
            q.iter().zip(&limits).all(|(q, l)| (q - l.lower).abs() < 0.01),
            "{dynamics}: resting on the lower limits: {q:?}"
        );
    }
}

#[test]
fn joint_velocity_limits_are_kept_by_one_common_factor() {
    for (dynamics, config) in plants() {
        let mut arm = Arm::new(model(), config, &[], &UR5E_HOME).unwrap();
        let limits = arm.model().limits.clone();
        // A twist far beyond what the joints can do: the direction is kept, the size is cut.
        let v = Vector6::new(2.0, -1.0, 1.5, 3.0, 0.0, -2.0);
        let r = arm.step(&ArmCommand::CameraTwist(v));
        assert!(r.saturation > 1.0);
        let cut = r
            .q_dot_command
            .iter()
            .zip(&limits)
            .map(|(q, l)| q.abs() / l.velocity)
            .fold(0.0, f64::max);
        assert!(
            (cut - 1.0).abs() < 1e-9,
            "{dynamics}: the fastest joint runs at its limit ({cut})"
        );
        for _ in 0..50 {
            let r = arm.step(&joints(&[10.0, -10.0, 10.0, -10.0, 10.0, -10.0]));
            for (qd, l) in r.q_dot.iter().zip(&limits) {
                assert!(
                    qd.abs() <= l.velocity * (1.0 + 1e-6),
                    "{dynamics}: |q_dot| {qd} above {}",
                    l.velocity
                );
            }
            if r.joint_limits.iter().any(|h| *h) {
                break;
            }
        }
    }
}

#[test]
fn dynamic_mode_holds_its_pose_under_gravity_and_tracks_commands() {
    for (name, config) in plants().into_iter().skip(1) {
        let steps = |seconds: f64| (seconds / config.control_period).round() as usize;
        let mut arm = Arm::new(model(), config.clone(), &[], &UR5E_HOME).unwrap();
        for _ in 0..steps(2.0) {
            arm.step(&joints(&[0.0; 6]));
        }
        let sag = arm
            .q()
            .iter()
            .zip(&UR5E_HOME)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        eprintln!("{name}: drift after 2 s at rest {sag:.2e} rad");
        assert!(sag < 0.01, "{name}: sag after 2 s: {sag} rad");
        // A constant joint velocity for 1 s: the arm lags, then follows.
        let v = [0.3, -0.2, 0.25, 0.4, -0.3, 0.5];
        for _ in 0..steps(1.0) {
            arm.step(&joints(&v));
        }
        let err = arm
            .q()
            .iter()
            .zip(UR5E_HOME.iter().zip(&v))
            .map(|(q, (h, v))| (q - (h + v)).abs())
            .fold(0.0, f64::max);
        assert!(err < 0.02, "{name}: tracking error after 1 s: {err} rad");
    }
}

#[test]
fn torque_limits_bind_a_weak_arm_sags() {
    // The same arm with 2 N m drives cannot hold its own weight at the shoulder.
    let text = servoarena_env::plant::arm::UR5E_URDF.replace("effort=\"150\"", "effort=\"2\"");
    let model = Arc::new(ArmModel::load(&UrdfSource::Text(text), "tool0").unwrap());
    let config = ArmConfig {
        dynamics: Dynamics::Dynamic,
        ..ArmConfig::default()
    };
    let mut arm = Arm::new(model, config, &[], &UR5E_HOME).unwrap();
    let (mut prev, mut fastest) = (arm.q()[1], 0.0f64);
    for _ in 0..10 {
        arm.step(&joints(&[0.0; 6]));
        fastest = fastest.max((arm.q()[1] - prev).abs());
        prev = arm.q()[1];
    }
    assert!(
        (arm.q()[1] - UR5E_HOME[1]).abs() > 0.05,
        "the shoulder falls: {}",
        arm.q()[1]
    );
    // Falling, it still keeps to its velocity rating: at most pi rad/s over each 0.04 s period.
    assert!(
        fastest <= std::f64::consts::PI * 0.04 + 1e-6,
        "fastest fall per period {fastest}"
    );
}

#[test]
fn driving_the_camera_into_the_table_is_a_collision() {
    let mut arm = arm(Dynamics::Kinematic, &UR5E_HOME);
    assert_eq!(arm.collision(), None);
    let mut hit = None;
    for _ in 0..200 {
        // The camera looks down at home: +z of the camera is down.
        let r = arm.step(&ArmCommand::CameraTwist(Vector6::new(0.0, 0.0, 0.3, 0.0, 0.0, 0.0)));
        if r.collision.is_some() {
            hit = r.collision;
            break;
        }
    }
    assert_eq!(hit.as_deref(), Some("table"));
    // The camera's height when it hit is near the table top (-0.07 m) plus the tool's size.
    let z = arm.camera_pose().translation.z;
    assert!(z < 0.1, "camera at z = {z}");
}

const TWO_LINK: &str = r#"<robot name="two">
  <link name="base"/>
  <link name="a"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.25 0 0"/><geometry><box size="0.5 0.05 0.05"/></geometry></collision></link>
  <link name="b"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><origin xyz="0 0 0.5"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="10" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0.5 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="10" velocity="1"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="b"/><child link="tip"/><origin xyz="0.3 0 0"/></joint>
</robot>"#;

#[test]
fn a_users_urdf_loads_with_its_end_effector_and_limits() {
    let model = Arc::new(ArmModel::load(&UrdfSource::Text(TWO_LINK.into()), "tip").unwrap());
    assert_eq!(model.names, ["j1", "j2"]);
    assert_eq!(model.limits[0].velocity, 1.0);
    let arm = Arm::new(model, ArmConfig::default(), &[], &[0.0, 0.0]).unwrap();
    // tip = base + (0, 0, 0.5) + (0.5, 0, 0) + (0.3, 0, 0): the squeezed fixed link is composed.
    let p = arm.end_effector_pose().translation.vector;
    assert!((p - nalgebra::Vector3::new(0.8, 0.0, 0.5)).norm() < 1e-6, "{p}");
    assert_eq!(arm.jacobian().j.ncols(), 2);
}

const LAST_JOINT: &str =
    r#"<joint name="tip_joint" type="fixed"><parent link="b"/><child link="tip"/><origin xyz="0.3 0 0"/></joint>"#;

fn joint(name: &str, kind: &str, parent: &str, child: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/></joint>"#
    )
}

/// Two links, each the other's parent.
fn loop_of(kind: &str) -> UrdfSource {
    let joints = joint("j", kind, "tip", "base") + &joint("k", kind, "base", "tip");
    UrdfSource::Text(format!(
        r#"<robot name="r"><link name="base"/><link name="tip"/>{joints}</robot>"#
    ))
}

/// Each bad URDF is refused with an error, in a bounded time (a joint loop must not hang the parse).
#[test]
fn bad_urdfs_are_errors_not_panics() {
    // TWO_LINK with one edit.
    let edited = |from: &str, to: &str| UrdfSource::Text(TWO_LINK.replace(from, to));
    let cases = [
        ("not xml", UrdfSource::Text("<robot".into()), "tip"),
        ("no such link", UrdfSource::Text(TWO_LINK.into()), "gripper"),
        (
            "missing link",
            edited("<child link=\"b\"/>", "<child link=\"zz\"/>"),
            "tip",
        ),
        ("no limits", edited("velocity=\"1\"", "velocity=\"0\""), "tip"),
        ("continuous", edited("type=\"revolute\"", "type=\"continuous\""), "tip"),
        ("root", UrdfSource::Text(TWO_LINK.into()), "base"),
        ("a loop of revolute joints", loop_of("revolute"), "tip"),
        ("a loop of fixed joints", loop_of("fixed"), "tip"),
        (
            "a loop below the root",
            edited(
                "<parent link=\"a\"/><child link=\"b\"/>",
                "<parent link=\"tip\"/><child link=\"b\"/>",
            ),
            "tip",
        ),
        (
            "a joint from a link to itself",
            edited(
                LAST_JOINT,
                &(LAST_JOINT.to_string() + &joint("self", "fixed", "tip", "tip")),
            ),
            "tip",
        ),
        (
            "a negative cylinder",
            UrdfSource::Text(UR5E_URDF.replacen("length=\"", "length=\"-", 1)),
            "tool0",
        ),
        (
            "a NaN mass",
            edited("<mass value=\"1\"/>", "<mass value=\"NaN\"/>"),
            "tip",
        ),
        (
            "a zero box",
            edited("size=\"0.5 0.05 0.05\"", "size=\"0.5 0 0.05\""),
            "tip",
        ),
        (
            "a NaN joint origin",
            edited("<origin xyz=\"0.5 0 0\"/>", "<origin xyz=\"NaN 0 0\"/>"),
            "tip",
        ),
        (
            "a zero axis",
            edited("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"0 0 0\"/>"),
            "tip",
        ),
        (
            "a link with two parents",
            edited(
                LAST_JOINT,
                &(LAST_JOINT.to_string() + &joint("second", "fixed", "a", "tip")),
            ),
            "tip",
        ),
    ];
    for (what, source, ee) in cases {
        let r = ArmModel::load(&source, ee);
        eprintln!("{what}: {:?}", r.as_ref().err());
        assert!(r.is_err(), "{what}: {:?}", r.map(|m| m.names));
    }
    // A step's work grows with the joints the camera rides on: at most 12.
    let mass =
        r#"<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>"#;
    let links: String = (0..=13)
        .map(|k| format!(r#"<link name="l{k}">{mass}</link>"#))
        .collect();
    let joints: String = (0..13)
        .map(|k| joint(&format!("j{k}"), "revolute", &format!("l{k}"), &format!("l{}", k + 1)))
        .collect();
    let long = UrdfSource::Text(format!(r#"<robot name="long">{links}{joints}</robot>"#));
    let r = ArmModel::load(&long, "l13");
    assert!(matches!(r, Err(ArmError::Invalid(_))), "{:?}", r.map(|m| m.names));
    let model = model();
    // Nor may one control period ask for more than 1000 solver passes.
    let heavy = ArmConfig {
        dynamics: Dynamics::Dynamic,
        physics_dt: 0.04 / 1000.0,
        solver_iterations: 50,
        ..ArmConfig::default()
    };
    assert!(matches!(
        Arm::new(model.clone(), heavy, &[], &UR5E_HOME),
        Err(ArmError::Invalid(_))
    ));
    let bad = ArmConfig {
        control_period: -1.0,
        ..ArmConfig::default()
    };
    assert!(matches!(
        Arm::new(model.clone(), bad, &[], &UR5E_HOME),
        Err(ArmError::Invalid(_))
    ));
    assert!(Arm::new(model, ArmConfig::default(), &[], &[0.0; 5]).is_err());
}

#[test]
fn reach_puts_the_camera_at_a_requested_pose_or_says_it_cannot() {
    let mut arm = arm(Dynamics::Kinematic, &UR5E_HOME);
    let home = arm.camera_pose();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for _ in 0..20 {
        let d = Vector6::from_fn(|i, _| rng.random_range(-1.0..1.0) * if i < 3 { 0.1 } else { 0.3 });
        let goal = home * servoarena_env::geometry::exp_twist(&d, 1.0);
        arm.set_configuration(&UR5E_HOME);
        arm.reach(&goal).unwrap();
        assert!(log_twist(&(arm.camera_pose().inverse() * goal)).norm() < 1e-5);
    }
    // Two metres away is out of reach: an error, and the arm is where it was.
    let mut far = home;
    far.translation.vector.x += 2.0;
    arm.set_configuration(&UR5E_HOME);
    assert!(arm.reach(&far).is_err());
    assert_eq!(arm.q(), UR5E_HOME);
}
