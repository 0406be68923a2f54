//! Robustness envelopes against what must come out: the base scenario reproduced at zero, the
//! same starts at every magnitude, no envelope for a controller that ignores the image, the
//! oracle untouched by what it does not read, and latency narrowing a high gain's envelope as
//! delayed proportional control predicts.

use servoarena_env::control::{Event, drive};
use servoarena_env::episode::{Env, ResetOptions};
use servoarena_env::eval::{AxisEnvelope, Builtin, Suite, axis_envelopes, run_points};
use servoarena_env::scenario::{Axis, EnvSpec, Point, make_spec};

/// Each point's success count on `axes`, as envelopes.
fn envelopes(spec: &EnvSpec, controller: &str, axes: &[Axis], episodes: usize) -> Vec<AxisEnvelope> {
    let b = Builtin::parse(controller, spec).unwrap();
    let seeds = Suite::public(&spec.id, episodes).seeds;
    let runs = run_points(spec, axes, &seeds, &|| b.controller(), true, false, &|| {}).unwrap();
    let scores: Vec<(Point, usize, usize)> = runs
        .iter()
        .map(|(p, _, r)| (*p, r.iter().filter(|(m, _)| m.success).count(), r.len()))
        .collect();
    axis_envelopes(axes, &scores)
}

/// The state hash after reset and after every step of one episode.
fn hashes(spec: &EnvSpec, controller: &str, seed: u64) -> Vec<u64> {
    let mut env = Env::new(spec.clone()).unwrap();
    let mut c = Builtin::parse(controller, spec).unwrap().controller();
    let mut out = Vec::new();
    drive(&mut env, c.as_mut(), seed, &ResetOptions::default(), |env, _: Event| {
        out.push(env.state_hash().unwrap())
    })
    .unwrap();
    out
}

#[test]
fn an_axis_at_zero_is_the_base_run_and_every_magnitude_starts_where_the_base_does() {
    for id in ["ThreePoints-FreeCamera-v2", "Sphere-Arm-v2"] {
        let base = make_spec(id).unwrap();
        let seeds = Suite::public(id, 3).seeds;
        for axis in Axis::ALL {
            let zero = axis.apply(&base, 0.0).unwrap();
            assert_eq!(zero.hash(), base.hash(), "{id} {axis:?}");
            for &seed in &seeds {
                assert_eq!(
                    hashes(&zero, "default", seed),
                    hashes(&base, "default", seed),
                    "{id} {axis:?}"
                );
            }
            // Nothing an axis varies is drawn at reset: the same seed starts from the same pose.
            let far = *axis.grid().iter().max_by(|a, b| a.abs().total_cmp(&b.abs())).unwrap();
            let spec = axis.apply(&base, far).unwrap();
            for &seed in &seeds {
                let start = |s: &EnvSpec| {
                    let mut env = Env::new(s.clone()).unwrap();
                    env.reset(Some(seed), &ResetOptions::default()).unwrap();
                    env.camera_pose().unwrap()
                };
                assert_eq!(start(&spec), start(&base), "{id} {axis:?} {far}");
            }
        }
    }
}

#[test]
fn a_controller_that_ignores_the_image_has_no_envelope() {
    let base = make_spec("FourPoints-FreeCamera-v2").unwrap();
    for e in envelopes(&base, "zero", &Axis::ALL, 20) {
        assert_eq!(e.reach.largest, None, "{:?}", e.axis);
        assert_eq!(e.label, "none");
    }
}

#[test]
fn the_oracle_keeps_every_start_on_the_axes_it_does_not_read() {
    // Ground-truth PBVS reads the pose, not the image: calibration, noise and depths cannot
    // move it; latency and a hand-eye error, which act on its commands, can.
    let axes = [Axis::Focal, Axis::PrincipalPoint, Axis::PixelNoise, Axis::Depth];
    for id in ["ThreePoints-FreeCamera-v2", "Sphere-FreeCamera-v2"] {
        let base = make_spec(id).unwrap();
        for e in envelopes(&base, "pbvs", &axes, 100) {
            assert!(
                e.points.iter().all(|p| p.successes == p.episodes),
                "{id} {:?}: {:?}",
                e.axis,
                e.points
            );
            assert_eq!(e.points.len(), e.axis.grid().len());
        }
    }
}

