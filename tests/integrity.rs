//! A leaderboard that cannot be gamed, end to end against the real binary: hidden suites drawn
//! afresh for every evaluation, every evaluation recorded however it ended, a per-token rate
//! limit, attempts on a paginated board, evaluations bound to their token, places that only
//! running evaluations hold (a share per token), no plain session beside a scored episode as its
//! simulator, ids out of the logs, and a database only its owner can read, holding no hidden seed.

use rusqlite::Connection;
use serde_json::{Value, json};
use servoarena_tests::{Client, Server, bearer, cli, temp_db};
use std::path::{Path, PathBuf};

fn evaluation(env_id: &str, suite: &str, name: &str, episodes: usize) -> Value {
    json!({ "env_id": env_id, "suite": suite, "controller_name": name, "episodes": episodes })
}

/// Starts an evaluation with `auth`; its id.
fn start(c: &Client, auth: &str, body: &Value) -> String {
    let (s, created) = c.post_auth("/v1/evaluations", Some(auth), body);
    assert_eq!(s, 201, "{created}");
    created["evaluation_id"].as_str().unwrap().to_string()
}

/// Plays every episode left with zero actions; the last step's body.
fn play_zero(c: &Client, id: &str) -> Value {
    loop {
        let (s, r) = c.post_raw(&format!("/v1/evaluations/{id}/reset"), None, b"");
        if s == 409 && r["code"] == "evaluation_complete" {
            return Value::Null;
        }
        assert_eq!(s, 200, "{r}");
        loop {
            let (s, r) = c.post(
                &format!("/v1/evaluations/{id}/step"),
                &json!({ "action": vec![0.0; 6] }),
            );
            assert_eq!(s, 200, "{r}");
            if r["run_id"].is_i64() {
                return r;
            }
            if r["terminated"] == true || r["truncated"] == true {
                break;
            }
        }
    }
}

/// The `evaluations` rows: (status, token name) in start order.
fn recorded(db: &Path) -> Vec<(String, String)> {
    let c = Connection::open(db).unwrap();
    let mut q = c
        .prepare("SELECT e.status, t.name FROM evaluations e JOIN tokens t ON t.id = e.token_id ORDER BY e.id")
        .unwrap();
    q.query_map([], |r| Ok((r.get(0)?, r.get(1)?)))
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap()
}

#[test]
fn every_evaluation_draws_its_own_hidden_starts() {
    let db = temp_db("integrity-hidden");
    let t = bearer(&db, "t");
    let server = Server::start(&["--db", db.to_str().unwrap()]);
    let c = Client::with_auth(&server, &t);
    // The first observation of hidden episode 0 gives its start away: no two evaluations share it.
    let mut firsts: Vec<Vec<f32>> = Vec::new();
    for _ in 0..4 {
        let id = start(&c, &t, &evaluation("ThreePoints-FreeCamera-v1", "hidden", "me", 2));
        let (s, r) = c.post_raw(&format!("/v1/evaluations/{id}/reset"), None, b"");
        assert_eq!(s, 200, "{r}");
        assert!(r["seed"].is_null(), "{r}");
        firsts.push(servoarena_tests::obs(&r));
        assert_eq!(c.delete(&format!("/v1/evaluations/{id}")).0, 204);
    }
    for (i, a) in firsts.iter().enumerate() {
        for b in &firsts[i + 1..] {
            assert_ne!(a, b, "two evaluations started from the same hidden start");
        }
    }
    // The public suite's starts are fixed: the same in every evaluation.
    let public: Vec<Vec<f32>> = (0..2)
        .map(|_| {
            let id = start(&c, &t, &evaluation("ThreePoints-FreeCamera-v1", "public", "me", 1));
            let (_, r) = c.post_raw(&format!("/v1/evaluations/{id}/reset"), None, b"");
            servoarena_tests::obs(&r)
        })
        .collect();
    assert_eq!(public[0], public[1]);
    // Abandoned ones are recorded, with their token.
    let rows = recorded(&db);
    assert_eq!(rows.len(), 6);
    assert!(rows[..4].iter().all(|(s, n)| s == "abandoned" && n == "t"), "{rows:?}");
}

