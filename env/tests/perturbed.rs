//! The perturbed tier's real loop: per-episode miscalibration and radius errors, pixel noise
//! that the score does not read, and the latency of images and commands; their draws, their
//! bounds and their determinism.

use servoarena_env::geometry::PoseVector;
use servoarena_env::{
    control::Task,
    episode::{Env, ResetOptions},
    scenario::{EnvSpec, Perturbations, make_spec},
};

fn perturbed(target: &str) -> EnvSpec {
    make_spec(&format!("{target}-FreeCamera-Perturbed-v1")).unwrap()
}

/// An explicit start a little off the desired pose, so that episodes can be compared step for
/// step whatever the perturbations' draws consumed of the seed.
fn near_start() -> ResetOptions {
    ResetOptions {
        initial: Some(PoseVector {
            t: [0.02, -0.01, 0.03],
            tu: [0.05, -0.04, 0.1],
        }),
        ..Default::default()
    }
}

#[test]
fn each_episode_draws_its_own_calibration_within_the_bounds() {
    let spec = perturbed("ThreePoints");
    let truth = spec.camera.intrinsics;
    let b = spec.perturbations.unwrap().calibration;
    let mut env = Env::new(spec).unwrap();
    let (mut lo, mut hi) = ([f64::INFINITY; 4], [f64::NEG_INFINITY; 4]);
    let mut s_stars = Vec::new();
    for seed in 0..60 {
        let (obs, _) = env.reset(Some(seed), &ResetOptions::default()).unwrap();
        let k = obs.view.camera.intrinsics;
        let rel = [
            k.px / truth.px - 1.0,
            k.py / truth.py - 1.0,
            k.u0 / truth.u0 - 1.0,
            k.v0 / truth.v0 - 1.0,
        ];
        for (i, (r, bound)) in rel.iter().zip([b.px, b.py, b.u0, b.v0]).enumerate() {
            assert!(r.abs() <= bound + 1e-12, "seed {seed}: parameter {i} off by {r}");
            (lo[i], hi[i]) = (lo[i].min(*r), hi[i].max(*r));
        }
        s_stars.push(obs.s_star.clone());
    }
    // The draws spread over the box, and the desired image is read with each episode's camera.
    for i in 0..4 {
        assert!(
            lo[i] < -0.15 && hi[i] > 0.15,
            "parameter {i} spans [{}, {}]",
            lo[i],
            hi[i]
        );
    }
    s_stars.dedup();
    assert_eq!(s_stars.len(), 60);
}

#[test]
fn the_sphere_radius_the_controller_is_told_is_off_by_up_to_the_factor() {
    let spec = perturbed("Sphere");
    let (radius, factor) = (
        spec.target.build().ball.unwrap().radius,
        spec.perturbations.unwrap().radius,
    );
    let mut env = Env::new(spec).unwrap();
    let (mut lo, mut hi) = (f64::INFINITY, 0f64);
    for seed in 0..60 {
        env.reset(Some(seed), &ResetOptions::default()).unwrap();
        let bounds = env.action_bounds();
        let told = Task::of(&env, &bounds).unwrap().target.ball.unwrap().radius / radius;
        assert!(
            (1.0 / factor - 1e-12..=factor + 1e-12).contains(&told),
            "seed {seed}: R^/R = {told}"
        );
        (lo, hi) = (lo.min(told), hi.max(told));
        // The true target is untouched.
        assert_eq!(env.target().ball.unwrap().radius, radius);
    }
    assert!(lo < 0.7 && hi > 1.4, "R^/R spans [{lo}, {hi}]");
}

#[test]
fn images_arrive_late_and_commands_are_applied_late() {
    // Latency alone, fixed: images two periods late, commands one period late.
    let mut late = perturbed("ThreePoints");
    late.pixel_noise = 0.0;
    late.perturbations = Some(Perturbations {
        calibration: servoarena_env::camera::Intrinsics {
            px: 0.0,
            py: 0.0,
            u0: 0.0,
            v0: 0.0,
        },
        radius: 1.0,
        image_latency: [2, 2],
        command_latency: 1,
    });
    let mut prompt = late.clone();
    prompt.perturbations = Some(Perturbations {
        image_latency: [0, 0],
        command_latency: 0,
        ..late.perturbations.unwrap()
    });
    let (mut a, mut b) = (Env::new(late).unwrap(), Env::new(prompt).unwrap());
    let (a0, _) = a.reset(Some(3), &near_start()).unwrap();
    let (b0, _) = b.reset(Some(3), &near_start()).unwrap();
    assert_eq!(a0.s, b0.s);
    let action = |k: usize| {
        vec![
            0.01 * (k as f64).cos(),
            0.02,
            -0.01,
            0.03,
            -0.02 * (k as f64).sin(),
            0.05,
        ]
    };
    // b gets each command when a's is applied: one step later, zero first.
    let mut seen = vec![b0.s.clone()];
    b.step(&[0.0; 6]).map(|s| seen.push(s.obs.s)).unwrap();
    for k in 1..40 {
        let sa = a.step(&action(k)).unwrap();
        assert_eq!(
            a.camera_pose(),
            b.camera_pose(),
            "step {k}: a applies what b was sent a step later"
        );
        // a sees at step k the image b saw at step k - 2 (the start's until then).
        assert_eq!(sa.obs.s, seen[k.saturating_sub(2)], "step {k}");
        let sb = b.step(&action(k)).unwrap();
        seen.push(sb.obs.s);
    }
    // What is in flight is part of the state: equal poses, different hashes.
    assert_ne!(a.state_hash(), b.state_hash());
}

