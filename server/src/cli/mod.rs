//! The subcommands.

pub mod bench;
pub mod bench_envs;
pub mod bench_http;
pub mod broken_pipe;
pub mod episode;
pub mod eval;
pub mod inspect;
mod remote_policy;
pub mod token;
pub mod tune;
