//! The HTTP API end to end: the real binary on a loopback port, a real HTTP client, and the
//! in-process env as the reference every trajectory must equal bit for bit.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use servoarena_env::{
    control::{Controller, LawController, Task},
    episode::{Description, Env, ResetOptions},
    scenario::{env_ids, family_of, make_spec},
};
use servoarena_tests::{Client, Server, obs, servoarena};

fn hex(h: u64) -> String {
    format!("{h:016x}")
}

#[test]
fn every_env_over_http_equals_the_in_process_run() {
    let server = Server::start(&[]);
    let c = Client::new(&server);
    // What render draws, over HTTP: the in-process env's frame, number for number.
    let frame = |sid: &str, env: &Env| {
        let (status, f) = c.get(&format!("/v1/sessions/{sid}/frame"));
        assert_eq!(status, 200, "{f}");
        assert_eq!(f, serde_json::to_value(env.frame().unwrap()).unwrap());
    };
    for id in env_ids() {
        let sid = c.session(&id);
        let mut env = Env::new(make_spec(&id).unwrap()).unwrap();
        let (status, f) = c.get(&format!("/v1/sessions/{sid}/frame"));
        assert_eq!((status, f["code"].as_str()), (409, Some("not_reset")), "{id}: {f}");
        let (mut local, info) = env.reset(Some(42), &ResetOptions::default()).unwrap();
        let (status, remote) = c.post(&format!("/v1/sessions/{sid}/reset"), &json!({ "seed": 42 }));
        assert_eq!(status, 200, "{id}: {remote}");
        frame(&sid, &env);
        assert_eq!(obs(&remote), local.vector(), "{id}: reset");
        assert_eq!(remote["info"]["state_hash"], hex(info.state_hash));
        let mut law = LawController::default_for(env.spec().feature.clone());
        let bounds = env.action_bounds();
        law.reset(&Task::of(&env, &bounds).unwrap()).unwrap();
        let mut steps = 0;
        loop {
            let action = law.act(&local).unwrap();
            let s = env.step(&action).unwrap();
            let (status, r) = c.post(&format!("/v1/sessions/{sid}/step"), &json!({ "action": action }));
            assert_eq!(status, 200, "{id}: {r}");
            assert_eq!(obs(&r), s.obs.vector(), "{id}: step {steps}");
            assert_eq!(r["reward"].as_f64().unwrap().to_bits(), s.reward.to_bits());
            assert_eq!(r["info"]["state_hash"], hex(s.info.state_hash), "{id}: step {steps}");
            assert_eq!(
                (r["terminated"].as_bool(), r["truncated"].as_bool()),
                (Some(s.terminated), Some(s.truncated))
            );
            steps += 1;
            local = s.obs;
            if s.terminated || s.truncated {
                let reason = s.info.reason.as_ref().map(|r| r.code());
                assert_eq!(r["info"]["reason"].as_str(), reason, "{id}: how it ended");
                assert_eq!(r["info"]["is_success"], s.info.is_success);
                // The default laws succeed on the base scenarios; the tiers are where they
                // may fail.
                assert!(
                    s.info.is_success || family_of(&id).is_some_and(|(_, tier)| tier != "base"),
                    "{id}: ended by {reason:?}"
                );
                break;
            }
        }
        frame(&sid, &env);
        assert_eq!(c.delete(&format!("/v1/sessions/{sid}")).0, 204);
        // Long enough to compare late images and commands too (up to 2 periods late).
        let at_least = if id.contains("Perturbed-") { 3 } else { 11 };
        assert!(steps >= at_least, "{id}: {steps} steps");
    }
}

