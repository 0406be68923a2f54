//! The benchmark end to end: `servoarena eval` and `token` against a real SQLite file, scored
//! evaluation sessions over real HTTP (tokens, misuse, equality with the in-process runner), a
//! policy behind a URL, SIGKILL in the middle of an eval, runs computed elsewhere stored by
//! `eval --results`, and the leaderboard routes.

use rusqlite::Connection;
use serde_json::{Value, json};
use servoarena_env::eval::RunResults;
use servoarena_tests::{Client, Server, bearer, binary, cli, temp_db, token};
use std::io::{BufRead, BufReader, Read, Write};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

/// The JSON lines of `eval --json`.
fn eval_json(db: &Path, args: &[&str]) -> Vec<Value> {
    let mut all = vec!["eval", "--json"];
    all.extend_from_slice(args);
    cli(db, &all)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// Every run in the file is whole: as many episode rows as it declares, none orphaned.
fn check_consistent(db: &Path) -> usize {
    let c = Connection::open(db).unwrap();
    let ok: String = c.query_row("PRAGMA integrity_check", [], |r| r.get(0)).unwrap();
    assert_eq!(ok, "ok");
    let partial: i64 = c
        .query_row(
            "SELECT COUNT(*) FROM runs r WHERE r.episodes != (SELECT COUNT(*) FROM episodes e WHERE e.run_id = r.id)",
            [],
            |r| r.get(0),
        )
        .unwrap();
    assert_eq!(partial, 0, "a run without all its episodes is visible");
    let orphans: i64 = c
        .query_row(
            "SELECT COUNT(*) FROM episodes WHERE run_id NOT IN (SELECT id FROM runs)",
            [],
            |r| r.get(0),
        )
        .unwrap();
    assert_eq!(orphans, 0);
    c.query_row("SELECT COUNT(*) FROM runs", [], |r| r.get::<_, i64>(0))
        .unwrap() as usize
}

#[test]
fn an_eval_run_twice_scores_the_same_and_is_stored_whole() {
    let db = temp_db("eval-twice");
    let args = [
        "--env",
        "ThreePoints-Arm-v1",
        "--controller",
        "s_sp",
        "--episodes",
        "12",
    ];
    let a = eval_json(&db, &args);
    let b = eval_json(&db, &args);
    assert_eq!((a.len(), b.len()), (1, 1));
    assert_eq!(a[0]["aggregate"], b[0]["aggregate"]);
    assert_eq!(a[0]["episodes"], b[0]["episodes"]);
    assert_eq!((a[0]["run_id"].as_i64(), b[0]["run_id"].as_i64()), (Some(1), Some(2)));
    assert!(a[0]["aggregate"]["success_rate"].as_f64().unwrap() > 0.9);
    // The hidden suite is other episodes, drawn from the database's secret.
    let h = eval_json(&db, &[&args[..4], &["--episodes", "12", "--suite", "hidden"]].concat());
    assert_ne!(h[0]["episodes"], a[0]["episodes"]);
    assert_eq!(check_consistent(&db), 3);
    let c = Connection::open(&db).unwrap();
    let (seeds, version): (String, i64) = c
        .query_row(
            "SELECT seeds, (SELECT user_version FROM pragma_user_version) FROM runs WHERE id = 1",
            [],
            |r| Ok((r.get(0)?, r.get(1)?)),
        )
        .unwrap();
    let seeds: Vec<u64> = serde_json::from_str(&seeds).unwrap();
    assert_eq!(seeds, (1_000_000..1_000_012).collect::<Vec<u64>>());
    assert_eq!(version, 3, "every migration applied");
    // The table names every run.
    let table = cli(
        &db,
        &[
            "eval",
            "--env",
            "Sphere-FreeCamera-v1",
            "--controller",
            "s",
            "--episodes",
            "5",
        ],
    );
    assert!(table.lines().next().unwrap().starts_with("env"), "{table}");
    assert!(
        table.contains("Sphere-FreeCamera-v1") && table.contains(" 4"),
        "{table}"
    );
    // Bad requests are refused before anything runs.
    for bad in [
        &["eval", "--env", "Nope-v1", "--controller", "s"][..],
        &["eval", "--env", "Sphere-FreeCamera-v1", "--controller", "nope"],
        &[
            "eval",
            "--env",
            "Sphere-FreeCamera-v1",
            "--controller",
            "s",
            "--episodes",
            "0",
        ],
        &["eval", "--env", "Sphere-FreeCamera-v1"],
    ] {
        let out = Command::new(binary()).args(bad).arg("--db").arg(&db).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{bad:?}");
        assert!(String::from_utf8_lossy(&out.stderr).contains("error"), "{bad:?}");
    }
    assert_eq!(check_consistent(&db), 4);
}

#[test]
fn runs_computed_elsewhere_are_checked_then_stored_all_or_none() {
    let db = temp_db("eval-results");
    let id = "Sphere-Arm-v1";
    let runs: Vec<RunResults> = ["s", "zero"]
        .iter()
        .map(|c| RunResults::compute(id, c, 6, None).unwrap())
        .collect();
    let file = db.with_file_name("runs.json");
    let store = |runs: &[RunResults]| {
        std::fs::write(&file, serde_json::to_string(runs).unwrap()).unwrap();
        Command::new(binary())
            .args(["eval", "--json", "--results"])
            .arg(&file)
            .arg("--db")
            .arg(&db)
            .output()
            .unwrap()
    };
    // One bad run in the file: none is stored, and the error says which and why.
    let mut tampered = runs.clone();
    tampered[1].episodes[0].steps += 1;
    let mut other_build = runs.clone();
    other_build[0].spec_hash = "0123456789abcdef".into();
    let mut renumbered = runs.clone();
    renumbered[1].episodes.swap(2, 3);
    for (bad, why) in [
        (&tampered, "re-run here it scores differently"),
        (&other_build, "another build"),
        (&renumbered, "numbered"),
    ] {
        let out = store(bad);
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(why), "{err}");
    }
    assert!(!db.exists() || check_consistent(&db) == 0);
    // The good file: both runs, scored as `eval` scores the same variant and episodes.
    let out = store(&runs);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stored: Vec<Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let direct = eval_json(&db, &["--env", id, "--controller", "s", "--episodes", "6"]);
    assert_eq!(stored.len(), 2);
    assert_eq!(
        (&stored[0]["aggregate"], &stored[0]["episodes"]),
        (&direct[0]["aggregate"], &direct[0]["episodes"])
    );
    assert_eq!(stored[1]["controller"], "zero");
    assert_eq!(check_consistent(&db), 3);
}

