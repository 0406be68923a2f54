//! The shipped tuned gains (env/tuned-gains.json, written by `servoarena tune`): every untuned
//! law variant of every id has its entry and runs beside it in `all_baselines`; on the free
//! camera, each recorded training score is what the gain scores now (the file is not stale), and
//! no chosen gain does worse on the training seeds than the papers' lambda = 0.5, which the grid
//! holds.

use servoarena_env::eval::tuned::shipped;
use servoarena_env::eval::tuning::TRAINING_EPISODES;
use servoarena_env::eval::{Aggregate, Builtin, all_baselines, evaluate};
use servoarena_env::law::Gain;
use servoarena_env::scenario::{EnvSpec, PlantSpec, env_ids, make_spec};

fn score(spec: &EnvSpec, b: &Builtin) -> (usize, Option<f64>) {
    let seeds: Vec<u64> = (0..TRAINING_EPISODES).collect();
    let runs = evaluate(spec, &seeds, &|| b.controller(), true, false, &|| {}).unwrap();
    let metrics: Vec<_> = runs.into_iter().map(|(m, _)| m).collect();
    let a = Aggregate::of(&metrics);
    (a.successes, a.iqm_steps)
}

#[test]
fn the_shipped_gains_cover_every_variant_and_score_as_recorded() {
    let file = shipped();
    let mut rescored = 0;
    for id in env_ids() {
        let spec = make_spec(&id).unwrap();
        let all = all_baselines(&spec);
        for base in all.iter().filter(|b| b.tunable()) {
            let t = file
                .gains
                .get(&id)
                .and_then(|v| v.get(&base.id()))
                .unwrap_or_else(|| panic!("{id} {}: no tuned gains; run `servoarena tune`", base.id()));
            let [l0, linf, slope0] = t.adaptive.gain;
            let constant = base.with_gain(Gain::Constant { lambda: t.lambda.gain });
            let adaptive = base.with_gain(Gain::Adaptive { l0, linf, slope0 });
            for b in [&constant, &adaptive] {
                assert!(
                    *b == *base || all.contains(b),
                    "{id}: {} missing from all_baselines",
                    b.id()
                );
            }
            if !matches!(spec.plant, PlantSpec::FreeCamera { .. }) {
                continue;
            }
            for (b, recorded) in [
                (&constant, (t.lambda.successes, t.lambda.iqm_steps)),
                (&adaptive, (t.adaptive.successes, t.adaptive.iqm_steps)),
            ] {
                let now = score(&spec, b);
                assert_eq!(now.0, recorded.0, "{id} {}: successes", b.id());
                assert!(
                    now.1.zip(recorded.1).is_none_or(|(a, r)| (a - r).abs() < 1e-9),
                    "{id} {}: IQM steps {:?} recorded {:?}",
                    b.id(),
                    now.1,
                    recorded.1
                );
            }
            let papers = score(&spec, base).0;
            assert!(
                t.lambda.successes >= papers,
                "{id} {}: tuned {} < {papers}",
                base.id(),
                t.lambda.successes
            );
            rescored += 1;
        }
    }
    assert!(rescored >= 50, "{rescored}");
}