#[test]
fn info_envs_and_openapi_describe_the_api() {
    let server = Server::start(&[]);
    let c = Client::new(&server);
    let (status, info) = c.get("/v1/info");
    assert_eq!(status, 200);
    assert_eq!(info["protocol"], "1");
    assert_eq!(info["envs"].as_array().unwrap().len(), env_ids().len());
    let (status, envs) = c.get("/v1/envs");
    assert_eq!(status, 200);
    assert_eq!(envs.as_array().unwrap().len(), env_ids().len());
    let (status, d) = c.get("/v1/envs/Sphere-Arm-v1");
    assert_eq!(status, 200);
    // Per-element finite bounds: s = O/R within 2 (max_range / R + 1) = 82, then the joint limits.
    let low = d["observation_space"]["low"].as_array().unwrap();
    assert_eq!(d["observation_space"]["shape"], json!([12]));
    assert_eq!(low[0].as_f64(), Some(-82.0));
    assert!((low[6].as_f64().unwrap() + std::f64::consts::PI).abs() < 1e-9);
    assert_eq!(
        d["action_space"]["high"][3].as_f64().unwrap(),
        std::f64::consts::FRAC_PI_2
    );
    assert_eq!(d["observation_elements"].as_array().unwrap().len(), 12);
    assert_eq!(d["action_elements"][0]["unit"], "m/s");
    assert_eq!(d["time_limit"]["seconds"], 20.0);
    assert_eq!(d["termination"].as_array().unwrap().len(), 5);
    let (status, api) = c.get("/v1/openapi.json");
    assert_eq!(status, 200);
    assert!(api["openapi"].as_str().unwrap().starts_with("3.1"));
    // OpenAPI requires a description on every response (client generators refuse it without).
    for (path, item) in api["paths"].as_object().unwrap() {
        for (method, op) in item.as_object().unwrap() {
            for (status, r) in op["responses"].as_object().unwrap() {
                let d = r["description"].as_str().unwrap_or_default();
                assert!(!d.is_empty(), "{method} {path} {status}: no description");
            }
        }
    }
    for path in [
        "/v1/sessions",
        "/v1/sessions/{session_id}/step",
        "/v1/sessions/{session_id}/frame",
        "/v1/envs/{env_id}",
    ] {
        assert!(api["paths"][path].is_object(), "{path} documented");
    }
    assert_eq!(c.get("/healthz").0, 200);
    let (status, _) = c.get("/docs");
    assert_eq!(status, 200);
}

/// GET /v1/envs/{id}'s `description` is the env crate's, and the fields clients read before it
/// existed keep their values, now taken from it.
#[test]
fn every_envs_description_over_http_is_the_env_crates() {
    let server = Server::start(&[]);
    let c = Client::new(&server);
    let (status, all) = c.get("/v1/envs");
    assert_eq!(status, 200);
    for (id, listed) in env_ids().iter().zip(all.as_array().unwrap()) {
        let (status, d) = c.get(&format!("/v1/envs/{id}"));
        assert_eq!(status, 200, "{id}: {d}");
        assert_eq!(&d, listed, "{id}: /v1/envs lists the same");
        let local = serde_json::to_value(Description::of(&Env::new(make_spec(id).unwrap()).unwrap())).unwrap();
        assert_eq!(d["description"], local, "{id}");
        assert_eq!(d["termination"], local["termination"], "{id}");
        assert_eq!(d["time_limit"], local["time_limit"], "{id}");
        assert_eq!(d["observation_elements"], local["observation"]["elements"], "{id}");
        assert_eq!(d["action_elements"], local["action"]["elements"], "{id}");
        assert_eq!(d["spec_hash"], local["spec_hash"], "{id}");
        let reward = if id.ends_with("-v1") {
            "negative_error_v1: r = -||e|| each step (e = s - s*, after the step); a failure that ends the \
             episode costs the steps it leaves, each at max(||e||, 1)"
        } else {
            "settle_v2: r = -||e|| + 1 if the true pose is in the settle tolerance after the step, else \
             -||e||; the step that completes the dwell also earns the steps it leaves, 1 each; a failure \
             that ends the episode costs the steps it leaves, each at max(||e||, 1)"
        };
        assert_eq!(d["reward"], reward, "{id}");
    }
}

/// Status and error code of a response, after checking that the body is a JSON error.
fn error(r: (u16, Value)) -> (u16, String) {
    let (status, body) = r;
    assert!(body["message"].is_string(), "{status}: {body}");
    (status, body["code"].as_str().unwrap().to_string())
}

