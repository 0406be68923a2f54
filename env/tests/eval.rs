//! Evaluation suites: determinism (twice, parallel against sequential), the client-driven
//! evaluation against the runner, replay from stored actions, the baselines' names, and the
//! metrics on episodes whose answer is known.

use servoarena_env::eval::{
    Aggregate, Builtin, EpisodeMetrics, Evaluation, Recorded, Suite, all_baselines, evaluate, replay,
};
use servoarena_env::{
    control::Task,
    scenario::{EnvSpec, env_ids, make_spec},
};

fn run(spec: &EnvSpec, suite: &Suite, b: &Builtin, parallel: bool) -> Vec<(EpisodeMetrics, Vec<f64>)> {
    evaluate(spec, &suite.seeds, &|| b.controller(), parallel, true, &|| {}).unwrap()
}

#[test]
fn a_suite_scores_the_same_twice_and_in_parallel_or_not() {
    for id in ["ThreePoints-FreeCamera-v1", "Sphere-Arm-v1", "CCTarget-ArmDynamic-v1"] {
        let spec = make_spec(id).unwrap();
        let suite = Suite::public(id, 6);
        let b = Builtin::parse("default", &spec).unwrap();
        let a = run(&spec, &suite, &b, true);
        assert_eq!(a, run(&spec, &suite, &b, true), "{id}: twice");
        assert_eq!(a, run(&spec, &suite, &b, false), "{id}: parallel vs sequential");
        assert_eq!(
            a.iter().map(|(m, _)| m.episode).collect::<Vec<_>>(),
            (0..6).collect::<Vec<_>>()
        );
        let agg = Aggregate::of(&a.iter().map(|(m, _)| m.clone()).collect::<Vec<_>>());
        assert!(agg.successes > 0, "{id}: {agg:?}");
        // Another suite is another set of episodes.
        let hidden = run(&spec, &Suite::hidden(id, &[7; 32], &[1; 16], 6), &b, true);
        assert_ne!(a, hidden, "{id}");
    }
}

#[test]
fn a_client_driven_evaluation_scores_like_the_runner() {
    for id in ["FourPoints-FreeCamera-v1", "SpecialSphere-Arm-v1"] {
        let spec = make_spec(id).unwrap();
        let suite = Suite::public(id, 4);
        let b = Builtin::parse("default", &spec).unwrap();
        let expected = run(&spec, &suite, &b, true);
        let mut e = Evaluation::new(spec.clone(), suite.clone()).unwrap();
        let mut controller = b.controller();
        while !e.is_complete() {
            let (mut obs, _, i) = e.reset().unwrap();
            assert_eq!(e.running(), Some(i));
            let bounds = e.env().action_bounds();
            controller.reset(&Task::of(e.env(), &bounds).unwrap()).unwrap();
            loop {
                let a = controller.act(&obs).unwrap();
                let step = e.step(&a).unwrap();
                obs = step.obs;
                if step.terminated || step.truncated {
                    break;
                }
            }
        }
        assert_eq!(e.results(), expected.as_slice(), "{id}");
        assert!(e.reset().is_err(), "a complete evaluation has no next episode");
    }
}

