//! What a hostile or careless client meets, end to end against the real binary: capacities that
//! one kind of client cannot take from another, connections that cannot hold the cap, refusals
//! that come at once and say how the connection goes on, and an OpenAPI document that states
//! every limit the server enforces.

use serde_json::{Value, json};
use servoarena_tests::{Client, Server, bearer, temp_db};
use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

/// Status and error code of a response, after checking that the body is a JSON error.
fn error(r: (u16, Value)) -> (u16, String) {
    let (status, body) = r;
    assert!(body["message"].is_string(), "{status}: {body}");
    (status, body["code"].as_str().unwrap().to_string())
}

fn evaluation() -> Value {
    json!({ "env_id": "Sphere-FreeCamera-v1", "controller_name": "limits", "episodes": 1 })
}

#[test]
fn anonymous_sessions_cannot_take_the_scored_evaluations_places() {
    let db = temp_db("limits-capacity");
    let auth = bearer(&db, "limits");
    let server = Server::start(&[
        "--db",
        db.to_str().unwrap(),
        "--max-sessions",
        "3",
        "--max-sessions-per-client",
        "3",
        "--max-evaluations",
        "1",
    ]);
    let c = Client::new(&server);
    for _ in 0..3 {
        c.session("Sphere-FreeCamera-v1");
    }
    let anonymous = json!({ "env_id": "Sphere-FreeCamera-v1" });
    assert_eq!(
        error(c.post("/v1/sessions", &anonymous)),
        (429, "too_many_sessions".into())
    );
    let batch = json!({ "env_id": "Sphere-FreeCamera-v1", "n": 2 });
    assert_eq!(error(c.post("/v1/batches", &batch)), (429, "too_many_sessions".into()));
    // The anonymous capacity is full; a token's evaluation still gets its place...
    let (status, created) = c.post_auth("/v1/evaluations", Some(&auth), &evaluation());
    assert_eq!(status, 201, "{created}");
    // ...from a capacity of its own, which is bounded too.
    assert_eq!(
        error(c.post_auth("/v1/evaluations", Some(&auth), &evaluation())),
        (429, "too_many_evaluations".into())
    );
    let info = c.get("/v1/info").1;
    assert_eq!(
        (&info["sessions"], &info["batches"], &info["evaluations"]),
        (&json!(3), &json!(0), &json!(1))
    );
}

#[test]
fn one_client_address_gets_a_share_of_the_sessions() {
    // The default share is a quarter of --max-sessions: 2 of 8.
    let server = Server::start(&["--max-sessions", "8"]);
    let c = Client::new(&server);
    let a = c.session("Sphere-FreeCamera-v1");
    let (status, b) = c.post("/v1/batches", &json!({ "env_id": "Sphere-FreeCamera-v1", "n": 3 }));
    assert_eq!(status, 201, "{b}");
    let r = c.post("/v1/sessions", &json!({ "env_id": "Sphere-FreeCamera-v1" }));
    assert_eq!(r.0, 429);
    assert_eq!(r.1["code"], "too_many_client_sessions", "{}", r.1);
    // Its own deletions give it its places back.
    assert_eq!(c.delete(&format!("/v1/sessions/{a}")).0, 204);
    c.session("Sphere-FreeCamera-v1");
    let info = c.get("/v1/info").1;
    assert_eq!(
        (&info["sessions"], &info["batches"], &info["evaluations"]),
        (&json!(1), &json!(1), &json!(0))
    );
    // The envs are shared out too: a quarter of the server's 8,192.
    let server = Server::start(&["--max-sessions-per-client", "8"]);
    let c = Client::new(&server);
    for _ in 0..2 {
        let (status, b) = c.post("/v1/batches", &json!({ "env_id": "Sphere-FreeCamera-v1", "n": 1024 }));
        assert_eq!(status, 201, "{b}");
    }
    assert_eq!(
        error(c.post("/v1/sessions", &json!({ "env_id": "Sphere-FreeCamera-v1" }))),
        (429, "too_many_client_envs".into())
    );
}