#[test]
fn bad_requests_get_their_status_and_a_json_body_and_change_nothing() {
    let server = Server::start(&[]);
    let c = Client::new(&server);
    let sid = c.session("ThreePoints-Arm-v1");
    let step = format!("/v1/sessions/{sid}/step");
    let reset = format!("/v1/sessions/{sid}/reset");
    // Before reset: 409.
    assert_eq!(
        error(c.post(&step, &json!({ "action": [0, 0, 0, 0, 0, 0] }))),
        (409, "not_reset".into())
    );
    let mut env = Env::new(make_spec("ThreePoints-Arm-v1").unwrap()).unwrap();
    env.reset(Some(7), &ResetOptions::default()).unwrap();
    assert_eq!(c.post(&reset, &json!({ "seed": 7 })).0, 200);
    let cases: Vec<(u16, &str, Option<&str>, Vec<u8>)> = vec![
        (
            422,
            "bad_action",
            Some("application/json"),
            br#"{"action": [0, 0, 0]}"#.to_vec(),
        ),
        (
            422,
            "bad_action",
            Some("application/json"),
            br#"{"action": [0, 0, "nan", 0, 0, 0]}"#.to_vec(),
        ),
        (
            422,
            "bad_action",
            Some("application/json"),
            br#"{"action": [0, "-inf", 0, 0, 0, 0]}"#.to_vec(),
        ),
        (
            400,
            "invalid_body",
            Some("application/json"),
            br#"{"action": "fast"}"#.to_vec(),
        ),
        (
            400,
            "invalid_body",
            Some("application/json"),
            br#"{"actions": [0, 0, 0, 0, 0, 0]}"#.to_vec(),
        ),
        (
            400,
            "malformed_json",
            Some("application/json"),
            br#"{"action": [0, 0,"#.to_vec(),
        ),
        (
            400,
            "malformed_json",
            Some("application/json"),
            br#"{"action": [NaN, 0, 0, 0, 0, 0]}"#.to_vec(),
        ),
        (
            415,
            "unsupported_media_type",
            Some("text/plain"),
            br#"{"action": [0, 0, 0, 0, 0, 0]}"#.to_vec(),
        ),
        (
            415,
            "unsupported_media_type",
            None,
            br#"{"action": [0, 0, 0, 0, 0, 0]}"#.to_vec(),
        ),
        (413, "body_too_large", Some("application/json"), vec![b' '; 70 * 1024]),
    ];
    for (status, code, ct, body) in &cases {
        assert_eq!(
            error(c.post_raw(&step, *ct, body)),
            (*status, code.to_string()),
            "{}",
            String::from_utf8_lossy(&body[..body.len().min(60)])
        );
    }
    // A body that does not fit the schema is 400; one that fits but the env refuses, 422.
    let bad_resets = [
        (json!({ "seed": -1 }), 400),
        (json!({ "options": { "q": [0, 0] } }), 422),
        (
            json!({ "options": { "initial": { "t": [0, 0, 1], "tu": [0, 0, 0] } } }),
            422,
        ),
        (json!({ "options": { "warp": 1 } }), 400),
    ];
    for (b, status) in &bad_resets {
        assert_eq!(error(c.post(&reset, b)).0, *status, "{b}");
    }
    // Unknown env, session, route; a wrong method.
    assert_eq!(
        error(c.post("/v1/sessions", &json!({ "env_id": "Cube-Arm-v1" }))),
        (404, "unknown_env".into())
    );
    assert_eq!(error(c.get("/v1/envs/Cube-Arm-v1")), (404, "unknown_env".into()));
    assert_eq!(
        error(c.post(
            "/v1/sessions",
            &json!({ "env_id": "Sphere-Arm-v1", "config": { "max_steps": 0 } })
        )),
        (422, "bad_config".into())
    );
    assert_eq!(
        error(c.post(
            &format!("/v1/sessions/{}/step", "0".repeat(32)),
            &json!({ "action": [0, 0, 0, 0, 0, 0] })
        ))
        .0,
        404
    );
    assert_eq!(
        error(c.post("/v1/sessions/not-an-id/step", &json!({ "action": [0, 0, 0, 0, 0, 0] }))).0,
        404
    );
    assert_eq!(error(c.get("/v1/nothing")).0, 404);
    assert_eq!(error(c.delete("/v1/info")).0, 405);
    // Ids that are no id at all, and a repeated query parameter: JSON errors too.
    assert_eq!(error(c.get("/v1/sessions/%FF")), (404, "bad_path".into()));
    assert_eq!(error(c.get(&format!("/v1/sessions/+{}", "0".repeat(31)))).0, 404);
    assert_eq!(
        error(c.get("/v1/leaderboard?env_id=a&env_id=b")),
        (400, "invalid_query".into())
    );
    // Valid JSON that does not fit (serde_json calls null for an enum a syntax error): 400.
    assert_eq!(
        error(c.post(
            "/v1/batches",
            &json!({ "env_id": "Sphere-FreeCamera-v1", "n": 2, "autoreset_mode": null })
        )),
        (400, "invalid_body".into())
    );
    assert_eq!(
        error(c.post_raw(&step, Some("application/json; charset=utf-8"), b"{\"action\": null}")),
        (400, "invalid_body".into())
    );
    // A batch's id on a session's route deletes nothing and reads nothing.
    let (status, b) = c.post("/v1/batches", &json!({ "env_id": "Sphere-FreeCamera-v1", "n": 2 }));
    assert_eq!(status, 201, "{b}");
    let bid = b["batch_id"].as_str().unwrap();
    assert_eq!(
        error(c.delete(&format!("/v1/sessions/{bid}"))),
        (404, "unknown_session".into())
    );
    assert_eq!(
        error(c.get(&format!("/v1/sessions/{bid}"))),
        (404, "unknown_session".into())
    );
    assert_eq!(
        error(c.delete(&format!("/v1/batches/{sid}"))),
        (404, "unknown_batch".into())
    );
    assert_eq!(
        c.post(&format!("/v1/batches/{bid}/reset"), &json!({ "seed": 0 })).0,
        200
    );
    assert_eq!(c.delete(&format!("/v1/batches/{bid}")).0, 204);
    // Configs that would panic in the physics or give NaN observations: 422, and no session.
    let mut cylinder = make_spec("ThreePoints-Arm-v1").unwrap();
    let servoarena_env::scenario::PlantSpec::Arm(arm) = &mut cylinder.plant else {
        unreachable!("an arm env")
    };
    let urdf = servoarena_env::plant::arm::UR5E_URDF.replacen("length=\"", "length=\"-", 1);
    arm.urdf = servoarena_env::plant::arm::UrdfSource::Text(urdf);
    let plant = serde_json::to_value(&cylinder.plant).unwrap();
    let before = c.get("/v1/info").1["sessions"].clone();
    for (what, config) in [
        ("negative cylinder", json!({ "plant": plant })),
        ("huge noise", json!({ "pixel_noise": 1e200 })),
        (
            "zero focal",
            json!({ "camera": { "px": 0, "py": 600, "u0": 320, "v0": 240 } }),
        ),
    ] {
        let body = json!({ "env_id": "ThreePoints-Arm-v1", "config": config });
        assert_eq!(error(c.post("/v1/sessions", &body)).0, 422, "{what}");
    }
    assert_eq!(c.get("/v1/info").1["sessions"], before);
    assert_eq!(
        error(c.post(&reset, &json!({ "options": { "pixel_noise": 1e300 } }))).0,
        422
    );
    // None of it touched the episode: the next step is the one the in-process env takes.
    let v = [0.01, 0.0, -0.02, 0.0, 0.03, 0.0];
    let s = env.step(&v).unwrap();
    let (status, r) = c.post(&step, &json!({ "action": v }));
    assert_eq!(status, 200);
    assert_eq!(obs(&r), s.obs.vector());
    assert_eq!(r["info"]["state_hash"], hex(s.info.state_hash));
    assert_eq!(r["info"]["step"], 1);
    // Out of bounds is clipped and echoed, per the spec's policy; or refused under `reject`.
    let (_, r) = c.post(&step, &json!({ "action": [9, 0, 0, 0, 0, 0] }));
    assert_eq!(r["info"]["action_clipped"], true);
    let (status, created) = c.post(
        "/v1/sessions",
        &json!({ "env_id": "ThreePoints-Arm-v1", "config": { "out_of_bounds": "reject" } }),
    );
    assert_eq!(status, 201);
    assert_ne!(
        created["spec_hash"],
        json!(hex(make_spec("ThreePoints-Arm-v1").unwrap().hash()))
    );
    let strict = created["session_id"].as_str().unwrap();
    assert_eq!(
        c.post(&format!("/v1/sessions/{strict}/reset"), &json!({ "seed": 7 })).0,
        200
    );
    let refused = c.post(
        &format!("/v1/sessions/{strict}/step"),
        &json!({ "action": [9, 0, 0, 0, 0, 0] }),
    );
    assert_eq!(error(refused), (422, "bad_action".into()));
}

