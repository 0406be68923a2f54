//! `servoarena-bench bench-http`: round trips per second over one connection against a server this
//! command starts on a loopback port — the echo endpoint (the floor: HTTP and JSON only) and
//! FreeCamera steps, from a Rust client and from Python's http.client; steps of a scored
//! evaluation beside plain session steps; a batch of 64 FreeCamera envs; and the resident memory
//! with 1,000 idle sessions. Printed, never asserted; `scripts/bench-http.sh` writes the figures,
//! with the machine and the commit, to docs/benchmarks/bench-http.md.

use serde_json::{Value, json};
use servoarena_server::http::{ConnectionLimits, MAX_ENVS, ServeConfig, SessionLimits, serve_on};
use std::time::{Duration, Instant};

fn rss_kib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

struct Client {
    agent: ureq::Agent,
    base: String,
}

impl Client {
    fn post(&self, path: &str, body: &Value) -> Result<Value, Box<dyn std::error::Error>> {
        let mut r = self.agent.post(format!("{}{path}", self.base)).send_json(body)?;
        Ok(r.body_mut().read_json()?)
    }

    /// A POST with `Authorization: Bearer <token>` (every evaluation route needs it).
    fn post_auth(&self, path: &str, token: &str, body: &Value) -> Result<Value, Box<dyn std::error::Error>> {
        let mut r = self
            .agent
            .post(format!("{}{path}", self.base))
            .header("authorization", format!("Bearer {token}"))
            .send_json(body)?;
        Ok(r.body_mut().read_json()?)
    }
}

fn rate(n: usize, t: Instant) -> f64 {
    n as f64 / t.elapsed().as_secs_f64()
}

pub fn run(steps: usize) -> Result<(), Box<dyn std::error::Error>> {
    // A database of its own, with a token for the scored evaluation.
    let db_path = std::env::temp_dir().join(format!("servoarena-bench-http-{}.db", std::process::id()));
    let token = servoarena_server::db::Db::open(&db_path)?.create_token("bench-http")?.1;
    let result = measure(steps, &db_path, &token);
    for suffix in ["", "-wal", "-shm"] {
        std::fs::remove_file(format!("{}{suffix}", db_path.display())).ok();
    }
    result
}

