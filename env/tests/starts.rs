//! How starts are drawn beyond v1's box: rotations uniform over SO(3), a share of starts near
//! the visibility boundary, the arm's joints drawn about home with a share near their limits or
//! about a home near the wrist singularity, and certification by the privileged reference
//! (ground-truth PBVS): the draw, the rejection, the certification and their determinism, on the
//! tiers and beside them; and the laws the tiers separate.

use servoarena_env::eval::Builtin;
use servoarena_env::features::FeatureSet;
use servoarena_env::geometry::PoseVector;
use servoarena_env::plant::arm::UR5E_HOME;
use servoarena_env::{
    control::{LawController, drive, run_episode},
    episode::{Env, EnvError, ResetOptions},
    scenario::{EnvSpec, NearBoundary, Rotations, make_spec},
};

/// ThreePoints on the free camera with starts drawn over any orientation in a 0.3 m box.
fn wide(near: Option<NearBoundary>, certified: bool) -> EnvSpec {
    let mut spec = make_spec("ThreePoints-FreeCamera-v1").unwrap();
    spec.initial.translation = [0.3; 3];
    spec.initial.rotation = std::f64::consts::PI;
    spec.initial.orientation = Rotations::Uniform;
    spec.initial.near_boundary = near;
    spec.initial.certified = certified;
    spec
}

/// Two envs of a registered id, to check that a seed repeats its start.
fn twins(id: &str) -> (Env, Env) {
    let env = || Env::new(make_spec(id).unwrap()).unwrap();
    (env(), env())
}

/// Whether ground-truth PBVS reaches the desired pose from the start the env is in (on the
/// ideal loop, and from the same joint angles on an arm).
fn pbvs_reaches(env: &Env) -> bool {
    pbvs_reaches_from(env, None)
}

fn pbvs_reaches_from(env: &Env, q: Option<Vec<f64>>) -> bool {
    let mut spec = env.spec().clone();
    spec.feature = FeatureSet::Pbvs;
    spec.perturbations = None;
    spec.pixel_noise = 0.0;
    let mut reference = Env::new(spec).unwrap();
    let start = env.desired_camera_pose().inverse() * env.camera_pose().unwrap();
    let options = match q {
        Some(q) => ResetOptions {
            q: Some(q),
            ..Default::default()
        },
        None => ResetOptions {
            initial: Some(PoseVector::from_pose(&start)),
            ..Default::default()
        },
    };
    let mut law = LawController::default_for(FeatureSet::Pbvs);
    drive(&mut reference, &mut law, 0, &options, |_, _| {})
        .unwrap()
        .info
        .is_success
}

#[test]
fn wide_starts_take_any_orientation_and_repeat_with_their_seed() {
    let (mut a, mut b) = (
        Env::new(wide(None, false)).unwrap(),
        Env::new(wide(None, false)).unwrap(),
    );
    let mut large = 0;
    for seed in 0..40 {
        a.reset(Some(seed), &ResetOptions::default()).unwrap();
        b.reset(Some(seed), &ResetOptions::default()).unwrap();
        assert_eq!(a.state_hash(), b.state_hash(), "seed {seed}");
        let start = a.desired_camera_pose().inverse() * a.camera_pose().unwrap();
        large += (start.rotation.angle() > 60f64.to_radians()) as usize;
    }
    // Rolls about the line of sight are free, so visible starts often turn far from the desired
    // orientation; v1 never passes 20 degrees.
    assert!(large >= 8, "{large} of 40 starts turned by more than 60 degrees");
}

#[test]
fn near_boundary_starts_see_the_target_close_to_the_border() {
    let near = NearBoundary {
        share: 1.0,
        within: 40.0,
    };
    let mut env = Env::new(wide(Some(near), false)).unwrap();
    let margin = env.spec().initial.margin;
    let (w, h) = (env.spec().camera.width, env.spec().camera.height);
    for seed in 0..30 {
        let (obs, _) = env.reset(Some(seed), &ResetOptions::default()).unwrap();
        let gap = obs
            .view
            .points
            .iter()
            .map(|m| {
                let px = obs.view.camera.to_pixel(m);
                px.x.min(w - px.x).min(px.y).min(h - px.y)
            })
            .fold(f64::INFINITY, f64::min);
        assert!(
            (margin..margin + near.within + 1e-9).contains(&gap),
            "seed {seed}: the closest point is {gap} px from the border"
        );
    }
}