fn raw(server: &Server, sent: &[u8]) -> TcpStream {
    let mut s = TcpStream::connect(server.base.trim_start_matches("http://")).unwrap();
    s.write_all(sent).unwrap();
    s
}

/// The answer's head and body, read until the server closes (at most `within`).
fn answer(s: &mut TcpStream, within: Duration) -> String {
    s.set_read_timeout(Some(within)).unwrap();
    let mut out = Vec::new();
    s.read_to_end(&mut out).expect("the server answers and closes");
    String::from_utf8(out).unwrap()
}

/// One answer on a keep-alive connection: its head and `Content-Length` bytes of body.
fn one_answer(s: &mut TcpStream) -> String {
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let mut got = Vec::new();
    let mut byte = [0; 1];
    while !got.ends_with(b"\r\n\r\n") {
        s.read_exact(&mut byte).unwrap();
        got.push(byte[0]);
    }
    let head = String::from_utf8(got).unwrap().to_ascii_lowercase();
    let length: usize = head
        .lines()
        .find_map(|l| l.strip_prefix("content-length:"))
        .map_or(0, |v| v.trim().parse().unwrap());
    let mut body = vec![0; length];
    s.read_exact(&mut body).unwrap();
    head + &String::from_utf8(body).unwrap()
}

/// A connection to the server from the loopback address 127.0.0.`last` (Linux routes all of
/// 127/8 to the loopback device), so that one test can be two client addresses.
fn from(server: &Server, last: u8) -> TcpStream {
    use socket2::{Domain, Socket, Type};
    let to: std::net::SocketAddr = server.base.trim_start_matches("http://").parse().unwrap();
    let s = Socket::new(Domain::IPV4, Type::STREAM, None).unwrap();
    s.bind(&std::net::SocketAddr::from(([127, 0, 0, last], 0)).into())
        .unwrap();
    s.connect(&to.into()).unwrap();
    s.into()
}

/// GET /healthz on `s`; the answer and how long it took.
fn healthz(s: &mut TcpStream) -> (String, Duration) {
    let start = Instant::now();
    s.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
    let answer = one_answer(s);
    (answer, start.elapsed())
}

/// `k` keep-alive connections from 127.0.0.`last`, each served once (open, and idle now).
fn hold(server: &Server, last: u8, k: usize) -> Vec<TcpStream> {
    let mut held: Vec<TcpStream> = (0..k).map(|_| from(server, last)).collect();
    for s in &mut held {
        assert!(healthz(s).0.starts_with("http/1.1 200"));
    }
    held
}

/// What a client under its share may wait while another holds the cap: far below the idle
/// timeout (30 s here) that would otherwise free a place, with room for a loaded machine.
const SERVED_WITHIN: Duration = Duration::from_secs(2);

#[test]
fn one_address_over_its_connection_share_is_refused_and_delays_no_other() {
    let server = Server::start(&[
        "--max-connections",
        "32",
        "--max-connections-per-client",
        "8",
        "--idle-timeout",
        "30",
    ]);
    // 127.0.0.1 holds its share of keep-alive connections.
    let mut held = hold(&server, 1, 8);
    // Its next one is answered at once with a clear refusal, and closed.
    let mut over = from(&server, 1);
    over.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
    let refusal = answer(&mut over, Duration::from_secs(10)).to_ascii_lowercase();
    assert!(refusal.starts_with("http/1.1 429"), "{refusal}");
    assert!(
        refusal.contains("connection: close") && refusal.contains("retry-after"),
        "{refusal}"
    );
    assert!(refusal.contains("\"too_many_connections\""), "{refusal}");
    // Another address is served as usual meanwhile.
    let (ok, took) = healthz(&mut from(&server, 2));
    assert!(ok.starts_with("http/1.1 200") && took < SERVED_WITHIN, "{took:?}: {ok}");
    // The holder's connections still work, and closing one gives its address a place back.
    assert!(healthz(&mut held[0]).0.starts_with("http/1.1 200"));
    drop(held.pop());
    // Polled: the server sees the close when it next reads that connection.
    let again = (0..250).any(|_| {
        std::thread::sleep(Duration::from_millis(20));
        healthz(&mut from(&server, 1)).0.starts_with("http/1.1 200")
    });
    assert!(again, "a closed connection frees its place");
}

