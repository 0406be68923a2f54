//! How starts are drawn beyond v1's box: rotations uniform over SO(3), a share of starts near
//! the visibility boundary, and certification by the privileged reference (ground-truth PBVS):
//! the draw, the rejection, the certification and their determinism.

use servoarena_env::features::FeatureSet;
use servoarena_env::geometry::PoseVector;
use servoarena_env::task::{Env, EnvSpec, LawController, NearBoundary, ResetOptions, Rotations, drive, make_spec};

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

/// Whether ground-truth PBVS reaches the desired pose from the start the env is in.
fn pbvs_reaches(env: &Env) -> bool {
    let mut spec = env.spec().clone();
    spec.feature = FeatureSet::Pbvs;
    let mut reference = Env::new(spec).unwrap();
    let start = env.desired_camera_pose().inverse() * env.camera_pose().unwrap();
    let options = ResetOptions {
        initial: Some(PoseVector::from_pose(&start)),
        ..Default::default()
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