#[test]
fn certified_starts_are_those_the_reference_solves() {
    // Uncertified wide starts include some the reference cannot solve (the target leaves the
    // image on the way); certified ones exclude them, and repeat with their seed.
    let mut raw = Env::new(wide(None, false)).unwrap();
    let unsolved = (0..60)
        .filter(|s| {
            raw.reset(Some(*s), &ResetOptions::default()).unwrap();
            !pbvs_reaches(&raw)
        })
        .count();
    assert!(unsolved > 0, "the wide draw needs certification at all");
    let (mut a, mut b) = (Env::new(wide(None, true)).unwrap(), Env::new(wide(None, true)).unwrap());
    for seed in 0..30 {
        a.reset(Some(seed), &ResetOptions::default()).unwrap();
        assert!(
            pbvs_reaches(&a),
            "seed {seed}: a certified start the reference does not solve"
        );
        b.reset(Some(seed), &ResetOptions::default()).unwrap();
        assert_eq!(a.state_hash(), b.state_hash());
    }
    // An explicit start is taken as given, certified or not.
    let far = ResetOptions {
        initial: Some(PoseVector {
            t: [0.0, 0.0, 0.0],
            tu: [0.0, 0.0, 3.0],
        }),
        ..Default::default()
    };
    a.reset(Some(0), &far).unwrap();
}

#[test]
fn roll_starts_turn_about_the_optical_axis_only_up_to_pi() {
    let (mut a, mut b) = twins("FourPoints-FreeCamera-Roll-v1");
    let mut past_150 = 0;
    for seed in 0..60 {
        a.reset(Some(seed), &ResetOptions::default()).unwrap();
        b.reset(Some(seed), &ResetOptions::default()).unwrap();
        assert_eq!(a.state_hash(), b.state_hash(), "seed {seed}");
        let start = a.desired_camera_pose().inverse() * a.camera_pose().unwrap();
        assert!(start.translation.vector.norm() < 1e-12);
        let (axis, angle) = start.rotation.axis_angle().unwrap();
        assert!(axis.z.abs() > 1.0 - 1e-9, "seed {seed}: turned about {axis:?}");
        assert!(angle <= std::f64::consts::PI + 1e-12);
        past_150 += (angle > 150f64.to_radians()) as usize;
        assert!(
            pbvs_reaches(&a),
            "seed {seed}: a certified start the reference does not solve"
        );
    }
    assert!(past_150 > 0, "the draw reaches the angles where s_pp retreats");
}

/// Successes of the built-in `name` on seeds 0..n of `id`.
fn successes(id: &str, name: &str, n: u64) -> usize {
    let mut env = Env::new(make_spec(id).unwrap()).unwrap();
    let mut law = Builtin::parse(name, env.spec()).unwrap().controller();
    (0..n)
        .filter(|s| run_episode(&mut env, law.as_mut(), *s).unwrap().summary.is_success)
        .count()
}

/// The tiers separate the laws where the papers say they should: s_sp above s_pp under large
/// rotations about the optical axis (T-RO 2011 §IV-A), s_n above s_cc over wide starts (T-RO
/// 2009 Table I).
#[test]
fn the_tiers_separate_the_laws_the_papers_separate() {
    let n = 40;
    let (sp, pp) = (
        successes("ThreePoints-FreeCamera-Roll-v1", "s_sp", n),
        successes("ThreePoints-FreeCamera-Roll-v1", "s_pp", n),
    );
    assert!(sp == n as usize && pp + 4 <= sp, "roll: s_sp {sp}, s_pp {pp} of {n}");
    let (sn, cc) = (
        successes("CCTarget-FreeCamera-Wide-v1", "s_n", n),
        successes("CCTarget-FreeCamera-Wide-v1", "s_cc", n),
    );
    assert!(sn >= 38 && cc + 4 <= sn, "wide: s_n {sn}, s_cc {cc} of {n}");
}