#[test]
fn success_reads_the_image_without_its_noise() {
    let spec = perturbed("Sphere");
    let mut env = Env::new(spec).unwrap();
    let at_desired = ResetOptions {
        initial: Some(PoseVector {
            t: [0.0; 3],
            tu: [0.0; 3],
        }),
        ..Default::default()
    };
    for seed in 0..10 {
        let (obs, info) = env.reset(Some(seed), &at_desired).unwrap();
        // The controller's s is noisy (0.5 px on a sphere's centre is e^2 ~ 1e-4 already)...
        assert_ne!(obs.s, obs.s_star, "seed {seed}");
        // ...the score is not.
        assert!(info.e2 < 1e-20, "seed {seed}: e2 = {}", info.e2);
    }
}

#[test]
fn perturbed_episodes_repeat_with_their_seed_and_stay_in_the_observation_space() {
    for target in ["ThreePoints", "FourPoints", "Sphere", "CCTarget", "SpecialSphere"] {
        let spec = perturbed(target);
        let (mut a, mut b) = (Env::new(spec.clone()).unwrap(), Env::new(spec).unwrap());
        let (low, high) = a.observation_bounds();
        for seed in 0..4 {
            let (oa, _) = a.reset(Some(seed), &ResetOptions::default()).unwrap();
            let (ob, _) = b.reset(Some(seed), &ResetOptions::default()).unwrap();
            assert_eq!(oa.vector(), ob.vector());
            let mut law = servoarena_env::control::LawController::default_for(a.spec().feature.clone());
            let bounds = a.action_bounds();
            servoarena_env::control::Controller::reset(&mut law, &Task::of(&a, &bounds).unwrap()).unwrap();
            let mut obs = oa;
            for _ in 0..150 {
                let x = obs.vector();
                assert!(
                    x.iter()
                        .zip(low.iter().zip(&high))
                        .all(|(v, (l, h))| (*l as f32) <= *v && *v <= (*h as f32)),
                    "{target} seed {seed}: observation outside its bounds"
                );
                let act = servoarena_env::control::Controller::act(&mut law, &obs).unwrap_or(vec![0.0; 6]);
                let (sa, sb) = (a.step(&act).unwrap(), b.step(&act).unwrap());
                assert_eq!(sa.info.state_hash, sb.info.state_hash, "{target} seed {seed}");
                obs = sa.obs;
                if sa.terminated || sa.truncated {
                    break;
                }
            }
        }
    }
}

#[test]
fn perturbations_out_of_their_ranges_are_refused() {
    let good = perturbed("Sphere");
    let p = good.perturbations.unwrap();
    let mut cases = Vec::new();
    let mut calibration = p.calibration;
    calibration.px = 0.95;
    cases.push(Perturbations { calibration, ..p });
    cases.push(Perturbations { radius: 0.5, ..p });
    cases.push(Perturbations { radius: f64::NAN, ..p });
    cases.push(Perturbations {
        image_latency: [2, 1],
        ..p
    });
    cases.push(Perturbations {
        command_latency: 10_000,
        ..p
    });
    for bad in cases {
        let spec = EnvSpec {
            perturbations: Some(bad),
            ..good.clone()
        };
        assert!(Env::new(spec).is_err(), "{bad:?} was accepted");
    }
    assert!(Env::new(good).is_ok());
}

#[test]
fn every_perturbed_id_resets_on_every_public_seed() {
    // A start the controller's camera cannot read (a mark it sees on the ball's rim) is redrawn,
    // not an error: the suites' seeds must all reset.
    for target in ["ThreePoints", "FourPoints", "Sphere", "CCTarget", "SpecialSphere"] {
        let mut env = Env::new(perturbed(target)).unwrap();
        for seed in 0..100 {
            let (obs, info) = env
                .reset(Some(seed), &ResetOptions::default())
                .unwrap_or_else(|e| panic!("{target} seed {seed}: {e}"));
            assert!(
                info.e2.is_finite() && obs.s.iter().all(|x| x.is_finite()),
                "{target} seed {seed}"
            );
        }
    }
}