/// The sessions hold at most 8,192 envs together, a batch's members counted one by one: the
/// session cap alone would let 1,024 batches of 1,024 arms take ~60 GiB.
#[test]
fn batches_count_their_members_against_the_servers_envs() {
    // One client may hold all of them here (by default it holds a quarter: tests/limits.rs).
    let server = Server::start(&["--max-envs-per-client", "8192"]);
    let c = Client::new(&server);
    let batch = json!({ "env_id": "Sphere-FreeCamera-v1", "n": 1024 });
    let mut ids = Vec::new();
    for _ in 0..8 {
        let (status, b) = c.post("/v1/batches", &batch);
        assert_eq!(status, 201, "{b}");
        ids.push(b["batch_id"].as_str().unwrap().to_string());
    }
    assert_eq!(error(c.post("/v1/batches", &batch)), (429, "too_many_envs".into()));
    assert_eq!(
        error(c.post("/v1/sessions", &json!({ "env_id": "Sphere-FreeCamera-v1" }))).0,
        429
    );
    assert_eq!(c.delete(&format!("/v1/batches/{}", ids[0])).0, 204);
    c.session("Sphere-FreeCamera-v1");
}

#[test]
fn episode_end_ttl_cap_and_delete() {
    let server = Server::start(&[
        "--session-ttl",
        "0.6",
        "--max-sessions",
        "2",
        "--max-sessions-per-client",
        "2",
    ]);
    let c = Client::new(&server);
    // 409 after termination, until reset.
    let a = c.session("Sphere-FreeCamera-v1");
    let (status, _) = c.post(
        &format!("/v1/sessions/{a}/reset"),
        &json!({ "seed": 0, "options": { "initial": { "t": [0, 0, 0], "tu": [0, 0, 0] } } }),
    );
    assert_eq!(status, 200);
    let (_, r) = c.post(
        &format!("/v1/sessions/{a}/step"),
        &json!({ "action": [0, 0, 0, 0, 0, 0] }),
    );
    assert_eq!(
        (r["terminated"].as_bool(), r["info"]["reason"].as_str()),
        (Some(true), Some("success"))
    );
    assert_eq!(
        error(c.post(
            &format!("/v1/sessions/{a}/step"),
            &json!({ "action": [0, 0, 0, 0, 0, 0] })
        )),
        (409, "episode_over".into())
    );
    assert_eq!(c.get(&format!("/v1/sessions/{a}")).1["status"], "done");
    // The cap: a third session gets 429 with Retry-After.
    let b = c.session("Sphere-FreeCamera-v1");
    let (status, body) = c.post("/v1/sessions", &json!({ "env_id": "Sphere-FreeCamera-v1" }));
    assert_eq!((status, body["code"].as_str()), (429, Some("too_many_sessions")));
    // DELETE twice is fine; the deleted session answers 410, which frees a place.
    assert_eq!(c.delete(&format!("/v1/sessions/{b}")).0, 204);
    assert_eq!(c.delete(&format!("/v1/sessions/{b}")).0, 204);
    assert_eq!(
        error(c.get(&format!("/v1/sessions/{b}"))),
        (410, "session_deleted".into())
    );
    let d = c.session("Sphere-FreeCamera-v1");
    // Idle past the TTL: 410 with the reason, and the place is free again.
    let status = c.get(&format!("/v1/sessions/{d}"));
    assert_eq!(status.0, 200);
    assert!(status.1["expires_at"].as_f64().unwrap() > 1.7e9);
    std::thread::sleep(std::time::Duration::from_millis(1300));
    assert_eq!(
        error(c.get(&format!("/v1/sessions/{a}"))),
        (410, "session_expired".into())
    );
    assert_eq!(
        error(c.post(
            &format!("/v1/sessions/{d}/step"),
            &json!({ "action": [0, 0, 0, 0, 0, 0] })
        )),
        (410, "session_expired".into())
    );
    c.session("Sphere-FreeCamera-v1");
    c.session("Sphere-FreeCamera-v1");
}

