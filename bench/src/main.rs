//! `servoarena-bench`: the speed benchmarks, apart from the production binary. Figures are
//! printed, never asserted; `scripts/bench*.sh` build this with the `published` profile (fat
//! LTO) and write them, with the machine and the commit, to docs/benchmarks/.

mod envs;
mod features;
mod http;
mod memory;

#[cfg(feature = "alloc-count")]
mod alloc_count;

// Counts live heap bytes for `bench-envs`' bytes per env; only in a build that asks for it, so
// that the step timings run on the system allocator, as the production binary does.
#[cfg(feature = "alloc-count")]
#[global_allocator]
static ALLOC: alloc_count::Counting = alloc_count::Counting;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "servoarena-bench", version, about = "servoarena's speed benchmarks")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// ns per feature + L evaluation and per FreeCamera law step, for every feature set.
    Bench {
        /// Timed steps (and feature evaluations) per measurement.
        #[arg(long, default_value_t = 200_000)]
        iterations: usize,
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
    /// the memory of 1,000 idle sessions, against a server started in this process.
    BenchHttp {
        #[arg(long, default_value_t = 20_000)]
        steps: usize,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // bench-http writes to sockets, and a client that disconnects must not end it.
    if !matches!(cli.command, Command::BenchHttp { .. }) {
        servoarena_server::cli::broken_pipe::end_on_broken_pipe();
    }
    let result = match cli.command {
        Command::Bench { iterations } => features::run(iterations),
        Command::BenchEnvs { steps, json, env } => envs::run(steps, json, env.as_deref()),
        Command::BenchHttp { steps } => http::run(steps),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{}", serde_json::json!({ "error": e.to_string() }));
            ExitCode::from(2)
        }
    }
}
