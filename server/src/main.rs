//! `servoarena`: the command-line entry point: the HTTP server, episodes, the papers'
//! reproduction, inspection tools and benchmarks.

mod alloc_count;
mod cli;
mod http;
mod reproduce;

#[global_allocator]
static ALLOC: alloc_count::Counting = alloc_count::Counting;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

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
        #[arg(long, default_value_t = 300.0)]
        session_ttl: f64,
        /// Seconds a session may live at most.
        #[arg(long, default_value_t = 86_400.0)]
        max_session_age: f64,
        #[arg(long, default_value_t = 1024)]
        max_sessions: usize,
        /// Largest request body (bytes).
        #[arg(long, default_value_t = 64 * 1024)]
        body_limit: usize,
        /// Largest request body on /v1/batches (bytes).
        #[arg(long, default_value_t = 4 * 1024 * 1024)]
        batch_body_limit: usize,
    },
    /// Lists the registered env ids and their spec hashes.
    Envs {
        /// Print every spec in full (one JSON line each).
        #[arg(long)]
        full: bool,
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
    /// Env steps per second in-process (FreeCamera, Arm, ArmDynamic) and heap per env instance.
    BenchEnvs {
        #[arg(long, default_value_t = 100_000)]
        steps: usize,
        /// One JSON line per figure.
        #[arg(long)]
        json: bool,
        /// Only this env id.
        #[arg(long)]
        env: Option<String>,
    },
    /// Round trips per second over HTTP (Rust and Python clients, echo floor), a 64-env batch, and
    /// the memory of 1,000 idle sessions.
    BenchHttp {
        #[arg(long, default_value_t = 20_000)]
        steps: usize,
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
    /// Prints ns per feature + L evaluation and per FreeCamera law step for every feature set.
    Bench {
        /// Timed repetitions per measurement.
        #[arg(long, default_value_t = 200_000)]
        iterations: usize,
    },
}

fn serve(config: http::ServeConfig) -> Result<(), Box<dyn std::error::Error>> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn,servoarena=info".into()),
        )
        .with_writer(std::io::stderr)
        .json()
        .init();
    tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?
        .block_on(http::serve(config))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Features { config } => cli::inspect::features(&config),
        Command::Simulate { config, summary_only } => cli::inspect::simulate(&config, summary_only),
        Command::Serve {
            bind,
            session_ttl,
            max_session_age,
            max_sessions,
            body_limit,
            batch_body_limit,
        } => serve(http::ServeConfig {
            bind,
            idle_ttl: std::time::Duration::from_secs_f64(session_ttl.max(0.001)),
            max_age: std::time::Duration::from_secs_f64(max_session_age.max(0.001)),
            max_sessions,
            body_limit,
            batch_body_limit,
        }),
        Command::Envs { full } => cli::episode::envs(full),
        Command::Run {
            env,
            controller,
            seed,
            episodes,
            summary_only,
        } => cli::episode::run(&env, &controller, seed, episodes, summary_only),
        Command::Reproduce { out, case, fast } => reproduce::run(&out, case.as_deref(), fast),
        Command::Bench { iterations } => cli::bench::run(iterations),
        Command::BenchHttp { steps } => cli::bench_http::run(steps),
        Command::BenchEnvs { steps, json, env } => cli::bench_envs::run(steps, json, env.as_deref()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{}", serde_json::json!({ "error": e.to_string() }));
            ExitCode::from(2)
        }
    }
}