#[test]
fn thirty_two_concurrent_clients_replay_exactly() {
    let server = Server::start(&[]);
    let ids = [
        "ThreePoints-FreeCamera-v1",
        "Sphere-Arm-v1",
        "SpecialSphere-ArmDynamic-v1",
        "FourPoints-Arm-v1",
    ];
    std::thread::scope(|scope| {
        for k in 0..32u64 {
            let server = &server;
            scope.spawn(move || {
                let id = ids[k as usize % ids.len()];
                let c = Client::new(server);
                let sid = c.session(id);
                let mut env = Env::new(make_spec(id).unwrap()).unwrap();
                let bounds = env.action_bounds();
                let mut rng = ChaCha8Rng::seed_from_u64(k);
                let mut seed = k * 1000;
                env.reset(Some(seed), &ResetOptions::default()).unwrap();
                assert_eq!(
                    c.post(&format!("/v1/sessions/{sid}/reset"), &json!({ "seed": seed })).0,
                    200
                );
                for n in 0..1000 {
                    let a: Vec<f64> = bounds.iter().map(|b| rng.random_range(-0.05..0.05) * b).collect();
                    let s = env.step(&a).unwrap();
                    let (status, r) = c.post(&format!("/v1/sessions/{sid}/step"), &json!({ "action": a }));
                    assert_eq!(status, 200, "client {k} step {n}: {r}");
                    assert_eq!(r["info"]["state_hash"], hex(s.info.state_hash), "client {k} step {n}");
                    if s.terminated || s.truncated {
                        seed += 1;
                        env.reset(Some(seed), &ResetOptions::default()).unwrap();
                        assert_eq!(
                            c.post(&format!("/v1/sessions/{sid}/reset"), &json!({ "seed": seed })).0,
                            200
                        );
                    }
                }
            });
        }
    });
}