#[test]
fn at_the_connection_cap_the_one_idle_longest_makes_room() {
    let server = Server::start(&[
        "--max-connections",
        "8",
        "--max-connections-per-client",
        "8",
        "--idle-timeout",
        "30",
    ]);
    let mut held = hold(&server, 1, 8);
    // held[1..] were used last: held[0] is idle longest.
    for s in &mut held[1..] {
        healthz(s);
    }
    let (ok, took) = healthz(&mut from(&server, 2));
    assert!(ok.starts_with("http/1.1 200") && took < SERVED_WITHIN, "{took:?}: {ok}");
    // The idlest was closed: it reads the end of the stream.
    held[0].set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    assert_eq!(held[0].read(&mut [0; 1]).unwrap(), 0, "the idlest connection is closed");
    // A flood of connections that send half a request head gives way too, one by one.
    let flood: Vec<_> = (0..20)
        .map(|_| {
            let mut s = from(&server, 3);
            s.write_all(b"GET /healthz HTTP/1.1\r\n").unwrap();
            s
        })
        .collect();
    let c = Client::new(&server);
    let start = Instant::now();
    assert_eq!(c.get("/healthz").0, 200);
    assert!(
        start.elapsed() < SERVED_WITHIN,
        "a new client waited {:?}",
        start.elapsed()
    );
    drop(flood);
}

#[test]
fn a_refusal_that_leaves_the_body_unread_says_the_connection_closes() {
    let server = Server::start(&[]);
    let body = r#"{"env_id": "Sphere-FreeCamera-v1"}"#;
    // Read to its end: the connection stays open for the next request.
    let echo = r#"{"action": [0, 0, 0, 0, 0, 0]}"#;
    let mut s = raw(
        &server,
        format!(
            "POST /v1/echo HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{echo}",
            echo.len()
        )
        .as_bytes(),
    );
    let first = one_answer(&mut s);
    assert!(first.starts_with("http/1.1 200"), "{first}");
    assert!(!first.contains("connection: close"), "{first}");
    // Refused before the body is read (its type, a route that takes none): `Connection: close`,
    // and the server does close.
    for (head, status) in [
        ("POST /v1/sessions HTTP/1.1\r\nContent-Type: text/plain", "415"),
        ("POST /v1/nowhere HTTP/1.1\r\nContent-Type: application/json", "404"),
        ("DELETE /v1/info HTTP/1.1\r\nContent-Type: application/json", "405"),
    ] {
        let mut s = raw(
            &server,
            format!("{head}\r\nHost: x\r\nContent-Length: {}\r\n\r\n{body}", body.len()).as_bytes(),
        );
        let got = answer(&mut s, Duration::from_secs(5)).to_ascii_lowercase();
        assert!(got.starts_with(&format!("http/1.1 {status}")), "{got}");
        assert!(got.contains("connection: close"), "{head}: {got}");
    }
}