#[test]
fn sigkill_in_the_middle_of_an_eval_leaves_no_partial_run() {
    let db = temp_db("eval-sigkill");
    cli(
        &db,
        &[
            "eval",
            "--env",
            "ThreePoints-FreeCamera-v1",
            "--controller",
            "s_sp",
            "--episodes",
            "5",
        ],
    );
    let mut seen = 1;
    for (i, wait_ms) in [150u64, 400, 900, 1500, 2500].into_iter().enumerate() {
        let mut child = Command::new(binary())
            .args([
                "eval",
                "--json",
                "--all-baselines",
                "--env",
                "CCTarget-ArmDynamic-v1",
                "--db",
            ])
            .arg(&db)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(wait_ms));
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        let mut printed = String::new();
        child.stdout.take().unwrap().read_to_string(&mut printed).unwrap();
        let runs = check_consistent(&db);
        // Every run it reported is there, and nothing else.
        let reported = printed.lines().filter(|l| l.starts_with('{')).count();
        assert!(
            runs == seen + reported || runs == seen + reported + 1,
            "kill {i}: {runs} {seen} {reported}"
        );
        seen = runs;
    }
}

fn start_evaluation(c: &Client, auth: Option<&str>, body: &Value) -> (u16, Value) {
    c.post_auth("/v1/evaluations", auth, body)
}