#[test]
fn a_batch_steps_n_envs_like_n_sessions_with_each_autoreset_mode() {
    let server = Server::start(&[]);
    let c = Client::new(&server);
    let n = 16;
    for mode in ["next_step", "same_step", "disabled"] {
        let (status, b) = c.post(
            "/v1/batches",
            &json!({ "env_id": "Sphere-FreeCamera-v1", "n": n, "autoreset_mode": mode }),
        );
        assert_eq!(status, 201, "{b}");
        let bid = b["batch_id"].as_str().unwrap();
        let (status, r) = c.post(&format!("/v1/batches/{bid}/reset"), &json!({ "seed": 100 }));
        assert_eq!(status, 200, "{r}");
        // The reference: n in-process envs seeded 100 + i.
        let mut envs: Vec<Env> = (0..n)
            .map(|_| Env::new(make_spec("Sphere-FreeCamera-v1").unwrap()).unwrap())
            .collect();
        for (i, e) in envs.iter_mut().enumerate() {
            let (o, _) = e.reset(Some(100 + i as u64), &ResetOptions::default()).unwrap();
            assert_eq!(r["obs"][i].as_array().unwrap().len(), o.vector().len());
        }
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut ended = vec![false; n];
        let mut ends = 0;
        for t in 0..120 {
            // Large enough actions that members lose the target and end at different steps.
            let actions: Vec<Vec<f64>> = (0..n)
                .map(|_| (0..6).map(|_| rng.random_range(-0.3..0.3)).collect())
                .collect();
            if mode == "disabled" && ended.iter().any(|e| *e) {
                let mask: Vec<bool> = ended.clone();
                assert_eq!(
                    error(c.post(&format!("/v1/batches/{bid}/step"), &json!({ "actions": actions }))).0,
                    409
                );
                let (status, _) = c.post(&format!("/v1/batches/{bid}/reset"), &json!({ "mask": mask }));
                assert_eq!(status, 200);
                for i in 0..n {
                    if ended[i] {
                        envs[i].reset(None, &ResetOptions::default()).unwrap();
                        ended[i] = false;
                    }
                }
            }
            let (status, r) = c.post(&format!("/v1/batches/{bid}/step"), &json!({ "actions": actions }));
            assert_eq!(status, 200, "{mode} t {t}: {r}");
            for i in 0..n {
                let (obs, term, trunc, hash) = if mode == "next_step" && ended[i] {
                    let (o, info) = envs[i].reset(None, &ResetOptions::default()).unwrap();
                    (o.vector(), false, false, info.state_hash)
                } else {
                    let s = envs[i].step(&actions[i]).unwrap();
                    if mode == "same_step" && (s.terminated || s.truncated) {
                        assert_eq!(r["infos"][i]["final_info"]["state_hash"], hex(s.info.state_hash));
                        let (o, info) = envs[i].reset(None, &ResetOptions::default()).unwrap();
                        (o.vector(), s.terminated, s.truncated, info.state_hash)
                    } else {
                        (s.obs.vector(), s.terminated, s.truncated, s.info.state_hash)
                    }
                };
                let got: Vec<f32> = r["obs"][i]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap() as f32)
                    .collect();
                assert_eq!(got, obs, "{mode} t {t} member {i}");
                assert_eq!(r["infos"][i]["state_hash"], hex(hash), "{mode} t {t} member {i}");
                assert_eq!(
                    (r["terminated"][i].as_bool(), r["truncated"][i].as_bool()),
                    (Some(term), Some(trunc))
                );
                ended[i] = term || trunc;
                ends += ended[i] as usize;
            }
        }
        assert!(
            ends >= 3,
            "{mode}: episodes ended {ends} times, so the mode was exercised"
        );
        // Bad input to a batch changes nothing either.
        assert_eq!(
            error(c.post(
                &format!("/v1/batches/{bid}/step"),
                &json!({ "actions": [[0, 0, 0, 0, 0, 0]] })
            ))
            .0,
            422
        );
        assert_eq!(c.delete(&format!("/v1/batches/{bid}")).0, 204);
    }
    assert_eq!(
        error(c.post("/v1/batches", &json!({ "env_id": "Sphere-FreeCamera-v1", "n": 0 }))).0,
        422
    );
    assert_eq!(
        error(c.post("/v1/batches", &json!({ "env_id": "Sphere-FreeCamera-v1", "n": 5000 }))).0,
        422
    );
    // A 64-member batch of actions is over the single-session body limit but within the batch one.
    let (_, b) = c.post(
        "/v1/batches",
        &json!({ "env_id": "ThreePoints-FreeCamera-v1", "n": 64 }),
    );
    let bid = b["batch_id"].as_str().unwrap();
    c.post(&format!("/v1/batches/{bid}/reset"), &json!({ "seed": 0 }));
    let long = vec![vec![0.0012345678901234567f64; 6]; 64];
    let body = serde_json::to_vec(&json!({ "actions": long, "pad": " ".repeat(70 * 1024) })).unwrap();
    assert_eq!(
        error(c.post_raw(&format!("/v1/batches/{bid}/step"), Some("application/json"), &body)).0,
        400,
        "unknown field, not 413"
    );
}