#[test]
fn a_hidden_run_keeps_a_commitment_to_its_seeds_never_the_seeds() {
    let db = temp_db("integrity-commitment");
    let t = bearer(&db, "t");
    let server = Server::start(&["--db", db.to_str().unwrap()]);
    let c = Client::with_auth(&server, &t);
    let id = start(&c, &t, &evaluation("Sphere-FreeCamera-v1", "hidden", "me", 2));
    let last = play_zero(&c, &id);
    let run_id = last["run_id"].as_i64().expect("the last step stores the run");
    let (_, run) = c.get(&format!("/v1/runs/{run_id}"));
    assert_eq!(run["episodes"].as_array().unwrap().len(), 2);
    assert!(
        run["episodes"].as_array().unwrap().iter().all(|e| e["seed"].is_null()),
        "{run}"
    );
    // Nobody sees a hidden episode replayed: its trajectory would give its start away.
    let (s, r) = c.get(&format!("/v1/runs/{run_id}/episodes/0"));
    assert_eq!((s, r["code"].as_str()), (403, Some("hidden_suite")));
    let (s, _, _) = c.get_bytes(&format!("/v1/runs/{run_id}/episodes/0/trajectory.png"));
    assert_eq!(s, 403);
    let conn = Connection::open(&db).unwrap();
    let (seeds, commitment): (Option<String>, Option<Vec<u8>>) = conn
        .query_row(
            "SELECT seeds, seeds_commitment FROM runs WHERE id = ?1",
            [run_id],
            |r| Ok((r.get(0)?, r.get(1)?)),
        )
        .unwrap();
    assert_eq!(seeds, None);
    assert_eq!(commitment.map(|c| c.len()), Some(32));
    let stored_seeds: i64 = conn
        .query_row("SELECT COUNT(seed) FROM episodes WHERE run_id = ?1", [run_id], |r| {
            r.get(0)
        })
        .unwrap();
    assert_eq!(stored_seeds, 0);
    let status: String = conn
        .query_row("SELECT status FROM evaluations WHERE run_id = ?1", [run_id], |r| {
            r.get(0)
        })
        .unwrap();
    assert_eq!(status, "complete");
}

#[test]
fn one_token_may_start_only_so_many_evaluations_an_hour() {
    let db = temp_db("integrity-rate");
    let (a, b) = (bearer(&db, "a"), bearer(&db, "b"));
    let flags = ["--db", db.to_str().unwrap(), "--evaluations-per-hour", "2"];
    let server = Server::start(&flags);
    let c = Client::new(&server);
    let body = evaluation("Sphere-FreeCamera-v1", "public", "me", 1);
    for _ in 0..2 {
        // Abandoned at once: it counts all the same.
        let id = start(&c, &a, &body);
        assert_eq!(c.call_auth("DELETE", &format!("/v1/evaluations/{id}"), Some(&a)).0, 204);
    }
    let (s, r, retry) = c.post_auth_header("/v1/evaluations", Some(&a), &body, "retry-after");
    assert_eq!((s, r["code"].as_str()), (429, Some("rate_limited")), "{r}");
    let retry: u64 = retry.expect("a 429 says when to retry").parse().unwrap();
    assert!((1..=3600).contains(&retry), "{retry}");
    // Another token is not held back by it.
    start(&c, &b, &body);
    // The count lives in the database: a restarted server still refuses.
    drop(server);
    let server = Server::start(&flags);
    let c = Client::new(&server);
    let (s, r) = c.post_auth("/v1/evaluations", Some(&a), &body);
    assert_eq!((s, r["code"].as_str()), (429, Some("rate_limited")), "{r}");
    // The evaluation b left open when the server stopped is over, and says so.
    let rows = recorded(&db);
    assert_eq!(rows.len(), 3, "refused starts are not recorded: {rows:?}");
    assert_eq!(rows[2], ("interrupted".to_string(), "b".to_string()));
}

