//! What the end-to-end tests share: the real `servoarena` binary (built by cargo if need be), a
//! `servoarena serve` of it on a loopback port, and a small blocking JSON client.

use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::OnceLock;

/// An answer as ureq gives it.
type Response = ureq::http::Response<ureq::Body>;

/// The `servoarena` binary under test: `SERVOARENA_BIN` if set, else the one cargo builds from
/// this workspace in this test's profile. Cargo is asked each time a test binary starts (a
/// no-op when `cargo test --workspace` has just built it), so that a test never runs a stale
/// binary: a test crate cannot depend on another package's binary.
pub fn binary() -> &'static Path {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| match std::env::var_os("SERVOARENA_BIN") {
        Some(path) => PathBuf::from(path),
        None => build_binary(),
    })
}

/// `servoarena <args>`, not yet run.
pub fn servoarena() -> Command {
    Command::new(binary())
}

/// The workspace's root (configs, docs).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A fresh database path, `servoarena.db` in its own empty folder under the temp dir (one per
/// `name` and test process).
pub fn temp_db(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("servoarena-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("servoarena.db")
}

/// `servoarena <args> --db <db>`: its stdout, after checking it succeeded.
pub fn cli(db: &Path, args: &[&str]) -> String {
    let out = servoarena().args(args).arg("--db").arg(db).output().unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// A new token named `name` in `db`, as `token create` prints it.
pub fn token(db: &Path, name: &str) -> String {
    let v: Value = serde_json::from_str(&cli(db, &["token", "create", "--name", name])).unwrap();
    v["token"].as_str().unwrap().to_string()
}

/// `Bearer <token>` of a new token.
pub fn bearer(db: &Path, name: &str) -> String {
    format!("Bearer {}", token(db, name))
}

fn build_binary() -> PathBuf {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let mut build = Command::new(cargo);
    build
        .args(["build", "--package", "servoarena-server", "--bin", "servoarena"])
        .args(["--message-format", "json-render-diagnostics", "--manifest-path"])
        .arg(root().join("Cargo.toml"));
    if !cfg!(debug_assertions) {
        build.arg("--release");
    }
    let out = build.output().expect("cargo runs");
    assert!(
        out.status.success(),
        "cargo could not build servoarena:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .filter(|m| m["reason"] == "compiler-artifact" && m["target"]["name"] == "servoarena")
        .find_map(|m| m["executable"].as_str().map(PathBuf::from))
        .expect("cargo names the servoarena executable")
}

pub struct Server {
    child: Child,
    pub base: String,
}

impl Server {
    /// Starts the binary on a free port with extra `serve` flags (an in-memory leaderboard
    /// database unless they name one).
    pub fn start(flags: &[&str]) -> Self {
        Self::start_logging(flags, None)
    }

    /// `start`, with the server's log (stderr, at `RUST_LOG=info`) written to `log`.
    pub fn start_logged(flags: &[&str], log: &Path) -> Self {
        Self::start_logging(flags, Some(log))
    }

    fn start_logging(flags: &[&str], log: Option<&Path>) -> Self {
        let db: &[&str] = if flags.contains(&"--db") {
            &[]
        } else {
            &["--db", ":memory:"]
        };
        let mut child = servoarena()
            .args(["serve", "--bind", "127.0.0.1:0"])
            .args(db)
            .args(flags)
            .env("RUST_LOG", if log.is_some() { "info" } else { "warn" })
            .stdout(Stdio::piped())
            .stderr(match log {
                Some(path) => Stdio::from(std::fs::File::create(path).expect("the log file opens")),
                None => Stdio::null(),
            })
            .spawn()
            .expect("the binary starts");
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let base = line
            .trim()
            .rsplit(' ')
            .next()
            .expect("it prints its address")
            .to_string();
        assert!(base.starts_with("http://127.0.0.1:"), "{line}");
        Self { child, base }
    }
}

impl Server {
    /// The server's resident memory (KiB), from /proc (Linux).
    pub fn rss_kib(&self) -> u64 {
        let status = std::fs::read_to_string(format!("/proc/{}/status", self.child.id())).unwrap();
        status
            .lines()
            .find_map(|l| l.strip_prefix("VmRSS:"))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
            .expect("VmRSS in /proc/PID/status")
    }

    /// Sends SIGTERM and waits for the exit status.
    pub fn terminate(mut self) -> std::process::ExitStatus {
        Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status()
            .unwrap();
        let start = std::time::Instant::now();
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                return status;
            }
            assert!(
                start.elapsed().as_secs() < 10,
                "the server stops within 10 s of SIGTERM"
            );
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.child.kill().ok();
        self.child.wait().ok();
    }
}

pub struct Client {
    agent: ureq::Agent,
    base: String,
    /// Sent as `Authorization` on every request (`with_auth`).
    auth: Option<String>,
}

impl Client {
    pub fn new(server: &Server) -> Self {
        let config = ureq::Agent::config_builder().http_status_as_error(false).build();
        Self {
            agent: config.into(),
            base: server.base.clone(),
            auth: None,
        }
    }

    /// A client that sends `Authorization: <auth>` on every request (an evaluation's routes
    /// need the token that started it).
    pub fn with_auth(server: &Server, auth: &str) -> Self {
        Self {
            auth: Some(auth.to_string()),
            ..Self::new(server)
        }
    }

    fn authorized<B>(&self, r: ureq::RequestBuilder<B>) -> ureq::RequestBuilder<B> {
        match &self.auth {
            Some(a) => r.header("authorization", a),
            None => r,
        }
    }

    /// Sends an idempotent request built by `make`, again on another connection where the one
    /// taken from the pool turns out closed by the server (a keep-alive connection idle past the
    /// server's timeout while the test waited elsewhere), as HTTP clients do.
    fn idempotent(make: impl Fn() -> Result<Response, ureq::Error>) -> Response {
        use std::io::ErrorKind::*;
        for _ in 0..4 {
            match make() {
                Err(ureq::Error::Io(e))
                    if matches!(
                        e.kind(),
                        ConnectionReset | ConnectionAborted | BrokenPipe | UnexpectedEof
                    ) => {}
                r => return r.unwrap(),
            }
        }
        make().unwrap()
    }

    /// The status and JSON body of an answer. No request a test sends may make the server fail:
    /// any 5xx fails the test here (a test that expects one reads the raw answer instead).
    fn read(mut r: ureq::http::Response<ureq::Body>) -> (u16, Value) {
        let status = r.status().as_u16();
        let text = r.body_mut().read_to_string().unwrap();
        assert!(status < 500, "the server failed with {status}: {text}");
        let body = if text.is_empty() {
            Value::Null
        } else {
            serde_json::from_str(&text).unwrap_or(Value::String(text))
        };
        (status, body)
    }

    /// A response header of a GET.
    pub fn header(&self, path: &str, name: &str) -> Option<String> {
        let r = Self::idempotent(|| self.authorized(self.agent.get(format!("{}{path}", self.base))).call());
        assert!(r.status().as_u16() < 500, "the server failed with {}", r.status());
        r.headers().get(name).map(|v| v.to_str().unwrap().to_string())
    }

    pub fn get(&self, path: &str) -> (u16, Value) {
        Self::read(Self::idempotent(|| {
            self.authorized(self.agent.get(format!("{}{path}", self.base))).call()
        }))
    }

    pub fn delete(&self, path: &str) -> (u16, Value) {
        Self::read(Self::idempotent(|| {
            self.authorized(self.agent.delete(format!("{}{path}", self.base)))
                .call()
        }))
    }

    pub fn post(&self, path: &str, body: &Value) -> (u16, Value) {
        Self::read(
            self.authorized(self.agent.post(format!("{}{path}", self.base)))
                .send_json(body)
                .unwrap(),
        )
    }

    /// A POST with `Authorization: <auth>` (None: no header), whatever `with_auth` said.
    pub fn post_auth(&self, path: &str, auth: Option<&str>, body: &Value) -> (u16, Value) {
        let (status, body, _) = self.post_auth_header(path, auth, body, "retry-after");
        (status, body)
    }

    /// `post_auth`, and the answer's header `name`.
    pub fn post_auth_header(
        &self,
        path: &str,
        auth: Option<&str>,
        body: &Value,
        name: &str,
    ) -> (u16, Value, Option<String>) {
        let mut r = self.agent.post(format!("{}{path}", self.base));
        if let Some(a) = auth {
            r = r.header("authorization", a);
        }
        let r = r.send_json(body).unwrap();
        let header = r.headers().get(name).map(|v| v.to_str().unwrap().to_string());
        let (status, body) = Self::read(r);
        (status, body, header)
    }

    /// A GET or DELETE with `Authorization: <auth>` (None: no header), whatever `with_auth` said.
    pub fn call_auth(&self, method: &str, path: &str, auth: Option<&str>) -> (u16, Value) {
        let url = format!("{}{path}", self.base);
        Self::read(Self::idempotent(|| {
            let r = match method {
                "GET" => self.agent.get(&url),
                "DELETE" => self.agent.delete(&url),
                _ => panic!("call_auth takes GET or DELETE, not {method}"),
            };
            match auth {
                Some(a) => r.header("authorization", a),
                None => r,
            }
            .call()
        }))
    }

    /// The status, content type and raw body of a GET.
    pub fn get_bytes(&self, path: &str) -> (u16, String, Vec<u8>) {
        let mut r = Self::idempotent(|| self.authorized(self.agent.get(format!("{}{path}", self.base))).call());
        assert!(r.status().as_u16() < 500, "the server failed with {}", r.status());
        let kind = r
            .headers()
            .get("content-type")
            .map(|v| v.to_str().unwrap().to_string())
            .unwrap_or_default();
        (r.status().as_u16(), kind, r.body_mut().read_to_vec().unwrap())
    }

    /// A body sent as is, with a content type (or none).
    pub fn post_raw(&self, path: &str, content_type: Option<&str>, body: &[u8]) -> (u16, Value) {
        let mut r = self.authorized(self.agent.post(format!("{}{path}", self.base)));
        if let Some(c) = content_type {
            r = r.header("content-type", c);
        }
        Self::read(r.send(body).unwrap())
    }

    /// Opens a session; its id.
    pub fn session(&self, env_id: &str) -> String {
        let (status, body) = self.post("/v1/sessions", &serde_json::json!({ "env_id": env_id }));
        assert_eq!(status, 201, "{body}");
        body["session_id"].as_str().unwrap().to_string()
    }
}

/// The observation of a response, as the float32 values it carries.
pub fn obs(body: &Value) -> Vec<f32> {
    body["obs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap() as f32)
        .collect()
}