#[test]
fn a_body_declared_over_the_limit_is_refused_at_once() {
    let server = Server::start(&[]);
    let mut s = raw(
        &server,
        b"POST /v1/sessions HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: 10000000000\r\n\r\n",
    );
    let start = Instant::now();
    let got = answer(&mut s, Duration::from_secs(10));
    assert!(
        start.elapsed() < Duration::from_secs(3),
        "answered after {:?}",
        start.elapsed()
    );
    assert!(got.starts_with("HTTP/1.1 413"), "{got}");
    assert!(got.contains(r#""code":"body_too_large""#), "{got}");
    // The batch routes' own, larger limit is the one they check.
    let c = Client::new(&server);
    let big = vec![b' '; 100 * 1024];
    let (status, _) = c.post_raw("/v1/batches", Some("application/json"), &big);
    assert_eq!(status, 400, "under the batch limit: read, and not JSON");
    assert_eq!(
        error(c.post_raw("/v1/sessions", Some("application/json"), &big)),
        (413, "body_too_large".into())
    );
}

#[test]
fn deleted_envs_give_their_memory_back_to_the_os() {
    let server = Server::start(&["--max-envs-per-client", "8192"]);
    let c = Client::new(&server);
    let base = server.rss_kib();
    let mut ids = Vec::new();
    for _ in 0..2 {
        let (status, b) = c.post(
            "/v1/batches",
            &json!({ "env_id": "SpecialSphere-ArmDynamic-v1", "n": 1024 }),
        );
        assert_eq!(status, 201, "{b}");
        let id = b["batch_id"].as_str().unwrap().to_string();
        // An env builds its world at its first reset.
        let (status, r) = c.post(&format!("/v1/batches/{id}/reset"), &json!({ "seed": 0 }));
        assert_eq!(status, 200, "{r}");
        ids.push(id);
    }
    let full = server.rss_kib();
    for id in &ids {
        assert_eq!(c.delete(&format!("/v1/batches/{id}")).0, 204);
    }
    // The reaper hands freed memory back within its 0.5 s tick: polled, with margin for a
    // loaded machine, rather than one fixed wait.
    let held = full.saturating_sub(base);
    assert!(held > 50 * 1024, "2,048 arms took only {held} KiB");
    let start = Instant::now();
    let mut after = server.rss_kib();
    while after.saturating_sub(base) >= held / 4 && start.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(100));
        after = server.rss_kib();
    }
    assert!(
        after.saturating_sub(base) < held / 4,
        "resident {base} KiB, {full} KiB with 2,048 arms, {after} KiB after deleting them"
    );
}

#[test]
fn the_openapi_document_states_every_limit_the_server_enforces() {
    let server = Server::start(&[]);
    let c = Client::new(&server);
    let doc = c.get("/v1/openapi.json").1;
    let schema = |name: &str| doc["components"]["schemas"][name].clone();
    let u64_max = json!(u64::MAX);
    for (name, field) in [
        ("ResetRequest", "seed"),
        ("BatchReset", "seed"),
        ("EvaluationReset", "seed"),
    ] {
        let seed = &schema(name)["properties"][field];
        assert_eq!(seed["format"], "uint64", "{name}.{field}: {seed}");
        assert_eq!(
            (&seed["minimum"], &seed["maximum"]),
            (&json!(0), &u64_max),
            "{name}.{field}"
        );
    }
    assert_eq!(schema("Seed")["maximum"], u64_max);
    let n = &schema("CreateBatch")["properties"]["n"];
    assert_eq!((&n["minimum"], &n["maximum"]), (&json!(1), &json!(1024)));
    let e = schema("CreateEvaluation")["properties"].clone();
    assert_eq!(
        (&e["episodes"]["minimum"], &e["episodes"]["maximum"]),
        (&json!(1), &json!(100))
    );
    let name = &e["controller_name"];
    assert_eq!((&name["minLength"], &name["maxLength"]), (&json!(1), &json!(80)));
    for (s, field) in [("StepRequest", "action"), ("EvaluationStepRequest", "action")] {
        let a = &schema(s)["properties"][field];
        assert_eq!((&a["minItems"], &a["maxItems"]), (&json!(1), &json!(12)), "{s}");
    }
    assert_eq!(schema("BatchStep")["properties"]["actions"]["maxItems"], 1024);
    let reset = schema("BatchReset")["properties"].clone();
    assert_eq!(
        (&reset["mask"]["maxItems"], &reset["seeds"]["maxItems"]),
        (&json!(1024), &json!(1024))
    );
    // What can be null says so: an evaluation's status before any episode ended.
    let status = schema("EvaluationStatus")["properties"].clone();
    for field in ["running", "run_id"] {
        assert!(
            status[field]["type"].as_array().unwrap().contains(&json!("null")),
            "{field}"
        );
    }
    let aggregate = schema("Aggregate")["properties"].clone();
    for field in ["success_rate", "mean_path_length", "mean_final_feature_error"] {
        assert!(
            aggregate[field]["type"].as_array().unwrap().contains(&json!("null")),
            "{field}: {}",
            aggregate[field]
        );
    }
    // And the server enforces what the document says, at the bounds.
    let sid = c.session("Sphere-FreeCamera-v1");
    let reset = format!("/v1/sessions/{sid}/reset");
    assert_eq!(c.post(&reset, &json!({ "seed": u64::MAX })).0, 200);
    let past = br#"{"seed": 18446744073709551616}"#;
    assert_eq!(
        error(c.post_raw(&reset, Some("application/json"), past)),
        (400, "invalid_body".into())
    );
    for n in [0, 1025] {
        let b = json!({ "env_id": "Sphere-FreeCamera-v1", "n": n });
        assert_eq!(error(c.post("/v1/batches", &b)), (422, "bad_batch".into()), "n = {n}");
    }
}