#[test]
fn the_board_counts_attempts_and_comes_in_pages() {
    let db = temp_db("integrity-board");
    let t = bearer(&db, "t");
    let server = Server::start(&["--db", db.to_str().unwrap()]);
    let c = Client::with_auth(&server, &t);
    let body = evaluation("Sphere-FreeCamera-v1", "public", "tries", 1);
    // Two attempts abandoned, the third stored: the board says 3.
    for _ in 0..2 {
        let id = start(&c, &t, &body);
        c.post_raw(&format!("/v1/evaluations/{id}/reset"), None, b"");
        assert_eq!(c.delete(&format!("/v1/evaluations/{id}")).0, 204);
    }
    let id = start(&c, &t, &body);
    let run_id = play_zero(&c, &id)["run_id"].as_i64().unwrap();
    let (_, run) = c.get(&format!("/v1/runs/{run_id}"));
    assert_eq!(run["run"]["attempts"], 3, "{run}");
    drop(server);
    for controller in ["zero", "s_pp", "s_sp"] {
        cli(
            &db,
            &[
                "eval",
                "--env",
                "ThreePoints-FreeCamera-v1",
                "--controller",
                controller,
                "--episodes",
                "1",
            ],
        );
    }
    let server = Server::start(&["--db", db.to_str().unwrap()]);
    let c = Client::new(&server);
    let (s, all) = c.get("/v1/leaderboard");
    assert_eq!(s, 200);
    assert_eq!((all["total"].as_u64(), all["next"].as_str()), (Some(4), None));
    let tries = all["runs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["controller"] == "tries")
        .unwrap();
    assert_eq!(tries["attempts"], 3);
    // Pages of 3 then 1, in the board's order, neither overlapping nor skipping.
    let (_, first) = c.get("/v1/leaderboard?limit=3");
    assert_eq!(first["runs"].as_array().unwrap().len(), 3);
    let next = first["next"].as_str().expect("a next page").to_string();
    assert_eq!(next, "/v1/leaderboard?limit=3&offset=3");
    let (_, second) = c.get(&next);
    assert_eq!(second["runs"].as_array().unwrap().len(), 1);
    assert!(second["next"].is_null());
    let paged: Vec<Value> = first["runs"]
        .as_array()
        .unwrap()
        .iter()
        .chain(second["runs"].as_array().unwrap())
        .cloned()
        .collect();
    assert_eq!(&paged, all["runs"].as_array().unwrap());
    // The document says they are query parameters, and optional.
    let doc = c.get("/v1/openapi.json").1;
    for p in doc["paths"]["/v1/leaderboard"]["get"]["parameters"].as_array().unwrap() {
        assert_eq!((&p["in"], &p["required"]), (&json!("query"), &json!(false)), "{p}");
    }
    let (_, filtered) = c.get("/v1/leaderboard?env_id=ThreePoints-FreeCamera-v1&limit=2");
    assert_eq!(filtered["total"], 3);
    assert_eq!(
        filtered["next"],
        "/v1/leaderboard?env_id=ThreePoints-FreeCamera-v1&limit=2&offset=2"
    );
    for bad in ["limit=0", "limit=501", "offset=-1", "offset=2147483648", "limit=x"] {
        let (s, r) = c.get(&format!("/v1/leaderboard?{bad}"));
        assert_eq!(s, 400, "{bad}: {r}");
        assert!(r["code"].is_string(), "{bad}: {r}");
    }
}

#[test]
fn every_evaluation_route_needs_the_token_that_started_it() {
    let db = temp_db("integrity-bound");
    let (a, b) = (bearer(&db, "a"), bearer(&db, "b"));
    let server = Server::start(&["--db", db.to_str().unwrap()]);
    let c = Client::new(&server);
    let id = start(&c, &a, &evaluation("Sphere-FreeCamera-v1", "public", "me", 1));
    let path = |p: &str| format!("/v1/evaluations/{id}{p}");
    let step = json!({ "action": vec![0.0; 6] });
    // Without a token: 401; with another token: as if it did not exist.
    for (auth, status, code) in [(None, 401, "unauthorized"), (Some(b.as_str()), 404, "unknown_session")] {
        assert_eq!(c.post_auth(&path("/reset"), auth, &json!({})).1["code"], code);
        for method in ["GET", "DELETE"] {
            let (s, r) = c.call_auth(method, &path(""), auth);
            assert_eq!((s, r["code"].as_str()), (status, Some(code)), "{method} {auth:?}");
        }
        let (s, r) = c.post_auth(&path("/step"), auth, &step);
        assert_eq!((s, r["code"].as_str()), (status, Some(code)), "step {auth:?}");
    }
    // None of that touched it: its own token (the scheme in any case) resets episode 0.
    let lower = a.replacen("Bearer", "bearer", 1);
    let (s, r) = c.post_auth(&path("/reset"), Some(&lower), &json!({}));
    assert_eq!((s, r["episode"].as_u64()), (200, Some(0)), "{r}");
    let (s, r) = c.post_auth(&path("/step"), Some(&a.replacen("Bearer", "BEARER", 1)), &step);
    assert_eq!((s, r["info"]["step"].as_u64()), (200, Some(1)), "{r}");
    let (s, r) = c.post_auth(
        "/v1/evaluations",
        Some(&lower),
        &evaluation("Sphere-FreeCamera-v1", "public", "x", 1),
    );
    assert_eq!(s, 201, "{r}");
    // The token is checked first: without one, a deleted or unknown id is 401 too, not 204 or 404.
    assert_eq!(c.call_auth("DELETE", &path(""), Some(&a)).0, 204);
    let unknown = "/v1/evaluations/0123456789abcdef0123456789abcdef";
    for p in [path(""), unknown.to_string()] {
        for method in ["GET", "DELETE"] {
            let (s, r) = c.call_auth(method, &p, None);
            assert_eq!((s, r["code"].as_str()), (401, Some("unauthorized")), "{method} {p}");
        }
    }
}

#[test]
fn revoking_a_token_ends_its_open_evaluations() {
    let db = temp_db("integrity-revoke");
    let (a, b) = (bearer(&db, "a"), bearer(&db, "b"));
    let server = Server::start(&["--db", db.to_str().unwrap()]);
    let c = Client::new(&server);
    let body = evaluation("Sphere-FreeCamera-v1", "public", "me", 1);
    let (mid, idle) = (start(&c, &a, &body), start(&c, &a, &body));
    let other = start(&c, &b, &body);
    let step = json!({ "action": vec![0.0; 6] });
    c.post_auth(&format!("/v1/evaluations/{mid}/reset"), Some(&a), &json!({}));
    assert_eq!(
        c.post_auth(&format!("/v1/evaluations/{mid}/step"), Some(&a), &step).0,
        200
    );
    cli(&db, &["token", "revoke", "a"]);
    for id in [&mid, &idle] {
        let (s, r) = c.post_auth(&format!("/v1/evaluations/{id}/step"), Some(&a), &step);
        assert_eq!((s, r["code"].as_str()), (410, Some("token_revoked")), "{r}");
        // It stays ended.
        let (s, r) = c.call_auth("GET", &format!("/v1/evaluations/{id}"), Some(&a));
        assert_eq!((s, r["code"].as_str()), (410, Some("token_revoked")), "{r}");
    }
    // The other token's evaluation goes on, to a stored run; none of a's is stored.
    let cb = Client::with_auth(&server, &b);
    let run_id = play_zero(&cb, &other)["run_id"].as_i64().unwrap();
    let (_, board) = c.get("/v1/leaderboard");
    let ids: Vec<i64> = board["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["run_id"].as_i64().unwrap())
        .collect();
    assert_eq!(ids, vec![run_id]);
    let rows = recorded(&db);
    let statuses: Vec<&str> = rows.iter().map(|(s, _)| s.as_str()).collect();
    assert_eq!(statuses, ["revoked", "revoked", "complete"]);
}

#[test]
fn an_evaluation_left_idle_is_recorded_as_expired() {
    let db = temp_db("integrity-expired");
    let t = bearer(&db, "t");
    let server = Server::start(&["--db", db.to_str().unwrap(), "--session-ttl", "0.5"]);
    let c = Client::with_auth(&server, &t);
    let id = start(&c, &t, &evaluation("Sphere-FreeCamera-v1", "public", "me", 1));
    std::thread::sleep(std::time::Duration::from_millis(2_000));
    let (s, r) = c.post_raw(&format!("/v1/evaluations/{id}/reset"), None, b"");
    assert_eq!((s, r["code"].as_str()), (410, Some("evaluation_expired")), "{r}");
    assert_eq!(recorded(&db), [("expired".to_string(), "t".to_string())]);
}

#[test]
fn evaluations_hold_their_places_only_while_they_run_and_a_token_holds_a_share() {
    let db = temp_db("integrity-places");
    let (x, y, z) = (bearer(&db, "x"), bearer(&db, "y"), bearer(&db, "z"));
    let server = Server::start(&[
        "--db",
        db.to_str().unwrap(),
        "--max-evaluations",
        "4",
        "--max-evaluations-per-token",
        "2",
    ]);
    let c = Client::new(&server);
    let body = evaluation("Sphere-FreeCamera-v1", "public", "me", 1);
    let refused = |auth: &str| {
        let (s, r) = c.post_auth("/v1/evaluations", Some(auth), &body);
        assert_eq!(s, 429, "{r}");
        assert!(r["message"].is_string(), "{r}");
        r["code"].as_str().unwrap().to_string()
    };
    // X takes its share of two; Y starts two more, and the server is full.
    let (x1, x2) = (start(&c, &x, &body), start(&c, &x, &body));
    assert_eq!(refused(&x), "too_many_token_evaluations");
    start(&c, &y, &body);
    start(&c, &y, &body);
    assert_eq!(refused(&z), "too_many_evaluations");
    // X completes x1: its place is free at once, and it still answers with its run.
    let xc = Client::with_auth(&server, &x);
    assert!(play_zero(&xc, &x1)["run_id"].is_i64());
    let (s, status) = xc.get(&format!("/v1/evaluations/{x1}"));
    assert_eq!((s, status["status"].as_str()), (200, Some("complete")), "{status}");
    start(&c, &z, &body);
    assert_eq!(refused(&z), "too_many_evaluations");
    // X abandons x2: free at once.
    assert_eq!(xc.delete(&format!("/v1/evaluations/{x2}")).0, 204);
    start(&c, &z, &body);
    // Every release is the end its row records.
    let of = |name: &str| {
        recorded(&db)
            .into_iter()
            .filter(|(_, t)| t == name)
            .map(|(s, _)| s)
            .collect::<Vec<_>>()
    };
    assert_eq!(of("x"), ["complete", "abandoned"]);
    assert_eq!(of("z"), ["running", "running"]);
}

#[test]
fn an_evaluation_never_reset_expires_after_the_start_timeout() {
    let db = temp_db("integrity-start-timeout");
    let t = bearer(&db, "t");
    let timeout = std::time::Duration::from_secs(1);
    let server = Server::start(&[
        "--db",
        db.to_str().unwrap(),
        "--max-evaluations",
        "1",
        "--evaluation-start-timeout",
        "1",
    ]);
    let c = Client::with_auth(&server, &t);
    let body = evaluation("Sphere-FreeCamera-v1", "public", "me", 1);
    let id = start(&c, &t, &body);
    // It holds the server's one place until it expires; the wait derives from the configured
    // timeout, with margin for a loaded machine.
    let (s, r) = c.post_auth("/v1/evaluations", Some(&t), &body);
    assert_eq!((s, r["code"].as_str()), (429, Some("too_many_evaluations")), "{r}");
    let began = std::time::Instant::now();
    let expired = loop {
        let (s, r) = c.get(&format!("/v1/evaluations/{id}"));
        if s != 200 || began.elapsed() > timeout * 10 {
            break (s, r);
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    assert!(began.elapsed() >= timeout.mul_f64(0.9), "not before its timeout");
    assert_eq!(
        (expired.0, expired.1["code"].as_str()),
        (410, Some("evaluation_expired")),
        "{}",
        expired.1
    );
    assert!(
        expired.1["message"].as_str().unwrap().contains("start timeout"),
        "{}",
        expired.1
    );
    start(&c, &t, &body);
    // The reaper records the end within its period (half a second).
    let began = std::time::Instant::now();
    while recorded(&db)[0].0 == "running" && began.elapsed() < timeout * 10 {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    assert_eq!(recorded(&db)[0].0, "expired");
}

#[test]
fn a_plain_session_is_refused_beside_a_running_evaluation_of_its_plant() {
    let db = temp_db("integrity-exclusive");
    let t = bearer(&db, "t");
    let server = Server::start(&["--db", db.to_str().unwrap()]);
    let c = Client::with_auth(&server, &t);
    let before = c.session("Sphere-FreeCamera-v1");
    let id = start(&c, &t, &evaluation("Sphere-FreeCamera-Perturbed-v1", "hidden", "me", 2));
    let (s, r) = c.post_raw(&format!("/v1/evaluations/{id}/reset"), None, b"");
    assert_eq!(s, 200, "{r}");
    let conflict = |r: (u16, Value)| {
        assert_eq!(
            (r.0, r.1["code"].as_str()),
            (409, Some("evaluation_running")),
            "{}",
            r.1
        );
    };
    // Any tier and version of its target and plant, opened or reset, as a session or a batch.
    for env in ["Sphere-FreeCamera-v1", "Sphere-FreeCamera-Perturbed-v2"] {
        conflict(c.post("/v1/sessions", &json!({ "env_id": env })));
        conflict(c.post("/v1/batches", &json!({ "env_id": env, "n": 2 })));
    }
    conflict(c.post(&format!("/v1/sessions/{before}/reset"), &json!({ "seed": 1 })));
    // Another target or plant is no simulator of it.
    c.session("FourPoints-FreeCamera-v1");
    c.session("Sphere-Arm-v1");
    // Once it ends, the plant is free again.
    assert_eq!(c.delete(&format!("/v1/evaluations/{id}")).0, 204);
    let (s, r) = c.post(&format!("/v1/sessions/{before}/reset"), &json!({ "seed": 1 }));
    assert_eq!(s, 200, "{r}");
    c.session("Sphere-FreeCamera-v1");
    // A server started to allow it lets them run side by side.
    let server = Server::start(&["--db", db.to_str().unwrap(), "--allow-simulators-during-evaluations"]);
    let c = Client::with_auth(&server, &t);
    let id = start(&c, &t, &evaluation("Sphere-FreeCamera-v1", "public", "me", 1));
    assert_eq!(c.post_raw(&format!("/v1/evaluations/{id}/reset"), None, b"").0, 200);
    c.session("Sphere-FreeCamera-v1");
}

#[test]
fn ids_stay_out_of_the_logs() {
    let db = temp_db("integrity-logs");
    let t = bearer(&db, "t");
    let log = db.with_file_name("server.log");
    let server = Server::start_logged(&["--db", db.to_str().unwrap()], &log);
    let c = Client::with_auth(&server, &t);
    let session = c.session("Sphere-FreeCamera-v1");
    c.post(&format!("/v1/sessions/{session}/reset"), &json!({}));
    let id = start(&c, &t, &evaluation("Sphere-FreeCamera-v1", "public", "me", 1));
    c.post_raw(&format!("/v1/evaluations/{id}/reset"), None, b"");
    c.post(
        &format!("/v1/evaluations/{id}/step"),
        &json!({ "action": vec![0.0; 6] }),
    );
    c.get("/v1/no/such/0123456789abcdef0123456789abcdef");
    drop(server);
    let text = std::fs::read_to_string(&log).unwrap();
    let lines: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).expect("every log line is JSON"))
        .collect();
    let routes: Vec<&str> = lines.iter().filter_map(|l| l["span"]["route"].as_str()).collect();
    assert!(routes.contains(&"/v1/evaluations/{evaluation_id}/step"), "{text}");
    assert!(routes.contains(&"/v1/sessions/{session_id}/reset"), "{text}");
    assert!(routes.iter().any(|r| r.starts_with("unmatched:")), "{text}");
    for secret in [
        &session,
        &id,
        &"0123456789abcdef0123456789abcdef".to_string(),
        &t[7..].to_string(),
    ] {
        assert!(!text.contains(secret.as_str()), "{secret} is in the log:\n{text}");
    }
}

#[cfg(unix)]
#[test]
fn the_database_is_readable_by_its_owner_only() {
    use std::os::unix::fs::PermissionsExt;
    let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
    // Created by `token create`, and by the server.
    let db = temp_db("integrity-mode");
    bearer(&db, "t");
    assert_eq!(mode(&db), 0o600);
    let fresh = temp_db("integrity-mode-serve");
    let server = Server::start(&["--db", fresh.to_str().unwrap()]);
    Client::new(&server).get("/v1/leaderboard");
    for suffix in ["", "-wal", "-shm"] {
        let p = PathBuf::from(format!("{}{suffix}", fresh.display()));
        if p.exists() {
            assert_eq!(mode(&p), 0o600, "{}", p.display());
        }
    }
    drop(server);
    // A file an older server left readable to all is taken back.
    std::fs::set_permissions(&db, std::fs::Permissions::from_mode(0o644)).unwrap();
    let server = Server::start(&["--db", db.to_str().unwrap()]);
    assert_eq!(mode(&db), 0o600);
    drop(server);
}