/// Plays every episode of an evaluation with zero actions; the final step's body.
fn play_zero(c: &Client, id: &str, episodes: usize) -> Value {
    let mut last = Value::Null;
    for k in 0..episodes {
        let (s, r) = c.post_raw(&format!("/v1/evaluations/{id}/reset"), None, b"");
        assert_eq!(s, 200, "{r}");
        assert_eq!(r["episode"], k);
        loop {
            let (s, r) = c.post(&format!("/v1/evaluations/{id}/step"), &json!({ "action": zeros(6) }));
            assert_eq!(s, 200, "{r}");
            if r["terminated"] == true || r["truncated"] == true {
                assert_eq!(r["metrics"]["episode"], k);
                last = r;
                break;
            }
            assert!(r["metrics"].is_null());
        }
    }
    last
}

#[test]
fn tokens_guard_scored_evaluations_and_the_session_scores_like_the_cli() {
    let db = temp_db("eval-tokens");
    let good = token(&db, "alice");
    let other = token(&db, "bob");
    let server = Server::start(&["--db", db.to_str().unwrap()]);
    let c = Client::with_auth(&server, &format!("Bearer {good}"));
    let body = json!({ "env_id": "Sphere-FreeCamera-v1", "controller_name": "zero over http", "episodes": 2 });
    for auth in [
        None,
        Some("Bearer sa_wrong"),
        Some(format!("Basic {good}").as_str()),
        Some("Bearer "),
    ] {
        let (s, r) = start_evaluation(&c, auth, &body);
        assert_eq!((s, r["code"].as_str()), (401, Some("unauthorized")), "{auth:?}: {r}");
    }
    assert_eq!(
        c.header("/v1/evaluations/00000000000000000000000000000000", "www-authenticate"),
        None,
        "only a 401 asks for credentials"
    );
    let (s, created) = start_evaluation(&c, Some(&format!("Bearer {good}")), &body);
    assert_eq!(s, 201, "{created}");
    let id = created["evaluation_id"].as_str().unwrap().to_string();
    let last = play_zero(&c, &id, 2);
    let run_id = last["run_id"].as_i64().expect("the last step stores the run");
    let (_, status) = c.get(&format!("/v1/evaluations/{id}"));
    assert_eq!(
        (status["status"].as_str(), status["run_id"].as_i64()),
        (Some("complete"), Some(run_id))
    );
    // The same metrics as the built-in zero controller evaluated in-process.
    let cli_run = eval_json(
        &db,
        &[
            "--env",
            "Sphere-FreeCamera-v1",
            "--controller",
            "zero",
            "--episodes",
            "2",
        ],
    );
    let (_, run) = c.get(&format!("/v1/runs/{run_id}"));
    assert_eq!(run["run"]["aggregate"], cli_run[0]["aggregate"]);
    for (a, b) in run["episodes"]
        .as_array()
        .unwrap()
        .iter()
        .zip(cli_run[0]["episodes"].as_array().unwrap())
    {
        let mut a = a.clone();
        assert_eq!(
            a.as_object_mut().unwrap().remove("seed"),
            Some(json!(a["episode"].as_u64().unwrap() + 1_000_000))
        );
        assert_eq!(&a, b);
    }
    assert_eq!(run["run"]["controller"], "zero over http");
    assert_eq!(run["run"]["controller_kind"], "external");
    // Its episodes replay from the stored actions to the scored end.
    let (s, replay) = c.get(&format!("/v1/runs/{run_id}/episodes/1"));
    assert_eq!(s, 200, "{replay}");
    let steps = replay["steps"].as_array().unwrap();
    assert_eq!(steps.len() as u64, run["episodes"][1]["steps"].as_u64().unwrap() + 1);
    let e2 = steps.last().unwrap()["e2"].as_f64().unwrap();
    assert_eq!(e2.sqrt(), run["episodes"][1]["final_feature_error"].as_f64().unwrap());
    // A revoked token stops working; the other one still works.
    cli(&db, &["token", "revoke", "alice"]);
    let (s, _) = start_evaluation(&c, Some(&format!("Bearer {good}")), &body);
    assert_eq!(s, 401);
    let (s, r) = start_evaluation(&c, Some(&format!("Bearer {other}")), &body);
    assert_eq!(s, 201, "{r}");
    let list = cli(&db, &["token", "list"]);
    assert!(!list.contains("sa_"), "tokens are never listed: {list}");
    assert_eq!(list.lines().count(), 2);
    // Refused starts stored nothing: the HTTP run and the CLI run only.
    assert_eq!(check_consistent(&db), 2);
    let (_, info) = c.get("/v1/info");
    assert_eq!(info["leaderboard_runs"], 2);
}

