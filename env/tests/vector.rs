//! The vector env steps its members in parallel on two schedules: rayon's global pool (the
//! server's batches) and the warm crew (in-process Python). Both must give, member for member,
//! what the same envs stepped one by one give.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use servoarena_env::geometry::PoseVector;
use servoarena_env::{
    episode::{Env, EnvError, ResetOptions},
    scenario::make_spec,
    vector::{Autoreset, VectorEnv, VectorError},
};

/// (obs, reward, terminated, truncated, state hash) of every member at every step.
type Trace = Vec<Vec<(Vec<f32>, u64, bool, bool, u64)>>;

fn actions(n: usize, steps: usize) -> Vec<Vec<Vec<f64>>> {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    (0..steps)
        .map(|_| {
            (0..n)
                // Large enough that members lose the target and end at different steps.
                .map(|_| (0..6).map(|_| rng.random_range(-0.4..0.4)).collect())
                .collect()
        })
        .collect()
}

fn vector_trace(id: &str, n: usize, mode: Autoreset, warm: bool, actions: &[Vec<Vec<f64>>]) -> Trace {
    let mut v = VectorEnv::new(make_spec(id).unwrap(), n, mode).unwrap();
    v.keep_warm(warm);
    v.reset(&v.seeds(None, Some(40)).unwrap(), &ResetOptions::default(), None)
        .unwrap();
    actions
        .iter()
        .map(|a| {
            v.step(a)
                .unwrap()
                .iter()
                .map(|m| {
                    (
                        m.obs.clone(),
                        m.reward.to_bits(),
                        m.terminated,
                        m.truncated,
                        m.info.state_hash,
                    )
                })
                .collect()
        })
        .collect()
}

/// The same members stepped one by one under next_step autoreset.
fn single_trace(id: &str, n: usize, actions: &[Vec<Vec<f64>>]) -> Trace {
    let mut envs: Vec<Env> = (0..n).map(|_| Env::new(make_spec(id).unwrap()).unwrap()).collect();
    for (i, e) in envs.iter_mut().enumerate() {
        e.reset(Some(40 + i as u64), &ResetOptions::default()).unwrap();
    }
    let mut ended = vec![false; n];
    actions
        .iter()
        .map(|a| {
            envs.iter_mut()
                .zip(a)
                .zip(&mut ended)
                .map(|((e, a), ended)| {
                    if *ended {
                        *ended = false;
                        let (o, info) = e.reset(None, &ResetOptions::default()).unwrap();
                        return (o.vector(), 0f64.to_bits(), false, false, info.state_hash);
                    }
                    let s = e.step(a).unwrap();
                    *ended = s.terminated || s.truncated;
                    (
                        s.obs.vector(),
                        s.reward.to_bits(),
                        s.terminated,
                        s.truncated,
                        s.info.state_hash,
                    )
                })
                .collect()
        })
        .collect()
}

#[test]
fn warm_and_pooled_vector_steps_equal_the_members_stepped_one_by_one() {
    for id in [
        "ThreePoints-ArmDynamic-v1",
        "Sphere-Arm-v1",
        "ThreePoints-FreeCamera-v1",
    ] {
        let n = 5;
        let a = actions(n, 150);
        let single = single_trace(id, n, &a);
        let ends = single.iter().flatten().filter(|m| m.2 || m.3).count();
        assert!(
            ends >= 2,
            "{id}: the actions end {ends} episodes; the test wants autoresets"
        );
        for warm in [false, true] {
            assert!(
                vector_trace(id, n, Autoreset::NextStep, warm, &a) == single,
                "{id} warm={warm}: differs from the members stepped one by one"
            );
        }
        // same_step does the resets inside the step: the two schedules still agree.
        assert!(
            vector_trace(id, n, Autoreset::SameStep, true, &a) == vector_trace(id, n, Autoreset::SameStep, false, &a),
            "{id}: same_step differs between the crew and the pool"
        );
    }
}

/// `step_while` runs its `meanwhile` once per step, on both schedules, and not at all when the
/// actions are refused (nothing moved).
#[test]
fn meanwhile_runs_once_per_step_and_not_for_refused_actions() {
    let mut v = VectorEnv::new(make_spec("ThreePoints-Arm-v1").unwrap(), 4, Autoreset::NextStep).unwrap();
    v.reset(&v.seeds(None, Some(1)).unwrap(), &ResetOptions::default(), None)
        .unwrap();
    let mut calls = 0;
    for (warm, step) in [(true, 1), (false, 2)] {
        v.keep_warm(warm);
        let steps = v.step_while(&vec![vec![0.0; 6]; 4], || calls += 1).unwrap();
        // The refused step before this one moved no member.
        assert!(steps.iter().all(|s| s.info.step == step), "{warm}");
        assert!(v.step_while(&vec![vec![0.0; 5]; 4], || calls += 1).is_err());
    }
    assert_eq!(calls, 2);
}

