//! Every numeric field of a spec, set to an extreme value: the env is refused when it is made,
//! or it resets and steps; it never panics (a panic is a server's 500).

use serde_json::Value;
use servoarena_env::{
    episode::{Env, ResetOptions},
    scenario::{EnvSpec, make_spec},
};

/// Paths to every number in `v`.
fn numbers(v: &Value, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        Value::Number(_) => out.push(path.clone()),
        Value::Array(a) => a.iter().enumerate().for_each(|(i, x)| {
            path.push(i.to_string());
            numbers(x, path, out);
            path.pop();
        }),
        Value::Object(m) => m.iter().for_each(|(k, x)| {
            path.push(k.clone());
            numbers(x, path, out);
            path.pop();
        }),
        _ => {}
    }
}

fn at<'a>(v: &'a mut Value, path: &[String]) -> &'a mut Value {
    path.iter().fold(v, |v, k| match v {
        Value::Array(a) => &mut a[k.parse::<usize>().unwrap()],
        v => &mut v[k.as_str()],
    })
}

const EXTREMES: [f64; 8] = [1e308, -1e308, 1e-300, -1e-300, 0.0, -1.0, 1e9, 5e-324];

#[test]
fn extreme_spec_fields_are_refused_or_run_and_never_panic() {
    let mut ran = 0;
    for id in [
        "ThreePoints-FreeCamera-v1",
        "Sphere-FreeCamera-v1",
        "SpecialSphere-Arm-v1",
        "CCTarget-FreeCamera-v1",
    ] {
        let mut base = serde_json::to_value(make_spec(id).unwrap()).unwrap();
        // The perturbed tier's loop on a base start (its own certified wide starts would make
        // every extreme a thousand certification runs).
        if id.starts_with("CCTarget") {
            let perturbed = make_spec("CCTarget-FreeCamera-Perturbed-v1").unwrap();
            base["perturbations"] = serde_json::to_value(perturbed.perturbations).unwrap();
        }
        let mut paths = Vec::new();
        numbers(&base, &mut Vec::new(), &mut paths);
        assert!(paths.len() > 10, "{id}: {} numbers", paths.len());
        for path in &paths {
            for x in EXTREMES {
                let mut v = base.clone();
                *at(&mut v, path) = serde_json::json!(x);
                let outcome = std::panic::catch_unwind(|| {
                    let Ok(spec) = serde_json::from_value::<EnvSpec>(v.clone()) else {
                        return false;
                    };
                    let Ok(mut env) = Env::new(spec) else {
                        return false;
                    };
                    let Ok(_) = env.reset(Some(1), &ResetOptions::default()) else {
                        return false;
                    };
                    let a = vec![0.01; env.action_bounds().len()];
                    for _ in 0..3 {
                        match env.step(&a) {
                            Ok(s) if !(s.terminated || s.truncated) => {
                                assert!(s.reward.is_finite(), "a finite reward");
                                assert!(s.obs.vector().iter().all(|x| x.is_finite()), "a finite observation");
                            }
                            _ => break,
                        }
                    }
                    true
                });
                let ran_it = outcome.unwrap_or_else(|_| panic!("{id}: {} = {x:e} panicked", path.join(".")));
                ran += ran_it as usize;
            }
        }
    }
    assert!(ran > 0, "some extreme values are valid specs that run");
}