#[test]
fn bodies_in_another_charset_or_of_another_shape_are_refused_with_a_code() {
    let server = Server::start(&[]);
    let c = Client::new(&server);
    let body = br#"{"env_id": "Sphere-FreeCamera-v1"}"#;
    for charset in ["utf-16", "latin1", "\"utf-32\""] {
        let ct = format!("application/json; charset={charset}");
        let r = c.post_raw("/v1/sessions", Some(&ct), body);
        assert_eq!(error(r), (415, "unsupported_charset".into()), "{charset}");
    }
    for ct in [
        "application/json; charset=utf-8",
        "application/json; charset=\"UTF-8\"",
        "application/json",
    ] {
        assert_eq!(c.post_raw("/v1/sessions", Some(ct), body).0, 201, "{ct}");
    }
    // A JSON array where the schema says object: 400, like any body that does not fit.
    let array = br#"[{"env_id": "Sphere-FreeCamera-v1"}]"#;
    assert_eq!(
        error(c.post_raw("/v1/sessions", Some("application/json"), array)),
        (400, "invalid_body".into())
    );
    assert_eq!(
        error(c.post_raw("/v1/echo", Some("application/json"), b"[[0, 0, 0, 0, 0, 0]]")),
        (400, "invalid_body".into())
    );
    // Reset options nested as an array (serde would read their fields from it) likewise, on a
    // session and on a batch.
    let sid = c.session("Sphere-FreeCamera-v1");
    let r = c.post(
        &format!("/v1/sessions/{sid}/reset"),
        &json!({ "options": [null], "seed": 0 }),
    );
    assert_eq!(error(r), (400, "invalid_body".into()));
    let (_, b) = c.post("/v1/batches", &json!({ "env_id": "Sphere-FreeCamera-v1", "n": 2 }));
    let r = c.post(
        &format!("/v1/batches/{}/reset", b["batch_id"].as_str().unwrap()),
        &json!({ "options": [null] }),
    );
    assert_eq!(error(r), (400, "invalid_body".into()));
    // The echo takes what a step takes, as its schema says: 1 to 12 numbers.
    for n in [0, 13] {
        let r = c.post("/v1/echo", &json!({ "action": vec![0.0; n] }));
        assert_eq!(error(r), (422, "bad_action".into()), "{n}");
    }
    // A deleted batch says it is a batch that is gone.
    let (_, b) = c.post("/v1/batches", &json!({ "env_id": "Sphere-FreeCamera-v1", "n": 2 }));
    let bid = b["batch_id"].as_str().unwrap();
    assert_eq!(c.delete(&format!("/v1/batches/{bid}")).0, 204);
    assert_eq!(
        error(c.post(&format!("/v1/batches/{bid}/reset"), &json!({}))),
        (410, "batch_deleted".into())
    );
}