/// The perturbed tier costs the laws what the ideal loop gave them, on the same starts: with
/// depths known only at the desired pose s_sp loses most wide starts (T-RO 2011 eq. (25)'s
/// approximation), and the ground-truth reference, which needs no depth, still solves nearly all.
/// PBVS on poses estimated from the image matches the reference on the ideal loop and loses
/// most starts on the perturbed one, where noise, calibration errors and latency reach its pose.
#[test]
fn the_perturbed_loop_costs_the_laws_what_the_ideal_one_gave() {
    let n = 40;
    let ideal = successes("ThreePoints-FreeCamera-Wide-v1", "s_sp", n);
    let perturbed = successes("ThreePoints-FreeCamera-Perturbed-v1", "s_sp", n);
    let oracle = successes("ThreePoints-FreeCamera-Perturbed-v1", "pbvs", n);
    assert!(
        ideal >= 38 && perturbed <= 20,
        "s_sp: ideal {ideal}, perturbed {perturbed} of {n}"
    );
    assert!(oracle >= 38, "pbvs on the perturbed loop: {oracle} of {n}");
    let (pnp_ideal, pnp_perturbed) = (
        successes("ThreePoints-FreeCamera-Wide-v1", "pbvs_pnp", n),
        successes("ThreePoints-FreeCamera-Perturbed-v1", "pbvs_pnp", n),
    );
    assert!(
        pnp_ideal == n as usize && pnp_perturbed <= 20,
        "pbvs_pnp: ideal {pnp_ideal}, perturbed {pnp_perturbed} of {n}"
    );
}

/// The joint angles an arm env starts at, after a reset with `seed`.
fn start_q(env: &mut Env, seed: u64) -> Vec<f64> {
    let (_, info) = env.reset(Some(seed), &ResetOptions::default()).unwrap();
    info.arm.expect("an arm env reports its joints").q
}

/// Whether some joint is within `within` rad of the built-in arm's limits (+-pi on every joint).
fn near_a_limit(q: &[f64], within: f64) -> bool {
    q.iter().any(|x| std::f64::consts::PI - x.abs() <= within)
}

#[test]
fn joint_starts_keep_their_spread_and_limits_reach_the_limits_and_repeat_with_their_seed() {
    // The real loop's tier draws its calibration first, then the same distribution of joints.
    for id in ["ThreePoints-Arm-Joints-v1", "FourPoints-Arm-JointsPerturbed-v1"] {
        joint_starts_of(id);
    }
}

fn joint_starts_of(id: &str) {
    let (mut a, mut b) = twins(id);
    let joints = a.spec().initial.joints.clone().expect("the joints tier draws joints");
    let (mut near, mut far_roll) = (0, 0);
    for seed in 0..40 {
        let q = start_q(&mut a, seed);
        assert_eq!(q, start_q(&mut b, seed), "seed {seed}");
        assert_eq!(a.state_hash(), b.state_hash(), "seed {seed}");
        for (i, ((q, h), s)) in q.iter().zip(UR5E_HOME).zip(&joints.spread).enumerate() {
            assert!((q - h).abs() <= s + 1e-12, "{id} seed {seed}: joint {i} at {q}");
            assert!(
                q.abs() <= std::f64::consts::PI,
                "{id} seed {seed}: joint {i} past its limit"
            );
        }
        // The wrist singularity (q5 = 0 or -pi) turns the optical axis horizontal: a start that
        // sees the target lying under the camera stays far from it.
        let to_singular = q[4].abs().min((q[4] + std::f64::consts::PI).abs());
        assert!(to_singular > 45f64.to_radians(), "{id} seed {seed}: q5 = {}", q[4]);
        near += near_a_limit(&q, joints.near_limit) as usize;
        far_roll += (q[5].abs() > 150f64.to_radians()) as usize;
        assert!(
            pbvs_reaches_from(&a, Some(q)),
            "seed {seed}: a certified start the reference does not solve"
        );
    }
    // Three starts in ten are drawn near a limit, and a uniform last joint adds about one in ten.
    assert!((8..=28).contains(&near), "{near} of 40 starts near a limit");
    assert!(
        far_roll >= 6,
        "{far_roll} of 40 starts with the last joint past 150 degrees"
    );
}

#[test]
fn joint_starts_are_rejected_off_the_limits_and_certified() {
    let mut spec = make_spec("ThreePoints-Arm-Joints-v1").unwrap();
    let within = 10f64.to_radians();
    if let Some(j) = spec.initial.joints.as_mut() {
        (j.near_limit_share, j.near_limit) = (1.0, within);
    }
    let mut env = Env::new(spec.clone()).unwrap();
    for seed in 0..20 {
        let q = start_q(&mut env, seed);
        assert!(near_a_limit(&q, within), "seed {seed}: {q:?} is not near a limit");
    }
    // Uncertified, the same draw keeps starts the reference cannot solve.
    spec.initial.certified = false;
    let mut raw = Env::new(spec).unwrap();
    let unsolved = (0..40)
        .filter(|s| {
            let q = start_q(&mut raw, *s);
            !pbvs_reaches_from(&raw, Some(q))
        })
        .count();
    assert!(unsolved > 0, "the joint draw needs certification at all");
}