#[test]
fn latency_narrows_the_envelope_of_a_high_gain_and_not_of_the_papers_gain() {
    // x_{k+1} = x_k - g x_{k-d} with g = lambda dt is stable for g < 2 sin(pi / (2 (2d + 1))):
    // 1.0 at one period late, 0.35 at four. The arm's tuned lambda = 32 (g = 1.28) is past the
    // bound at one period; the papers' 0.5 (g = 0.02) is inside it at four.
    let base = make_spec("ThreePoints-Arm-v2").unwrap();
    let reach = |controller| envelopes(&base, controller, &[Axis::Latency], 100)[0].reach;
    let (slow, fast) = (reach("s_pp/mean"), reach("s_pp/mean/lambda=32"));
    assert_eq!(slow.largest, Some(4.0), "{slow:?}");
    assert!(fast.largest.is_some_and(|m| m < 4.0), "{fast:?}");
    assert!(fast.high.unwrap() < slow.low.unwrap(), "{fast:?} against {slow:?}");
    // The points the runs stored are the registered ones.
    assert_eq!(
        Point::parse("latency=4")
            .unwrap()
            .apply(&base)
            .unwrap()
            .fixed_errors
            .unwrap()
            .command_latency,
        4
    );
}

#[test]
fn each_fixed_error_acts_as_its_spec_says() {
    use servoarena_env::geometry::rotation_from_theta_u;
    use servoarena_env::scenario::FixedErrors;
    let base = make_spec("ThreePoints-FreeCamera-v2").unwrap();
    let with = |f: FixedErrors| EnvSpec {
        fixed_errors: Some(f),
        ..base.clone()
    };
    let seed = 7;
    let start = |spec: &EnvSpec| {
        let mut env = Env::new(spec.clone()).unwrap();
        let (obs, _) = env.reset(Some(seed), &ResetOptions::default()).unwrap();
        (env, obs)
    };
    let (mut ideal, ideal_obs) = start(&base);
    // A hand-eye error: the camera moves along R v, not v.
    let tu = [0.1, -0.2, 0.3];
    let (mut turned, _) = start(&with(FixedErrors {
        hand_eye: tu,
        ..Default::default()
    }));
    let v = [0.05, -0.02, 0.03, 0.0, 0.0, 0.0];
    let moved = |env: &mut Env| {
        let before = env.camera_pose().unwrap();
        env.step(&v).unwrap();
        (before.inverse() * env.camera_pose().unwrap()).translation.vector
    };
    let r = rotation_from_theta_u(&nalgebra::Vector3::from(tu));
    let expected = r * moved(&mut ideal);
    assert!((moved(&mut turned) - expected).norm() < 1e-15);
    // A depth error: every depth told is off by the same factor; the ball's radius too.
    let (_, told) = start(&with(FixedErrors {
        depth: 0.25,
        ..Default::default()
    }));
    assert_eq!(told.s, ideal_obs.s);
    for (z, z0) in told.depths.iter().zip(&ideal_obs.depths) {
        assert!((z - 1.25 * z0).abs() < 1e-15, "{z} {z0}");
    }
    let sphere = make_spec("Sphere-FreeCamera-v2").unwrap();
    let mut env = Env::new(EnvSpec {
        fixed_errors: Some(FixedErrors {
            depth: -0.5,
            ..Default::default()
        }),
        ..sphere
    })
    .unwrap();
    env.reset(Some(seed), &ResetOptions::default()).unwrap();
    let (told, truth) = (
        env.known_target().unwrap().ball.unwrap().radius,
        env.target().ball.unwrap().radius,
    );
    assert_eq!(told, 0.5 * truth);
    // Command latency: nothing moves for two periods, then the first command arrives.
    let (mut late, _) = start(&with(FixedErrors {
        command_latency: 2,
        ..Default::default()
    }));
    assert_eq!(moved(&mut late).norm(), 0.0);
    assert_eq!(moved(&mut late).norm(), 0.0);
    assert!(moved(&mut late).norm() > 1e-4);
    // Out of range, refused with the field named.
    for bad in [
        FixedErrors {
            depth: -1.0,
            ..Default::default()
        },
        FixedErrors {
            hand_eye: [2.0, 0.0, 0.0],
            ..Default::default()
        },
        FixedErrors {
            command_latency: 26,
            ..Default::default()
        },
    ] {
        let e = Env::new(with(bad)).err().unwrap().to_string();
        assert!(e.contains("fixed_errors") || e.contains("latenc"), "{e}");
    }
}
