//! End-to-end tests of the real `servoarena` binary: `features` and `simulate` on every shipped
//! config, JSON in and out, structured errors for bad input, and `tune` of one feature.

use servoarena_env::{
    episode::{Description, Env},
    scenario::{env_ids, make_spec},
};
use servoarena_tests::{root, servoarena as bin};
use std::path::PathBuf;

fn configs() -> Vec<PathBuf> {
    let root = root().join("configs");
    let mut out = vec![];
    for dir in ["tro2011", "tro2009"] {
        for e in std::fs::read_dir(root.join(dir)).unwrap() {
            out.push(e.unwrap().path());
        }
    }
    out.sort();
    assert!(out.len() >= 18, "the example configs are missing");
    out
}

#[test]
fn simulate_prints_one_json_line_per_iteration_then_the_summary() {
    for path in configs() {
        let out = bin().arg("simulate").arg(&path).output().unwrap();
        assert!(
            out.status.success(),
            "{}: {}",
            path.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8(out.stdout).unwrap();
        let lines: Vec<serde_json::Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
        let summary = &lines.last().unwrap()["summary"];
        let n = summary["iterations"].as_u64().unwrap() as usize;
        assert_eq!(lines.len(), n + 2, "{}", path.display());
        for (k, it) in lines[..lines.len() - 1].iter().enumerate() {
            assert_eq!(it["k"].as_u64().unwrap() as usize, k);
            assert_eq!(it["v"].as_array().unwrap().len(), 6);
            assert!(it["e2"].as_f64().unwrap().is_finite());
            assert!(it["pose"]["t"].is_array() && it["pose"]["tu"].is_array());
        }
        assert!(summary["reason"]["code"].is_string() || summary["law_error"].is_string());
    }
}

#[test]
fn features_prints_s_e_l_and_the_three_first_commands() {
    for path in configs() {
        let out = bin().arg("features").arg(&path).output().unwrap();
        assert!(out.status.success(), "{}", path.display());
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let k = v["s"].as_array().unwrap().len();
        assert_eq!(v["s_star"].as_array().unwrap().len(), k);
        assert_eq!(v["e"].as_array().unwrap().len(), k);
        assert_eq!(v["l"].as_array().unwrap().len(), k);
        assert!(
            v["l"]
                .as_array()
                .unwrap()
                .iter()
                .all(|r| r.as_array().unwrap().len() == 6)
        );
        for which in ["current", "desired", "mean"] {
            assert_eq!(v["commands"][which].as_array().unwrap().len(), 6);
        }
    }
}

#[test]
fn a_pure_rotation_case_gives_zero_translation_in_the_first_s_sp_command() {
    let path = root().join("configs/tro2011/rotation-s_sp.json");
    let out = bin().arg("features").arg(path).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for which in ["current", "desired", "mean"] {
        let c = v["commands"][which].as_array().unwrap();
        let t: f64 = c[..3].iter().map(|x| x.as_f64().unwrap().powi(2)).sum::<f64>().sqrt();
        let w: f64 = c[3..].iter().map(|x| x.as_f64().unwrap().powi(2)).sum::<f64>().sqrt();
        assert!(t < 1e-12 && w > 1e-2, "{which}: |v| {t}, |w| {w}");
    }
}

#[test]
fn bad_configs_give_a_json_error_and_exit_code_2() {
    let cases = [
        "{",
        r#"{"target": {"kind": "three_points"}}"#,
        r#"{"target": {"kind": "nope"}, "feature": {"kind": "s_sp"}, "desired": {"t": [0,0,1], "tu": [0,0,0]}, "initial": {"t": [0,0,0], "tu": [0,0,0]}}"#,
        r#"{"target": {"kind": "three_points"}, "feature": {"kind": "s_sp"}, "dt": -1, "desired": {"t": [0,0,2.35], "tu": [0,0,0]}, "initial": {"t": [0,0,0], "tu": [0,0,0]}}"#,
        r#"{"target": {"kind": "three_points"}, "feature": {"kind": "s_sp"}, "desired": {"t": [0,0,-2], "tu": [0,0,0]}, "initial": {"t": [0,0,0], "tu": [0,0,0]}}"#,
        r#"{"target": {"kind": "sphere", "radius": 0.1}, "feature": {"kind": "s_sp"}, "desired": {"t": [0,0,1], "tu": [0,0,0]}, "initial": {"t": [0,0,0], "tu": [0,0,0]}}"#,
    ];
    for text in cases {
        for cmd in ["features", "simulate"] {
            let path = std::env::temp_dir().join(format!("servoarena-bad-{}.json", std::process::id()));
            std::fs::write(&path, text).unwrap();
            let out = bin().arg(cmd).arg(&path).output().unwrap();
            assert_eq!(out.status.code(), Some(2), "{cmd} {text}");
            let err: serde_json::Value = serde_json::from_slice(&out.stderr)
                .unwrap_or_else(|_| panic!("{}", String::from_utf8_lossy(&out.stderr)));
            assert!(!err["error"].as_str().unwrap().is_empty());
        }
    }
    let out = bin().args(["simulate", "/nonexistent.json"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
}

fn json_lines(out: &std::process::Output) -> Vec<serde_json::Value> {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn envs_lists_every_id_with_its_hash_and_run_prints_the_trace_and_summary() {
    let out = bin().arg("envs").output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    let ids: Vec<&str> = text.lines().map(|l| l.split('\t').next().unwrap()).collect();
    assert_eq!(ids, servoarena_env::scenario::env_ids());
    assert!(ids.contains(&"ThreePoints-Arm-v1") && ids.contains(&"SpecialSphere-ArmDynamic-v1"));
    let run = |seed: &str| {
        json_lines(
            &bin()
                .args([
                    "run",
                    "--env",
                    "ThreePoints-Arm-v1",
                    "--controller",
                    "s_sp",
                    "--seed",
                    seed,
                ])
                .output()
                .unwrap(),
        )
    };
    let lines = run("4");
    let summary = &lines.last().unwrap()["summary"];
    assert_eq!(summary["reason"]["code"], "success");
    assert_eq!(summary["is_success"], true);
    assert_eq!(summary["steps"].as_u64().unwrap() as usize, lines.len() - 1);
    for (k, step) in lines[..lines.len() - 1].iter().enumerate() {
        assert_eq!(step["k"].as_u64().unwrap() as usize, k + 1);
        assert_eq!(step["q"].as_array().unwrap().len(), 6);
    }
    // Same seed, same bits: the whole trace is reproduced by a second process.
    assert_eq!(run("4"), lines);
}

#[test]
fn run_over_many_episodes_reports_the_success_rate() {
    let lines = json_lines(
        &bin()
            .args([
                "run",
                "--env",
                "Sphere-FreeCamera-v1",
                "--episodes",
                "5",
                "--seed",
                "10",
            ])
            .output()
            .unwrap(),
    );
    assert_eq!(lines.len(), 6);
    let seeds: Vec<u64> = lines[..5]
        .iter()
        .map(|l| l["summary"]["seed"].as_u64().unwrap())
        .collect();
    assert_eq!(seeds, [10, 11, 12, 13, 14]);
    let agg = &lines[5]["aggregate"];
    assert_eq!(agg["episodes"], 5);
    assert_eq!(agg["success_rate"], 1.0);
}

#[test]
fn run_refuses_unknown_envs_and_controllers_with_a_structured_error() {
    for args in [
        vec!["run", "--env", "Cube-Arm-v1"],
        vec!["run", "--env", "Sphere-Arm-v1", "--controller", "magic"],
        vec!["run", "--env", "missing-file.json"],
    ] {
        let out = bin().args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err: serde_json::Value = serde_json::from_slice(&out.stderr).unwrap();
        assert!(err["error"].as_str().unwrap().len() > 10, "{args:?}: {err}");
    }
}

#[test]
fn a_spec_file_runs_like_a_registered_id() {
    let full = bin().args(["envs", "--json"]).output().unwrap();
    let first = String::from_utf8(full.stdout)
        .unwrap()
        .lines()
        .next()
        .unwrap()
        .to_string();
    let path = std::env::temp_dir().join(format!("servoarena-spec-{}.json", std::process::id()));
    std::fs::write(&path, &first).unwrap();
    let id: serde_json::Value = serde_json::from_str(&first).unwrap();
    let by_file = json_lines(
        &bin()
            .args(["run", "--env", path.to_str().unwrap(), "--summary-only"])
            .output()
            .unwrap(),
    );
    let by_id = json_lines(
        &bin()
            .args(["run", "--env", id["id"].as_str().unwrap(), "--summary-only"])
            .output()
            .unwrap(),
    );
    std::fs::remove_file(&path).ok();
    assert_eq!(by_file, by_id);
}

/// `envs --full` prints every env's description as text, the same the env crate renders.
#[test]
fn envs_full_prints_each_envs_description() {
    let out = bin().args(["envs", "--full"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    let mut expected = String::new();
    for id in env_ids() {
        let env = Env::new(make_spec(&id).unwrap()).unwrap();
        expected.push_str(&Description::of(&env).text());
        expected.push('\n');
    }
    assert_eq!(text, expected);
    assert_eq!(text.matches("## Episode End").count(), env_ids().len());
}

/// A command whose reader goes away early (`servoarena envs --full | head`) ends without a
/// panic: by SIGPIPE, as Unix tools do.
#[test]
fn a_printing_command_ends_quietly_when_its_reader_goes_away() {
    use std::io::Read;
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    // Both print more than a pipe holds (64 KiB), so they do write past the reader's end.
    let long_run = root().join("configs/tro2009/sphere-minus-R.json");
    let long_run = long_run.to_str().unwrap();
    for args in [&["envs", "--full"][..], &["simulate", long_run]] {
        let mut child = bin()
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut first = [0u8; 16];
        child.stdout.take().unwrap().read_exact(&mut first).unwrap();
        // The pipe's read end is dropped here: the rest of the output has no reader.
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        assert!(
            out.status.success() || out.status.signal() == Some(13),
            "{args:?}: {:?}",
            out.status
        );
    }
}

/// `tune --feature` redoes one feature's variants of one id and keeps every other entry: the
/// shipped file's other ids and the id's other laws, as values.
#[test]
fn tune_of_one_feature_keeps_the_rest_of_the_file() {
    let shipped: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root().join("env/tuned-gains.json")).unwrap()).unwrap();
    let out = std::env::temp_dir().join(format!("servoarena-tune-{}.json", std::process::id()));
    let id = "FourPoints-FreeCamera-v1";
    // Without the feature's entries, so that only the run can put them back.
    let mut start = shipped.clone();
    let laws = start["gains"][id].as_object_mut().unwrap();
    laws.retain(|law, _| !law.starts_with("pbvs_pnp"));
    assert!(!laws.is_empty());
    std::fs::write(&out, serde_json::to_string(&start).unwrap()).unwrap();
    let status = bin()
        .args(["tune", "--env", id, "--feature", "pbvs_pnp", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
    let tuned: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    std::fs::remove_file(&out).ok();
    let (before, after) = (&shipped["gains"], &tuned["gains"]);
    for (other, gains) in before.as_object().unwrap() {
        if other != id {
            assert_eq!(&after[other], gains, "{other}");
        }
    }
    let (before, after) = (before[id].as_object().unwrap(), after[id].as_object().unwrap());
    assert_eq!(before.len(), after.len());
    for (law, gains) in before {
        // The search is deterministic: the redone entries equal the shipped ones too.
        assert_eq!(&after[law], gains, "{law}");
    }
    assert!(after.contains_key("pbvs_pnp") && after.contains_key("pbvs_pnp/z-desired"));
}