#[test]
fn requests_carry_ids_and_sigterm_stops_the_server_cleanly() {
    let server = Server::start(&[]);
    let c = Client::new(&server);
    let a: u64 = c.header("/healthz", "x-request-id").unwrap().parse().unwrap();
    let b: u64 = c.header("/v1/info", "x-request-id").unwrap().parse().unwrap();
    assert!(b > a);
    let sid = c.session("Sphere-FreeCamera-v1");
    assert_eq!(
        c.post(&format!("/v1/sessions/{sid}/reset"), &json!({ "seed": 0 })).0,
        200
    );
    let status = server.terminate();
    assert!(status.success(), "exit status {status}");
}

/// Everything a raw connection receives until the server closes it (at most 10 s).
fn until_closed(s: &mut std::net::TcpStream) -> String {
    use std::io::Read;
    s.set_read_timeout(Some(std::time::Duration::from_secs(10))).unwrap();
    let mut out = Vec::new();
    s.read_to_end(&mut out).expect("the server closes the connection");
    String::from_utf8(out).unwrap()
}

fn raw(server: &Server, sent: &[u8]) -> std::net::TcpStream {
    use std::io::Write;
    let mut s = std::net::TcpStream::connect(server.base.trim_start_matches("http://")).unwrap();
    s.write_all(sent).unwrap();
    s
}