fn measure(steps: usize, db: &std::path::Path, token: &str) -> Result<(), Box<dyn std::error::Error>> {
    let config = ServeConfig {
        bind: "127.0.0.1:0".parse()?,
        // One client opens every session here.
        sessions: SessionLimits {
            idle_ttl: Duration::from_secs(3600),
            max_age: Duration::from_secs(86_400),
            max_sessions: 2000,
            max_sessions_per_client: 2000,
            max_envs_per_client: MAX_ENVS,
            max_evaluations: 16,
            max_evaluations_per_token: 16,
            evaluation_start_timeout: Duration::from_secs(30),
            // The benchmark's plain session and its evaluation share one address.
            exclusive_evaluations: false,
        },
        body_limit: 64 * 1024,
        batch_body_limit: 4 << 20,
        batch_threads: 0,
        db: db.to_path_buf(),
        connections: ConnectionLimits {
            idle_timeout: Duration::from_secs(30),
            request_timeout: Duration::from_secs(30),
            max_connections: std::num::NonZeroUsize::new(1024).expect("not zero"),
            max_connections_per_client: std::num::NonZeroUsize::new(1024).expect("not zero"),
        },
        evaluations_per_hour: 30,
    };
    let addr = serve_on(config)?;
    let c = Client {
        agent: ureq::Agent::config_builder().build().into(),
        base: format!("http://{addr}"),
    };
    let print = |v: Value| println!("{v}");
    // Rust client: echo, then steps.
    let sid = c.post("/v1/sessions", &json!({ "env_id": "ThreePoints-FreeCamera-v1" }))?["session_id"]
        .as_str()
        .ok_or("no session id")?
        .to_string();
    c.post(&format!("/v1/sessions/{sid}/reset"), &json!({ "seed": 0 }))?;
    let action = json!({ "action": [0.001, 0.0, 0.0, 0.0, 0.0, 0.0] });
    // Echo and step alternate, each timed on its own, so that the machine's drift hits both alike.
    let (mut echo_time, mut step_time) = (Duration::ZERO, Duration::ZERO);
    for _ in 0..steps {
        let t = Instant::now();
        c.post("/v1/echo", &action)?;
        echo_time += t.elapsed();
        let t = Instant::now();
        let r = c.post(&format!("/v1/sessions/{sid}/step"), &action)?;
        step_time += t.elapsed();
        if r["terminated"] == true || r["truncated"] == true {
            c.post(&format!("/v1/sessions/{sid}/reset"), &json!({}))?;
        }
    }
    let echo = steps as f64 / echo_time.as_secs_f64();
    let step = steps as f64 / step_time.as_secs_f64();
    print(json!({ "client": "rust ureq", "endpoint": "echo", "round_trips_per_s": echo }));
    print(
        json!({ "client": "rust ureq", "endpoint": "step", "round_trips_per_s": step,
        "overhead_over_echo": echo / step - 1.0 }),
    );
    // A scored evaluation's steps against plain session steps, alternating, on the same env.
    let created = c.post_auth(
        "/v1/evaluations",
        token,
        &json!({ "env_id": "ThreePoints-FreeCamera-v1", "controller_name": "bench-http" }),
    )?;
    let eid = created["evaluation_id"].as_str().ok_or("no evaluation id")?.to_string();
    c.post_auth(&format!("/v1/evaluations/{eid}/reset"), token, &json!({}))?;
    c.post(&format!("/v1/sessions/{sid}/reset"), &json!({ "seed": 0 }))?;
    let (mut eval_time, mut session_time, mut n) = (Duration::ZERO, Duration::ZERO, 0usize);
    for _ in 0..steps {
        let t = Instant::now();
        let r = c.post(&format!("/v1/sessions/{sid}/step"), &action)?;
        session_time += t.elapsed();
        if r["terminated"] == true || r["truncated"] == true {
            c.post(&format!("/v1/sessions/{sid}/reset"), &json!({}))?;
        }
        let t = Instant::now();
        let r = c.post_auth(&format!("/v1/evaluations/{eid}/step"), token, &action)?;
        eval_time += t.elapsed();
        n += 1;
        if !r["run_id"].is_null() {
            break;
        }
        if r["terminated"] == true || r["truncated"] == true {
            c.post_auth(&format!("/v1/evaluations/{eid}/reset"), token, &json!({}))?;
        }
    }
    let (session, scored) = (
        n as f64 / session_time.as_secs_f64(),
        n as f64 / eval_time.as_secs_f64(),
    );
    print(
        json!({ "client": "rust ureq", "endpoint": "evaluation step", "round_trips_per_s": scored,
        "session_step_round_trips_per_s": session, "overhead_over_session_step": session / scored - 1.0 }),
    );
    // Python's http.client, when there is a python3.
    match std::process::Command::new("python3")
        .args(["-", &c.base, &steps.to_string()])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
    {
        Ok(mut child) => {
            use std::io::Write;
            child
                .stdin
                .take()
                .ok_or("stdin")?
                .write_all(include_bytes!("../../scripts/bench_http_client.py"))?;
            let out = child.wait_with_output()?;
            let lines: Vec<Value> = String::from_utf8_lossy(&out.stdout)
                .lines()
                .filter_map(|l| serde_json::from_str(l).ok())
                .collect();
            if let [e, s] = &lines[..] {
                let (e, s) = (
                    e["round_trips_per_s"].as_f64().unwrap_or(0.0),
                    s["round_trips_per_s"].as_f64().unwrap_or(1.0),
                );
                print(json!({ "client": "python http.client", "endpoint": "echo", "round_trips_per_s": e }));
                print(
                    json!({ "client": "python http.client", "endpoint": "step", "round_trips_per_s": s,
                    "overhead_over_echo": e / s - 1.0 }),
                );
            } else {
                eprintln!("the Python client failed: {}", String::from_utf8_lossy(&out.stdout));
            }
        }
        Err(e) => eprintln!("no python3 ({e}): Python figures skipped"),
    }
    // A batch of 64 over one connection.
    let n = 64;
    let b = c.post("/v1/batches", &json!({ "env_id": "ThreePoints-FreeCamera-v1", "n": n }))?;
    let bid = b["batch_id"].as_str().ok_or("no batch id")?.to_string();
    c.post(&format!("/v1/batches/{bid}/reset"), &json!({ "seed": 0 }))?;
    let actions = json!({ "actions": vec![[0.001, 0.0, 0.0, 0.0, 0.0, 0.0]; n] });
    let calls = (steps / 10).max(10);
    let t = Instant::now();
    for _ in 0..calls {
        c.post(&format!("/v1/batches/{bid}/step"), &actions)?;
    }
    print(json!({ "client": "rust ureq", "endpoint": "batch step, n = 64", "env_steps_per_s": rate(calls * n, t) }));
    // Memory: 1,000 idle arm sessions, each reset once.
    let before = rss_kib().unwrap_or(0);
    for _ in 0..1000 {
        let s = c.post("/v1/sessions", &json!({ "env_id": "ThreePoints-Arm-v1" }))?;
        let id = s["session_id"].as_str().ok_or("no session id")?;
        c.post(&format!("/v1/sessions/{id}/reset"), &json!({ "seed": 0 }))?;
    }
    let after = rss_kib().unwrap_or(0);
    print(
        json!({ "sessions": 1000, "env": "ThreePoints-Arm-v1", "rss_mib": after as f64 / 1024.0,
        "rss_added_mib": after.saturating_sub(before) as f64 / 1024.0 }),
    );
    Ok(())
}