#[test]
fn stored_actions_replay_the_episode_and_match_its_metrics() {
    let id = "ThreePoints-Arm-v1";
    let spec = make_spec(id).unwrap();
    let suite = Suite::public(id, 3);
    let b = Builtin::parse("s_pp/mean", &spec).unwrap();
    for ((m, actions), seed) in run(&spec, &suite, &b, true).into_iter().zip(&suite.seeds) {
        assert_eq!(actions.len(), m.steps * 6);
        let from_actions = replay(&spec, *seed, &mut Recorded::new(actions)).unwrap();
        let from_law = replay(&spec, *seed, b.controller().as_mut()).unwrap();
        assert_eq!(from_actions, from_law);
        assert_eq!(from_actions.len(), m.steps + 1);
        let last = from_actions.last().unwrap();
        assert_eq!(last.e2.sqrt(), m.final_feature_error);
        // The path length is the sum of the replayed camera steps (frames differ by a fixed pose).
        let path: f64 = from_actions
            .windows(2)
            .map(|w| {
                (0..3)
                    .map(|i| (w[1].camera[i] - w[0].camera[i]).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .sum();
        assert!((path - m.path_length).abs() < 1e-9, "{path} {}", m.path_length);
        let t = last.camera.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!((t - m.final_translation_error).abs() < 1e-12);
    }
}

#[test]
fn every_baseline_has_a_name_that_parses_back_and_runs() {
    let mut total = 0;
    for id in env_ids() {
        let spec = make_spec(&id).unwrap();
        let all = all_baselines(&spec);
        assert!(all.len() >= 3, "{id}");
        assert_eq!(
            all[0],
            Builtin::parse("default", &spec).unwrap(),
            "{id}: the env's own law first"
        );
        let mut ids: Vec<String> = all.iter().map(Builtin::id).collect();
        for (b, name) in all.iter().zip(&ids) {
            assert_eq!(&Builtin::parse(name, &spec).unwrap(), b, "{id} {name}");
            let r = run(&spec, &Suite::public(&id, 1), b, false);
            assert_eq!(r[0].0.controller_error, None, "{id} {name}");
        }
        ids.sort();
        ids.dedup();
        assert_eq!(ids.len(), all.len(), "{id}: names are unique");
        total += all.len();
    }
    assert!(total >= 80, "{total}");
    let spec = make_spec("Sphere-Arm-v1").unwrap();
    for bad in [
        "nope",
        "s/sideways",
        "s_pp/mean/z",
        "s/lambda=-1",
        "s/lambda=x",
        "s/lambda=1e999",
        "s/lambda=1,2",
        "s/adaptive=1,2,3",
        "s/adaptive=4,1",
    ] {
        assert!(Builtin::parse(bad, &spec).is_err(), "{bad}");
    }
}

#[test]
fn metrics_of_episodes_whose_answer_is_known() {
    // Zero: the camera never moves, the episode runs to its time limit.
    let id = "ThreePoints-FreeCamera-v1";
    let spec = make_spec(id).unwrap();
    let zero = run(&spec, &Suite::public(id, 3), &Builtin::Zero, true);
    let law = run(
        &spec,
        &Suite::public(id, 3),
        &Builtin::parse("s_sp", &spec).unwrap(),
        true,
    );
    for ((z, _), (l, _)) in zero.iter().zip(&law) {
        assert_eq!(z.path_length, 0.0);
        assert_eq!(
            (z.steps, z.reason.as_deref(), z.success),
            (spec.max_steps, Some("time_limit"), false)
        );
        assert!(z.final_feature_error > 0.01);
        // The law ends near the desired pose, after a path at least as long as the way back.
        assert!(l.success && l.final_feature_error < 0.01, "{l:?}");
        assert!(l.final_translation_error < z.final_translation_error, "{l:?} {z:?}");
        assert!(l.path_length >= z.final_translation_error - l.final_translation_error);
        assert_eq!(
            (l.joint_limit_steps, l.max_cond_j),
            (0, None),
            "a free camera has no joints"
        );
        assert!(l.max_cond_l.is_some_and(|c| c >= 1.0));
    }
    let agg = Aggregate::of(&zero.iter().map(|(m, _)| m.clone()).collect::<Vec<_>>());
    assert_eq!((agg.successes, agg.iqm_steps, agg.iqm_steps_ci), (0, None, None));
    // On the arm, cond(J) is reported.
    let spec = make_spec("ThreePoints-Arm-v1").unwrap();
    let arm = run(
        &spec,
        &Suite::public("ThreePoints-Arm-v1", 2),
        &Builtin::parse("default", &spec).unwrap(),
        true,
    );
    assert!(arm.iter().all(|(m, _)| m.max_cond_j.is_some_and(|c| c >= 1.0)));
}

#[test]
fn a_v2_aggregate_ranks_by_stabilization_time_and_a_v1_one_is_as_it_was() {
    let keys = [
        "iqm_stabilization_s",
        "iqm_stabilization_s_ci",
        "mean_steady_position_error",
    ];
    for (id, v2) in [("FourPoints-FreeCamera-v1", false), ("FourPoints-FreeCamera-v2", true)] {
        let spec = make_spec(id).unwrap();
        let b = Builtin::parse("default", &spec).unwrap();
        let metrics: Vec<_> = run(&spec, &Suite::public(id, 8), &b, true)
            .into_iter()
            .map(|(m, _)| m)
            .collect();
        let agg = Aggregate::of(&metrics);
        let json = serde_json::to_value(&agg).unwrap();
        // v1's stored aggregates keep their keys: nothing of v2's is written.
        assert_eq!(keys.map(|k| json.get(k).is_some()), [v2; 3], "{id}: {json}");
        if !v2 {
            continue;
        }
        assert!(agg.successes > 0, "{agg:?}");
        let times: Vec<f64> = metrics
            .iter()
            .filter(|m| m.success)
            .map(|m| m.settle.as_ref().unwrap().stabilization_time_s.unwrap())
            .collect();
        let (lo, hi) = times
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), t| (l.min(*t), h.max(*t)));
        let iqm = agg.iqm_stabilization_s.unwrap();
        let ci = agg.iqm_stabilization_s_ci.unwrap();
        assert!(
            lo <= iqm && iqm <= hi && ci.low <= iqm && iqm <= ci.high,
            "{times:?} {agg:?}"
        );
        // A success's steps are its stabilization steps and the rest of the dwell (1 s, 25
        // periods here; the step that arrived is its first): one ordering, stated in time.
        let dt = spec.dt();
        for m in metrics.iter().filter(|m| m.success) {
            let t = m.settle.as_ref().unwrap().stabilization_time_s.unwrap();
            assert_eq!((t / dt).round() as usize + 24, m.steps, "{m:?}");
        }
        // The steady error is within the tolerance it was held in.
        let tol = spec.settle.unwrap();
        assert!(agg.mean_steady_position_error.unwrap() <= tol.position);
        assert!(agg.mean_steady_rotation_error.unwrap() <= tol.rotation);
    }
}