#[test]
fn connections_that_stall_are_closed_after_their_timeouts() {
    let server = Server::start(&["--idle-timeout", "0.5", "--request-timeout", "0.5"]);
    let mut half_head = raw(&server, b"GET /healthz HTTP/1.1\r\nHost: x\r\n");
    let mut idle = raw(&server, b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n");
    let head = "POST /v1/sessions HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: 40\r\n\r\n";
    let mut half_body = raw(&server, format!("{head}{{\"env_id\"").as_bytes());
    let mut nothing = raw(&server, b"");
    // While they stall, another client is served.
    let c = Client::new(&server);
    assert_eq!(c.get("/v1/info").0, 200);
    assert_eq!(until_closed(&mut half_head), "");
    assert_eq!(until_closed(&mut nothing), "");
    // An idle keep-alive connection gets its answer, then is closed.
    let answer = until_closed(&mut idle);
    assert!(answer.starts_with("HTTP/1.1 200"), "{answer}");
    let answer = until_closed(&mut half_body);
    assert!(answer.starts_with("HTTP/1.1 408"), "{answer}");
    assert!(answer.contains(r#""code":"body_timeout""#), "{answer}");
    // The half-sent creation made no session.
    assert_eq!(c.get("/v1/info").1["sessions"], 0);
}

#[test]
fn connections_past_the_limit_wait_while_every_one_is_busy() {
    use std::io::{ErrorKind, Read};
    let server = Server::start(&["--max-connections", "2", "--max-connections-per-client", "3"]);
    // Two requests whose bodies have not come: busy, so neither is closed to make room.
    let busy =
        b"POST /v1/sessions HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: 100\r\n\r\n";
    let held: Vec<_> = (0..2).map(|_| raw(&server, busy)).collect();
    std::thread::sleep(std::time::Duration::from_millis(100));
    let mut third = raw(
        &server,
        b"GET /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n",
    );
    third
        .set_read_timeout(Some(std::time::Duration::from_millis(300)))
        .unwrap();
    let err = third.read(&mut [0; 64]).expect_err("not answered while two are open");
    assert!(
        matches!(err.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut),
        "{err}"
    );
    drop(held);
    let answer = until_closed(&mut third);
    assert!(answer.starts_with("HTTP/1.1 200"), "{answer}");
}

#[test]
fn serve_flags_refuse_values_that_cannot_work() {
    let refused = |flag: String, why: &str| {
        let out = servoarena()
            .args(["serve", "--db", ":memory:", "--bind", "127.0.0.1:0"])
            .arg(&flag)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{flag}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(why), "{flag}: {err}");
    };
    for bad in ["0", "-1", "inf", "NaN", "1e10", "soon"] {
        for flag in [
            "--idle-timeout",
            "--request-timeout",
            "--session-ttl",
            "--max-session-age",
        ] {
            refused(format!("{flag}={bad}"), "expected a number of seconds in (0, 1e9]");
        }
    }
    refused("--max-connections=0".into(), "zero");
}

/// The JSON type of a value, numbers split as serde_json parses them (integer or float).
fn json_type(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "bool",
        Value::Number(n) if n.is_f64() => "float",
        Value::Number(_) => "integer",
        Value::String(_) => "string",
        Value::Array(_) => "array",
        Value::Object(_) => "object",
    }
}

/// `remote` has `local`'s keys, types and values at every depth; `at` names the place.
fn assert_same_json(at: &str, local: &Value, remote: &Value) {
    assert_eq!(json_type(local), json_type(remote), "{at}: {local} vs {remote}");
    match (local, remote) {
        (Value::Object(l), Value::Object(r)) => {
            let (lk, rk): (Vec<&String>, Vec<&String>) = (l.keys().collect(), r.keys().collect());
            assert_eq!(lk, rk, "{at}: keys");
            for (k, v) in l {
                assert_same_json(&format!("{at}.{k}"), v, &r[k]);
            }
        }
        (Value::Array(l), Value::Array(r)) => {
            assert_eq!(l.len(), r.len(), "{at}: length");
            for (i, (x, y)) in l.iter().zip(r).enumerate() {
                assert_same_json(&format!("{at}[{i}]"), x, y);
            }
        }
        _ => assert_eq!(local, remote, "{at}"),
    }
}

/// At every step of seeded episodes, the in-process `Info` as JSON and the HTTP step's `info` have
/// the same keys, types and values: the random actions reach every ending a free camera and an
/// arm can (clipped actions, a lost target, the time limit) and the law's success.
#[test]
fn the_info_of_every_step_is_the_same_in_process_and_over_http() {
    let server = Server::start(&[]);
    let c = Client::new(&server);
    let mut reasons = std::collections::BTreeSet::new();
    let mut clipped = false;
    for (id, seed) in [
        ("ThreePoints-FreeCamera-v1", 3),
        ("Sphere-Arm-v1", 5),
        ("SpecialSphere-ArmDynamic-v1", 8),
        ("FourPoints-Arm-v1", 13),
    ] {
        let sid = c.session(id);
        let mut env = Env::new(make_spec(id).unwrap()).unwrap();
        let bounds = env.action_bounds();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // Three episodes each: the law, small random twists, then twists past the bounds.
        for (episode, scale) in [0.0, 0.05, 1.5].into_iter().enumerate() {
            let seed = seed + episode as u64;
            let (mut obs, info) = env.reset(Some(seed), &ResetOptions::default()).unwrap();
            let (status, r) = c.post(&format!("/v1/sessions/{sid}/reset"), &json!({ "seed": seed }));
            assert_eq!(status, 200, "{id}: {r}");
            assert_same_json(
                &format!("{id} seed {seed} reset"),
                &serde_json::to_value(&info).unwrap(),
                &r["info"],
            );
            let mut law = LawController::default_for(env.spec().feature.clone());
            law.reset(&Task::of(&env, &bounds).unwrap()).unwrap();
            for k in 0.. {
                let action: Vec<f64> = if scale == 0.0 {
                    law.act(&obs).unwrap()
                } else {
                    bounds.iter().map(|b| scale * b * rng.random_range(-1.0..1.0)).collect()
                };
                let s = env.step(&action).unwrap();
                let (status, r) = c.post(&format!("/v1/sessions/{sid}/step"), &json!({ "action": action }));
                assert_eq!(status, 200, "{id}: {r}");
                let local = serde_json::to_value(&s.info).unwrap();
                assert_same_json(&format!("{id} seed {seed} step {k}"), &local, &r["info"]);
                clipped |= s.info.action_clipped;
                obs = s.obs;
                if s.terminated || s.truncated {
                    reasons.insert(local["reason"].as_str().unwrap().to_string());
                    break;
                }
            }
        }
        assert_eq!(c.delete(&format!("/v1/sessions/{sid}")).0, 204);
    }
    assert!(clipped, "some action was clipped");
    for reason in ["success", "target_lost"] {
        assert!(reasons.contains(reason), "{reason} reached: {reasons:?}");
    }
}