#[test]
fn joint_starts_need_an_arm_and_one_spread_per_joint() {
    let joints = make_spec("ThreePoints-Arm-Joints-v1").unwrap().initial.joints;
    let mut free = make_spec("ThreePoints-FreeCamera-v1").unwrap();
    free.initial.joints = joints.clone();
    assert!(free.validate().is_err(), "a free camera has no joints");
    let mut short = make_spec("ThreePoints-Arm-Joints-v1").unwrap();
    short.initial.joints.as_mut().unwrap().spread.pop();
    assert!(matches!(Env::new(short), Err(EnvError::Spec(_))));
    for (share, near) in [(1.5, 0.1), (0.5, 0.0), (0.5, f64::NAN)] {
        let mut bad = make_spec("ThreePoints-Arm-Joints-v1").unwrap();
        let j = bad.initial.joints.as_mut().unwrap();
        (j.near_limit_share, j.near_limit) = (share, near);
        assert!(bad.validate().is_err(), "share {share}, near_limit {near}");
    }
}

/// On the arm's joint starts the ideal loop separates the laws as the papers do (s_sp above
/// s_pp: the last joint turns the camera about its optical axis), and the perturbed loop costs
/// them most starts while the ground-truth reference still solves them.
#[test]
fn the_joints_tiers_separate_the_laws_and_the_perturbed_loop_costs_them() {
    let n = 40;
    let (sp, pp) = (
        successes("ThreePoints-Arm-Joints-v1", "s_sp", n),
        successes("ThreePoints-Arm-Joints-v1", "s_pp", n),
    );
    assert!(sp >= 38 && pp + 4 <= sp, "joints: s_sp {sp}, s_pp {pp} of {n}");
    let perturbed = successes("ThreePoints-Arm-JointsPerturbed-v1", "s_sp", n);
    let oracle = successes("ThreePoints-Arm-JointsPerturbed-v1", "pbvs", n);
    assert!(
        perturbed <= 20 && oracle >= 38,
        "perturbed: s_sp {perturbed}, pbvs {oracle} of {n}"
    );
}

#[test]
fn wrist_starts_lie_on_both_sides_of_the_wrist_singularity_and_repeat_with_their_seed() {
    let id = "ThreePoints-Arm-Wrist-v1";
    let (mut a, mut b) = twins(id);
    // The home's second wrist joint is 10 degrees from the singularity: the camera looks 10
    // degrees below the horizon.
    let axis = a.desired_camera_pose().rotation * nalgebra::Vector3::z();
    assert!(
        (axis.z + 10f64.to_radians().sin()).abs() < 1e-6,
        "optical axis {axis:?}"
    );
    let (mut positive, mut negative, mut within_10) = (0, 0, 0);
    for seed in 0..40 {
        let q = start_q(&mut a, seed);
        assert_eq!(q, start_q(&mut b, seed), "seed {seed}");
        assert_eq!(a.state_hash(), b.state_hash(), "seed {seed}");
        positive += (q[4] > 0.0) as usize;
        negative += (q[4] < 0.0) as usize;
        within_10 += (q[4].abs() < 10f64.to_radians()) as usize;
        assert!(
            pbvs_reaches_from(&a, Some(q)),
            "seed {seed}: a certified start the reference does not solve"
        );
    }
    assert!(
        positive >= 4 && negative >= 4 && within_10 >= 4,
        "q5 > 0: {positive}, < 0: {negative}, within 10 degrees of singular: {within_10} of 40"
    );
}

/// Near the wrist singularity the image-based laws drive the arm into it (cond(J) past
/// max_cond_j ends the episode) from starts the reference solves.
#[test]
fn the_wrist_tier_ends_image_based_laws_at_the_singularity() {
    let mut env = Env::new(make_spec("ThreePoints-Arm-Wrist-v1").unwrap()).unwrap();
    let mut law = Builtin::parse("s_pp", env.spec()).unwrap().controller();
    let singular = (0..40)
        .filter(|s| {
            let end = run_episode(&mut env, law.as_mut(), *s).unwrap().summary;
            end.reason.is_some_and(|r| r.code() == "singular")
        })
        .count();
    assert!(singular >= 2, "{singular} of 40 s_pp episodes ended singular");
    assert_eq!(successes("ThreePoints-Arm-Wrist-v1", "pbvs", 40), 40);
}