#[test]
fn an_evaluation_refuses_misuse_and_changes_nothing() {
    let db = temp_db("eval-misuse");
    let t = bearer(&db, "t");
    let server = Server::start(&["--db", db.to_str().unwrap()]);
    let c = Client::with_auth(&server, &t);
    let body = |v: Value| {
        let mut b = json!({ "env_id": "ThreePoints-FreeCamera-v1", "controller_name": "me" });
        b.as_object_mut().unwrap().extend(v.as_object().unwrap().clone());
        b
    };
    for (extra, status, code) in [
        (json!({ "episodes": 0 }), 422, "bad_episodes"),
        (json!({ "episodes": 101 }), 422, "bad_episodes"),
        (json!({ "env_id": "Nope-v1" }), 404, "unknown_env"),
        (json!({ "controller_name": "" }), 422, "bad_controller_name"),
        // A built-in's name, in any case and with its options, is not an external run's.
        (json!({ "controller_name": "pbvs" }), 422, "reserved_controller_name"),
        (json!({ "controller_name": "Zero" }), 422, "reserved_controller_name"),
        (
            json!({ "controller_name": "s_sp/lambda=16" }),
            422,
            "reserved_controller_name",
        ),
        (
            json!({ "controller_name": " default " }),
            422,
            "reserved_controller_name",
        ),
        (json!({ "suite": "secret" }), 400, "invalid_body"),
        (json!({ "results": [1.0] }), 400, "invalid_body"),
        (json!({ "controller_card": ["learned"] }), 400, "invalid_body"),
        (
            json!({ "controller_card": { "notes": "x".repeat(16 * 1024) } }),
            422,
            "bad_controller_card",
        ),
    ] {
        let (s, r) = start_evaluation(&c, Some(&t), &body(extra.clone()));
        assert_eq!((s, r["code"].as_str()), (status, Some(code)), "{extra}: {r}");
    }
    let (s, created) = start_evaluation(&c, Some(&t), &body(json!({ "episodes": 1, "suite": "hidden" })));
    assert_eq!(s, 201, "{created}");
    let id = created["evaluation_id"].as_str().unwrap();
    let path = |p: &str| format!("/v1/evaluations/{id}{p}");
    let (s, r) = c.post(&path("/step"), &json!({ "action": zeros(6) }));
    assert_eq!((s, r["code"].as_str()), (409, Some("not_reset")));
    let (s, first) = c.post_raw(&path("/reset"), None, b"");
    assert_eq!(s, 200);
    assert!(first["seed"].is_null(), "hidden seeds stay on the server");
    let (s, r) = c.post_raw(&path("/reset"), None, b"");
    assert_eq!((s, r["code"].as_str()), (409, Some("episode_running")));
    for (bad, status) in [
        (json!({ "action": zeros(5) }), 422),
        (json!({ "action": ["nan", 0, 0, 0, 0, 0] }), 422),
        (json!({ "act": [] }), 400),
    ] {
        let (s, r) = c.post(&path("/step"), &bad);
        assert_eq!(s, status, "{bad}: {r}");
    }
    // Nothing moved: the first good step is step 1.
    let (s, r) = c.post(&path("/step"), &json!({ "action": zeros(6) }));
    assert_eq!((s, r["info"]["step"].as_u64()), (200, Some(1)));
    // Other kinds of route do not take an evaluation id.
    let (s, r) = c.post(&format!("/v1/sessions/{id}/step"), &json!({ "action": zeros(6) }));
    assert_eq!((s, r["code"].as_str()), (404, Some("unknown_session")));
    let (s, r) = c.get("/v1/evaluations/0123456789abcdef0123456789abcdef");
    assert_eq!((s, r["code"].as_str()), (404, Some("unknown_session")));
    // Abandoned: nothing stored.
    let (s, _) = c.delete(&path(""));
    assert_eq!(s, 204);
    let (s, _) = c.post_raw(&path("/reset"), None, b"");
    assert_eq!(s, 410);
    assert_eq!(check_consistent(&db), 0);
    // A complete evaluation has no next episode. Its card is kept as declared, and marks it.
    let card = json!({ "kind": "learned", "algo": "ppo", "steps": 3_000_000 });
    let (_, created) = start_evaluation(&c, Some(&t), &body(json!({ "episodes": 1, "controller_card": card })));
    let id = created["evaluation_id"].as_str().unwrap().to_string();
    let (_, reset) = c.post_raw(&format!("/v1/evaluations/{id}/reset"), None, b"");
    assert_eq!(reset["seed"], 1_000_000);
    play_zero_rest(&c, &id);
    let (s, r) = c.post_raw(&format!("/v1/evaluations/{id}/reset"), None, b"");
    assert_eq!((s, r["code"].as_str()), (409, Some("evaluation_complete")));
    assert_eq!(check_consistent(&db), 1);
    let (_, done) = c.get(&format!("/v1/evaluations/{id}"));
    let (_, run) = c.get(&format!("/v1/runs/{}", done["run_id"]));
    assert_eq!(run["controller_config"]["card"], card);
    assert_eq!(
        (&run["run"]["learned"], &run["run"]["controller_kind"]),
        (&json!(true), &json!("external"))
    );
    // Without a card, or with another kind, a run is not marked.
    for card in [json!(null), json!({ "kind": "law" })] {
        let (_, created) = start_evaluation(&c, Some(&t), &body(json!({ "episodes": 1, "controller_card": card })));
        let id = created["evaluation_id"].as_str().unwrap().to_string();
        c.post_raw(&format!("/v1/evaluations/{id}/reset"), None, b"");
        play_zero_rest(&c, &id);
    }
    let (_, board) = c.get("/v1/leaderboard?env_id=ThreePoints-FreeCamera-v1");
    let marks: Vec<_> = board["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["learned"].clone())
        .collect();
    assert_eq!(marks.iter().filter(|m| **m == json!(true)).count(), 1, "{marks:?}");
    assert_eq!(marks.len(), 3);
}

/// Steps the running episode to its end with zero actions.
fn play_zero_rest(c: &Client, id: &str) {
    loop {
        let (s, r) = c.post(&format!("/v1/evaluations/{id}/step"), &json!({ "action": zeros(6) }));
        assert_eq!(s, 200, "{r}");
        if r["terminated"] == true || r["truncated"] == true {
            return;
        }
    }
}

#[test]
fn sigkill_of_the_server_mid_evaluation_stores_nothing() {
    let db = temp_db("eval-server-kill");
    let t = bearer(&db, "t");
    let server = Server::start(&["--db", db.to_str().unwrap()]);
    let c = Client::with_auth(&server, &t);
    let (_, created) = start_evaluation(
        &c,
        Some(&t),
        &json!({ "env_id": "Sphere-FreeCamera-v1", "controller_name": "x", "episodes": 2 }),
    );
    let id = created["evaluation_id"].as_str().unwrap().to_string();
    c.post_raw(&format!("/v1/evaluations/{id}/reset"), None, b"");
    play_zero_rest(&c, &id);
    drop(server); // SIGKILL after one of two episodes
    assert_eq!(check_consistent(&db), 0);
}

/// A policy server on loopback that answers zero actions and counts new episodes.
fn zero_policy() -> (String, std::sync::Arc<std::sync::atomic::AtomicUsize>) {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("http://{}/act", listener.local_addr().unwrap());
    let starts = std::sync::Arc::new(AtomicUsize::new(0));
    let counter = starts.clone();
    std::thread::spawn(move || {
        for stream in listener.incoming() {
            let Ok(stream) = stream else { continue };
            let counter = counter.clone();
            std::thread::spawn(move || {
                stream.set_nodelay(true).unwrap();
                let mut reader = BufReader::new(stream.try_clone().unwrap());
                let mut writer = stream;
                loop {
                    let mut length = 0;
                    loop {
                        let mut line = String::new();
                        if reader.read_line(&mut line).unwrap_or(0) == 0 {
                            return;
                        }
                        if line == "\r\n" {
                            break;
                        }
                        if let Some(v) = line.to_ascii_lowercase().strip_prefix("content-length:") {
                            length = v.trim().parse().unwrap();
                        }
                    }
                    let mut body = vec![0; length];
                    reader.read_exact(&mut body).unwrap();
                    let req: Value = serde_json::from_slice(&body).unwrap();
                    assert_eq!(
                        req["observation"].as_array().unwrap().len(),
                        16,
                        "(s, s*) of four points"
                    );
                    if req["new_episode"] == true {
                        counter.fetch_add(1, Ordering::SeqCst);
                    }
                    let answer = r#"{"action":[0,0,0,0,0,0]}"#;
                    // One write: head and body in one segment (no Nagle wait).
                    let response = format!(
                        "HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{answer}",
                        answer.len()
                    );
                    writer.write_all(response.as_bytes()).unwrap();
                }
            });
        }
    });
    (url, starts)
}

#[test]
fn a_policy_behind_a_url_scores_like_the_same_builtin() {
    let db = temp_db("eval-url");
    let (url, starts) = zero_policy();
    let args = |c: &str| -> Vec<String> {
        [
            "--env",
            "FourPoints-FreeCamera-v1",
            "--controller",
            c,
            "--episodes",
            "3",
        ]
        .map(String::from)
        .to_vec()
    };
    let remote = eval_json(&db, &args(&url).iter().map(String::as_str).collect::<Vec<_>>());
    let local = eval_json(&db, &args("zero").iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(remote[0]["episodes"], local[0]["episodes"]);
    assert_eq!(
        starts.load(std::sync::atomic::Ordering::SeqCst),
        3,
        "one new episode per episode"
    );
    let c = Connection::open(&db).unwrap();
    let (kind, actions): (String, i64) = c
        .query_row(
            "SELECT controller_kind, (SELECT COUNT(*) FROM episodes WHERE run_id = 1 AND actions IS NOT NULL) FROM runs WHERE id = 1",
            [],
            |r| Ok((r.get(0)?, r.get(1)?)),
        )
        .unwrap();
    assert_eq!(
        (kind.as_str(), actions),
        ("external", 3),
        "an external run keeps its actions for replay"
    );
    // A policy that is not there fails the episode, and the run records the controller error.
    let gone = eval_json(
        &db,
        &[
            "--env",
            "FourPoints-FreeCamera-v1",
            "--controller",
            "http://127.0.0.1:9/act",
            "--episodes",
            "1",
        ],
    );
    assert!(
        gone[0]["episodes"][0]["controller_error"]
            .as_str()
            .unwrap()
            .contains("127.0.0.1:9")
    );
}

#[test]
fn the_leaderboard_routes_serve_runs_replays_and_figures() {
    let db = temp_db("eval-routes");
    for (env, controller, suite) in [
        ("ThreePoints-FreeCamera-v1", "s_pp", "public"),
        ("ThreePoints-FreeCamera-v1", "s_sp", "public"),
        ("ThreePoints-FreeCamera-v1", "zero", "hidden"),
        ("Sphere-Arm-v1", "s", "public"),
    ] {
        let episodes = if env.starts_with("Sphere") { "2" } else { "4" };
        cli(
            &db,
            &[
                "eval",
                "--env",
                env,
                "--controller",
                controller,
                "--episodes",
                episodes,
                "--suite",
                suite,
            ],
        );
    }
    let server = Server::start(&["--db", db.to_str().unwrap()]);
    let c = Client::new(&server);
    let (s, board) = c.get("/v1/leaderboard?env_id=ThreePoints-FreeCamera-v1");
    assert_eq!(s, 200);
    let runs = board["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 3);
    let rates: Vec<f64> = runs
        .iter()
        .map(|r| r["aggregate"]["success_rate"].as_f64().unwrap())
        .collect();
    assert!(rates.windows(2).all(|w| w[0] >= w[1]), "best first: {rates:?}");
    assert_eq!(runs[2]["controller"], "zero");
    let (_, all) = c.get("/v1/leaderboard");
    assert_eq!(all["runs"].as_array().unwrap().len(), 4);
    let (s, r) = c.get("/v1/leaderboard?env_id=Nope-v1");
    assert_eq!((s, r["code"].as_str()), (404, Some("unknown_env")));
    for bad in [
        "/v1/runs/99",
        "/v1/runs/abc",
        "/v1/runs/1/episodes/9",
        "/v1/runs/1/episodes/-1",
        "/v1/runs/1/episodes/0/x.png",
    ] {
        let (s, r) = c.get(bad);
        assert_eq!(s, 404, "{bad}: {r}");
    }
    let (_, run) = c.get("/v1/runs/1");
    assert_eq!(run["controller_config"]["kind"], "law");
    assert_eq!(run["episodes"][3]["seed"], 1_000_003);
    let (_, hidden) = c.get("/v1/runs/3");
    assert!(
        hidden["episodes"]
            .as_array()
            .unwrap()
            .iter()
            .all(|e| e["seed"].is_null())
    );
    let (s, r) = c.get("/v1/runs/3/episodes/0");
    assert_eq!((s, r["code"].as_str()), (403, Some("hidden_suite")));
    // A built-in run replays to the metrics it stored.
    let (_, replay) = c.get("/v1/runs/4/episodes/1");
    let last = replay["steps"].as_array().unwrap().last().unwrap().clone();
    let (_, run4) = c.get("/v1/runs/4");
    assert_eq!(
        last["e2"].as_f64().unwrap().sqrt(),
        run4["episodes"][1]["final_feature_error"].as_f64().unwrap()
    );
    for figure in ["error", "velocity", "trajectory"] {
        let (s, kind, png) = c.get_bytes(&format!("/v1/runs/1/episodes/2/{figure}.png"));
        assert_eq!((s, kind.as_str()), (200, "image/png"), "{figure}");
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        let (w, h) = (
            u32::from_be_bytes(png[16..20].try_into().unwrap()),
            u32::from_be_bytes(png[20..24].try_into().unwrap()),
        );
        assert_eq!((w, h), (640, 420), "{figure}");
        assert!(png.len() > 5_000, "{figure}: a drawn figure");
    }
    let (s, kind, page) = c.get_bytes("/");
    assert_eq!(s, 200);
    assert!(kind.starts_with("text/html"));
    assert!(String::from_utf8(page).unwrap().contains("/v1/leaderboard"));
}

fn zeros(n: usize) -> Value {
    json!(vec![0.0; n])
}

/// GET /v1/families: a controller with a run on every tier of a family gets one score, the mean
/// of its latest runs' success rates with the interval `family_score` gives; one without a run
/// on every tier gets none; runs carry their family and tier.
#[test]
fn a_family_scores_each_controllers_latest_run_on_every_tier() {
    let db = temp_db("eval-families");
    let family = "ThreePoints-FreeCamera";
    let tiers = ["v1", "Wide-v1", "Roll-v1", "Perturbed-v1"];
    let eval = |env: &str, controller: &str, episodes: &str| {
        cli(
            &db,
            &["eval", "--env", env, "--controller", controller, "--episodes", episodes],
        );
    };
    for tier in tiers {
        eval(&format!("{family}-{tier}"), "s_sp", "2");
        eval(&format!("{family}-{tier}"), "pbvs", "1");
    }
    eval(&format!("{family}-v1"), "s_pp", "2");
    // A later run of s_sp on the base scenario replaces the earlier one in the score.
    eval(&format!("{family}-v1"), "s_sp", "1");
    let server = Server::start(&["--db", db.to_str().unwrap()]);
    let c = Client::new(&server);

    let (s, boards) = c.get(&format!("/v1/families?family={family}"));
    assert_eq!(s, 200, "{boards}");
    let boards = boards.as_array().unwrap();
    assert_eq!(boards.len(), 2, "a public and a hidden board");
    let public = boards.iter().find(|b| b["suite"] == "public").unwrap();
    let ids: Vec<String> = tiers.iter().map(|t| format!("{family}-{t}")).collect();
    assert_eq!(public["env_ids"], json!(ids));
    let entries = public["entries"].as_array().unwrap();
    // s_pp has no run on the tiers; pbvs, which reads the true pose, comes after every ranked entry.
    let names: Vec<_> = entries
        .iter()
        .map(|e| (e["controller"].clone(), e["oracle"].clone()))
        .collect();
    assert_eq!(names, vec![(json!("s_sp"), json!(false)), (json!("pbvs"), json!(true))]);
    let entry = &entries[0];
    let runs = entry["runs"].as_array().unwrap();
    assert_eq!(runs[0]["episodes"], 1, "the latest base run");
    assert_eq!(
        runs.iter().map(|r| r["tier"].clone()).collect::<Vec<_>>(),
        json!(["base", "Wide", "Roll", "Perturbed"]).as_array().unwrap().clone()
    );
    // The same runs as the leaderboard lists, and the score from their counts.
    let mut counts = Vec::new();
    for r in runs {
        let (_, detail) = c.get(&format!("/v1/runs/{}", r["run_id"]));
        assert_eq!(detail["run"]["env_id"], r["env_id"]);
        assert_eq!(detail["run"]["family"], family);
        assert_eq!(detail["run"]["tier"], r["tier"]);
        let a = &detail["run"]["aggregate"];
        counts.push((
            a["successes"].as_u64().unwrap() as usize,
            a["episodes"].as_u64().unwrap() as usize,
        ));
    }
    let (score, ci) = servoarena_env::eval::family_score(&counts).unwrap();
    assert_eq!(entry["score"].as_f64().unwrap(), score);
    assert_eq!(entry["score_ci"], json!({ "low": ci.low, "high": ci.high }));
    assert_eq!(entry["attempts"], 5, "two base runs and one a tier");
    let hidden = boards.iter().find(|b| b["suite"] == "hidden").unwrap();
    assert_eq!(hidden["entries"], json!([]));

    let (_, all) = c.get("/v1/families");
    let families: Vec<&str> = all
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["family"].as_str().unwrap())
        .collect();
    assert!(families.contains(&"Sphere-Arm") && families.contains(&family));
    let (s, r) = c.get("/v1/families?family=Nope");
    assert_eq!((s, r["code"].as_str()), (404, Some("unknown_family")));
}