/// A config whose numbers are each in range but whose draw overflows (an initial translation of
/// 1e308 m) is refused with a code, at its creation or its reset, never a 500 (`Client` fails
/// the test on any 5xx); a batch likewise.
#[test]
fn a_config_whose_draw_would_overflow_is_refused_not_a_500() {
    let server = Server::start(&[]);
    let c = Client::new(&server);
    let config = json!({ "initial": { "translation": [1e308, 0, 0], "rotation": 0 } });
    let session = json!({ "env_id": "ThreePoints-FreeCamera-v1", "config": config });
    let (status, created) = c.post("/v1/sessions", &session);
    if status == 201 {
        let id = created["session_id"].as_str().unwrap();
        assert_eq!(error(c.post(&format!("/v1/sessions/{id}/reset"), &json!({}))).0, 422);
    } else {
        assert_eq!(error((status, created)).0, 422);
    }
    let batch = json!({ "env_id": "ThreePoints-FreeCamera-v1", "n": 2, "config": config });
    let (status, created) = c.post("/v1/batches", &batch);
    if status == 201 {
        let id = created["batch_id"].as_str().unwrap();
        assert_eq!(error(c.post(&format!("/v1/batches/{id}/reset"), &json!({}))).0, 422);
    } else {
        assert_eq!(error((status, created)).0, 422);
    }
}

/// JSON Schema's `integer` (what the document says of `n`, `episodes`, `seed` and `seeds`) takes `961.0`
/// as well as `961`; the server reads them alike, and still refuses a fraction or a negative.
#[test]
fn integers_written_with_a_zero_fraction_are_integers() {
    let server = Server::start(&[]);
    let c = Client::new(&server);
    let (status, b) = c.post("/v1/batches", &json!({ "env_id": "Sphere-FreeCamera-v1", "n": 2.0 }));
    assert_eq!((status, &b["n"]), (201, &json!(2)), "{b}");
    let bid = b["batch_id"].as_str().unwrap();
    let (status, by_float) = c.post(&format!("/v1/batches/{bid}/reset"), &json!({ "seed": 7.0 }));
    assert_eq!(status, 200, "{by_float}");
    let (_, by_int) = c.post(&format!("/v1/batches/{bid}/reset"), &json!({ "seed": 7 }));
    assert_eq!(by_float["obs"], by_int["obs"]);
    // ... and so does each of a list of seeds.
    let (status, list) = c.post(&format!("/v1/batches/{bid}/reset"), &json!({ "seeds": [7.0, 8.0] }));
    assert_eq!(status, 200, "{list}");
    assert_eq!(list["obs"], by_int["obs"]);
    let fraction = json!({ "seeds": [7, 8.5] });
    assert_eq!(
        error(c.post(&format!("/v1/batches/{bid}/reset"), &fraction)),
        (400, "invalid_body".into())
    );
    let sid = c.session("Sphere-FreeCamera-v1");
    let reset = format!("/v1/sessions/{sid}/reset");
    let (status, float_seed) = c.post(&reset, &json!({ "seed": 1e3 }));
    assert_eq!(status, 200, "{float_seed}");
    assert_eq!(float_seed["obs"], c.post(&reset, &json!({ "seed": 1000 })).1["obs"]);
    for bad in [
        json!({ "seed": 0.5 }),
        json!({ "seed": -1 }),
        json!({ "seed": -1.0 }),
        json!({ "seed": "1" }),
    ] {
        assert_eq!(error(c.post(&reset, &bad)), (400, "invalid_body".into()), "{bad}");
    }
    let n = json!({ "env_id": "Sphere-FreeCamera-v1", "n": 2.5 });
    assert_eq!(error(c.post("/v1/batches", &n)), (400, "invalid_body".into()));
}
