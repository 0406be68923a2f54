//! `servoarena`: the command-line entry point: the HTTP server, evaluations, episodes, the
//! papers' reproduction and inspection tools. The speed benchmarks are `servoarena-bench`.

use clap::{Parser, Subcommand};
use servoarena_server::{cli, http, reproduce};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Parser)]
#[command(name = "servoarena", version, about = "A visual-servoing benchmark environment")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// s, s*, e, L and the first command under CURRENT, DESIRED and MEAN at a config's initial pose (JSON).
    Features {
        /// A servo config (JSON); `-` reads standard input.
        config: PathBuf,
    },
    /// Runs a config's law on the free-flying camera: one JSON line per iteration, then the summary.
    Simulate {
        config: PathBuf,
        /// Print only the summary line.
        #[arg(long)]
        summary_only: bool,
    },
    /// Serves the HTTP API until SIGINT or SIGTERM.
    Serve {
        /// Address to bind (also the SERVOARENA_BIND environment variable).
        #[arg(long, env = "SERVOARENA_BIND", default_value = "127.0.0.1:8000")]
        bind: std::net::SocketAddr,
        /// Seconds without a request before a session expires.
        #[arg(long, default_value = "300", value_parser = seconds)]
        session_ttl: Duration,
        /// Seconds a session may live at most.
        #[arg(long, default_value = "86400", value_parser = seconds)]
        max_session_age: Duration,
        /// Anonymous sessions and batches held at once, by all clients.
        #[arg(long, default_value_t = 1024)]
        max_sessions: usize,
        /// Anonymous sessions and batches one client address (an IPv6 /64) may hold [default: a
        /// quarter of --max-sessions].
        #[arg(long)]
        max_sessions_per_client: Option<usize>,
        /// Envs (a batch's members one by one) one client address may hold, of the server's
        /// 8,192 [default: a quarter of them].
        #[arg(long)]
        max_envs_per_client: Option<usize>,
        /// Scored evaluations running at once: a capacity of their own, apart from
        /// --max-sessions. An evaluation holds its place from its start to its last step or
        /// its DELETE.
        #[arg(long, default_value_t = 256)]
        max_evaluations: usize,
        /// Scored evaluations one token may run at once [default: a sixteenth of
        /// --max-evaluations].
        #[arg(long)]
        max_evaluations_per_token: Option<usize>,
        /// Seconds an evaluation may wait for its first reset before it expires.
        #[arg(long, default_value = "30", value_parser = seconds)]
        evaluation_start_timeout: Duration,
        /// Let a client address that runs a scored evaluation open and reset plain sessions
        /// and batches of the evaluation's target and plant (refused by default: such a session
        /// is an exact simulator of the scored episode).
        #[arg(long)]
        allow_simulators_during_evaluations: bool,
        /// Largest request body (bytes).
        #[arg(long, default_value_t = http::BODY_LIMIT)]
        body_limit: usize,
        /// Largest request body on /v1/batches (bytes).
        #[arg(long, default_value_t = 4 * 1024 * 1024)]
        batch_body_limit: usize,
        /// Threads one batch step uses at most, the request's own included; a part a busy core
        /// has not started, the request's thread steps itself [default: one per core].
        #[arg(long, default_value_t = 0, hide_default_value = true)]
        batch_threads: usize,
        /// The leaderboard database (SQLite; created if missing), shared with `eval` and `token`.
        #[arg(long, env = "SERVOARENA_DB", default_value_os_t = servoarena_server::db::default_path())]
        db: PathBuf,
        /// Seconds a connection may sit idle before a request, or take to send its head, before
        /// it is closed (clients reconnect on their next call).
        #[arg(long, default_value = "5", value_parser = seconds)]
        idle_timeout: Duration,
        /// Seconds a request's body may take to arrive after its head (then 408).
        #[arg(long, default_value = "30", value_parser = seconds)]
        request_timeout: Duration,
        /// Connections served at once. At the cap a new connection closes the one idle
        /// longest; when every one is busy it waits until one closes.
        #[arg(long, default_value = "1024")]
        max_connections: std::num::NonZeroUsize,
        /// Connections one client address (an IPv6 /64) may hold; more are answered 429
        /// `too_many_connections` [default: a quarter of --max-connections].
        #[arg(long)]
        max_connections_per_client: Option<std::num::NonZeroUsize>,
        /// Scored evaluations one token may start in any hour (counted from the database, so
        /// across restarts and including abandoned ones); more get 429 with Retry-After.
        #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u32).range(1..))]
        evaluations_per_hour: u32,
    },
    /// Runs an evaluation suite with a built-in law or a policy behind a URL, prints a table and
    /// stores the run in the leaderboard database.
    Eval {
        /// A registered env id (every id with --all-baselines when left out).
        #[arg(long)]
        env: Option<String>,
        /// A built-in (`default`, `zero`, `<feature>[/desired|/mean][/z-desired]`) or the URL of a
        /// policy that answers {"action": [..]} to {"observation": [..], "new_episode", "episode"}.
        #[arg(long, conflicts_with = "all_baselines")]
        controller: Option<String>,
        /// Every built-in law and feature-set variant that applies to each env.
        #[arg(long)]
        all_baselines: bool,
        #[arg(long, value_enum, default_value = "public")]
        suite: Suite,
        /// The first N episodes of the suite (at most 100).
        #[arg(long, default_value_t = 100)]
        episodes: usize,
        #[arg(long, env = "SERVOARENA_DB", default_value_os_t = servoarena_server::db::default_path())]
        db: PathBuf,
        /// One JSON line per run (aggregates and episodes) instead of the table.
        #[arg(long)]
        json: bool,
        /// Stores runs of built-in variants on public suites computed elsewhere (a JSON list,
        /// as `servoarena.ray.sweep` writes it; `-` reads standard input) instead of running
        /// any: each is checked by this binary (spec hash, name, one episode re-run here)
        /// and all are stored in one transaction, or none.
        #[arg(long, conflicts_with_all = ["env", "controller", "all_baselines", "episodes", "suite"])]
        results: Option<PathBuf>,
    },
    /// A controller's robustness envelopes on a family: one error of a real loop at a time
    /// over a stated grid, each point a suite of the base id's public starts, stored as runs.
    Envelope {
        /// `<Target>-<Plant>` (the newest version's base id) or `<Target>-<Plant>-v<N>`.
        #[arg(long)]
        family: String,
        /// A built-in (as `eval` names them) or the URL of a policy (as `eval` calls it).
        #[arg(long, conflicts_with = "all_baselines")]
        controller: Option<String>,
        /// Every built-in law and feature-set variant that applies to the family.
        #[arg(long)]
        all_baselines: bool,
        /// One axis (repeat for more): latency, focal, principal_point, hand_eye, pixel_noise,
        /// depth [default: every one].
        #[arg(long = "axis")]
        axes: Vec<String>,
        /// The first N public starts at every point (at most 100).
        #[arg(long, default_value_t = 100)]
        episodes: usize,
        #[arg(long, env = "SERVOARENA_DB", default_value_os_t = servoarena_server::db::default_path())]
        db: PathBuf,
        /// One JSON line per controller (every point's score and run id) instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Bearer tokens for starting scored evaluations over HTTP.
    Token {
        #[command(subcommand)]
        action: TokenAction,
        #[arg(long, env = "SERVOARENA_DB", default_value_os_t = servoarena_server::db::default_path(), global = true)]
        db: PathBuf,
    },
    /// Lists the registered env ids and their spec hashes.
    Envs {
        /// Describe every env: spaces, reward, episode end, start distribution, arguments (text).
        #[arg(long, conflicts_with = "json")]
        full: bool,
        /// Print every spec (one JSON line each): what `run --env FILE.json` reads.
        #[arg(long)]
        json: bool,
    },
    /// Runs one episode: one JSON line per step, then the summary.
    Run {
        /// A registered env id (`servoarena envs`) or an env spec file ending in .json.
        #[arg(long)]
        env: String,
        /// `default` (the env's feature set with its paper's law), `zero`, or a feature set kind.
        #[arg(long, default_value = "default")]
        controller: String,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Run this many episodes (seeds seed, seed+1, ...): one summary each, then the success rate.
        #[arg(long, default_value_t = 1)]
        episodes: u64,
        /// Print only the summary line.
        #[arg(long)]
        summary_only: bool,
    },
    /// Runs the papers' simulations: JSON results and PNG figures per case and a report
    /// (report.md) beside what the papers report. Exits 2 when a claim does not hold.
    Reproduce {
        /// Where to write (created).
        #[arg(long, default_value = "reproduce")]
        out: PathBuf,
        /// Only this case.
        #[arg(long)]
        case: Option<String>,
        /// The checks and JSON without the figures.
        #[arg(long)]
        fast: bool,
    },
    /// Searches every law variant's constant and adaptive gain on training seeds, per env id, and
    /// writes the file the built-in baselines read (env/tuned-gains.json).
    Tune {
        /// Only these env ids (every registered id when left out); the file's other ids are kept.
        #[arg(long)]
        env: Vec<String>,
        /// Only the variants of these feature sets (e.g. `pbvs_pnp`); the ids' other variants are kept.
        #[arg(long)]
        feature: Vec<String>,
        #[arg(long, default_value = "env/tuned-gains.json")]
        out: PathBuf,
    },
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum Suite {
    Public,
    Hidden,
}

#[derive(Subcommand)]
enum TokenAction {
    /// Creates a token and prints it (once: only its digest is stored).
    Create {
        #[arg(long)]
        name: String,
    },
    /// Lists tokens (never their values).
    List,
    /// Revokes a token by name or id.
    Revoke { name_or_id: String },
}

/// A flag in seconds, in (0, 1e9]: `inf` or `-1` would panic in `Duration`, and a deadline
/// past the end of `Instant` in the timers.
fn seconds(text: &str) -> Result<Duration, String> {
    match text.parse::<f64>() {
        Ok(s) if s > 0.0 && s <= 1e9 => Ok(Duration::from_secs_f64(s)),
        _ => Err(format!("expected a number of seconds in (0, 1e9], got {text:?}")),
    }
}

fn serve(config: http::ServeConfig) -> Result<(), Box<dyn std::error::Error>> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn,servoarena=info".into()),
        )
        .with_writer(std::io::stderr)
        .json()
        .init();
    http::log_panics();
    tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?
        .block_on(http::serve(config))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if !matches!(cli.command, Command::Serve { .. }) {
        cli::broken_pipe::end_on_broken_pipe();
    }
    let result = match cli.command {
        Command::Features { config } => cli::inspect::features(&config),
        Command::Simulate { config, summary_only } => cli::inspect::simulate(&config, summary_only),
        Command::Serve {
            bind,
            session_ttl,
            max_session_age,
            max_sessions,
            max_sessions_per_client,
            max_envs_per_client,
            max_evaluations,
            max_evaluations_per_token,
            evaluation_start_timeout,
            allow_simulators_during_evaluations,
            body_limit,
            batch_body_limit,
            batch_threads,
            db,
            idle_timeout,
            request_timeout,
            max_connections,
            max_connections_per_client,
            evaluations_per_hour,
        } => serve(http::ServeConfig {
            bind,
            sessions: http::SessionLimits {
                idle_ttl: session_ttl,
                max_age: max_session_age,
                max_sessions,
                max_sessions_per_client: max_sessions_per_client
                    .unwrap_or_else(|| http::SessionLimits::default_share(max_sessions)),
                max_envs_per_client: max_envs_per_client
                    .unwrap_or_else(|| http::SessionLimits::default_share(http::MAX_ENVS)),
                max_evaluations,
                max_evaluations_per_token: max_evaluations_per_token
                    .unwrap_or_else(|| http::SessionLimits::default_token_share(max_evaluations)),
                evaluation_start_timeout,
                exclusive_evaluations: !allow_simulators_during_evaluations,
            },
            body_limit,
            batch_body_limit,
            batch_threads,
            db,
            connections: http::ConnectionLimits {
                idle_timeout,
                request_timeout,
                max_connections,
                max_connections_per_client: max_connections_per_client
                    .unwrap_or_else(|| http::ConnectionLimits::default_share(max_connections)),
            },
            evaluations_per_hour,
        }),
        Command::Eval {
            db,
            json,
            results: Some(results),
            ..
        } => cli::eval::store(&results, &db, json),
        Command::Eval {
            env,
            controller,
            all_baselines,
            suite,
            episodes,
            db,
            json,
            results: None,
        } => cli::eval::run(cli::eval::Request {
            env: env.as_deref(),
            controller: controller.as_deref(),
            all_baselines,
            suite: match suite {
                Suite::Public => servoarena_env::eval::SuiteKind::Public,
                Suite::Hidden => servoarena_env::eval::SuiteKind::Hidden,
            },
            episodes,
            db: &db,
            json,
        }),
        Command::Envelope {
            family,
            controller,
            all_baselines,
            axes,
            episodes,
            db,
            json,
        } => cli::envelope::run(cli::envelope::Request {
            family: &family,
            controller: controller.as_deref(),
            all_baselines,
            axes: &axes,
            episodes,
            db: &db,
            json,
        }),
        Command::Token { action, db } => match action {
            TokenAction::Create { name } => cli::token::create(&db, &name),
            TokenAction::List => cli::token::list(&db),
            TokenAction::Revoke { name_or_id } => cli::token::revoke(&db, &name_or_id),
        },
        Command::Envs { full, json } => cli::episode::envs(full, json),
        Command::Run {
            env,
            controller,
            seed,
            episodes,
            summary_only,
        } => cli::episode::run(&env, &controller, seed, episodes, summary_only),
        Command::Reproduce { out, case, fast } => reproduce::run(&out, case.as_deref(), fast),
        Command::Tune { env, feature, out } => cli::tune::run(&env, &feature, &out),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{}", serde_json::json!({ "error": e.to_string() }));
            ExitCode::from(2)
        }
    }
}