/// The member whose missing initial pose refused a step.
/// An Arm spec whose drawn initial poses are all refused (no pose keeps the target this far
/// inside the image), with max_steps 2, and the reset options that give an explicit start (which
/// needs no margin), off the desired pose so that the still arm does not converge.
fn no_drawn_pose() -> (servoarena_env::scenario::EnvSpec, ResetOptions) {
    let mut spec = make_spec("ThreePoints-Arm-v1").unwrap();
    // 239 px leaves a band 2 px high inside the border: no view of the triangle fits in it.
    spec.initial.margin = 239.0;
    spec.max_steps = 2;
    let near = ResetOptions {
        initial: Some(PoseVector {
            t: [0.05, 0.0, 0.0],
            tu: [0.0; 3],
        }),
        ..ResetOptions::default()
    };
    (spec, near)
}

fn member_without_pose<T>(r: Result<T, VectorError>) -> usize {
    match r {
        Err(VectorError::Member(i, EnvError::NoInitialPose(_))) => i,
        Err(e) => panic!("refused for another reason: {e}"),
        Ok(_) => panic!("the step was not refused"),
    }
}

/// A member whose autoreset finds no initial pose makes the step refuse with that member's
/// index before any member moved; the next step tries the reset again. A vector reset brings it
/// back. On both schedules.
#[test]
fn a_failed_autoreset_is_refused_and_tried_again() {
    let (spec, near) = no_drawn_pose();
    let still = vec![vec![0.0; 6]; 4];
    for warm in [false, true] {
        let mut v = VectorEnv::new(spec.clone(), 4, Autoreset::NextStep).unwrap();
        v.keep_warm(warm);
        v.reset(&[None; 4], &near, None).unwrap();
        v.step(&still).unwrap();
        // Members 2 and 3 start again, so that only 0 and 1 end at the next step.
        v.reset(&[None; 4], &near, Some(&[false, false, true, true])).unwrap();
        let ended: Vec<bool> = v.step(&still).unwrap().iter().map(|m| m.truncated).collect();
        assert_eq!(ended, [true, true, false, false], "warm={warm}");
        let hashes: Vec<_> = v.envs().iter().map(|e| e.state_hash()).collect();
        assert_eq!(member_without_pose(v.step(&still)), 0, "warm={warm}");
        assert_eq!(member_without_pose(v.step(&still)), 0, "warm={warm}");
        // Nothing moved: 2 and 3 are still one step into their episodes.
        let now: Vec<_> = v.envs().iter().map(|e| e.state_hash()).collect();
        assert_eq!(now, hashes, "warm={warm}");
        v.reset(&[None; 4], &near, Some(&[true, true, false, false])).unwrap();
        let steps: Vec<usize> = v.step(&still).unwrap().iter().map(|m| m.info.step).collect();
        assert_eq!(steps, [1, 1, 2, 2], "warm={warm}");
    }
}

/// A vector env's size is bounded, and so is its step's physics: members times the solver passes
/// each asks for a period.
#[test]
fn a_vector_env_is_bounded_in_members_and_in_work_per_step() {
    let spec = make_spec("ThreePoints-ArmDynamic-v1").unwrap();
    for n in [0, 1025] {
        assert!(VectorEnv::new(spec.clone(), n, Autoreset::NextStep).is_err(), "{n}");
    }
    let mut heavy = spec;
    let servoarena_env::scenario::PlantSpec::Arm(arm) = &mut heavy.plant else {
        unreachable!("an arm env")
    };
    arm.physics_dt = arm.control_period / 1000.0;
    assert!(VectorEnv::new(heavy.clone(), 16, Autoreset::NextStep).is_ok());
    assert!(VectorEnv::new(heavy, 17, Autoreset::NextStep).is_err());
}

/// A vector reset works out every selected member's reset before it applies one: a member
/// that finds no initial pose refuses the reset, and the member before it, which found one, is
/// not reset either.
#[test]
fn a_refused_vector_reset_resets_no_member() {
    let mut spec = make_spec("ThreePoints-FreeCamera-v1").unwrap();
    // Wide draws with a margin few of them keep: seed 1 finds a start, seed 3 does not in
    // 100,000 draws.
    spec.initial.translation = [2.0, 2.0, 0.2];
    spec.initial.rotation = 0.349;
    spec.initial.margin = 172.0;
    let mut v = VectorEnv::new(spec, 2, Autoreset::NextStep).unwrap();
    v.reset(&[Some(1), Some(1)], &ResetOptions::default(), None).unwrap();
    let still = vec![vec![0.0; 6]; 2];
    v.step(&still).unwrap();
    let hashes: Vec<_> = v.envs().iter().map(|e| e.state_hash()).collect();
    let refused = v.reset(&[Some(1), Some(3)], &ResetOptions::default(), None);
    assert_eq!(member_without_pose(refused), 1);
    let now: Vec<_> = v.envs().iter().map(|e| e.state_hash()).collect();
    assert_eq!(now, hashes);
    let steps: Vec<usize> = v.step(&still).unwrap().iter().map(|m| m.info.step).collect();
    assert_eq!(steps, [2, 2]);
}
