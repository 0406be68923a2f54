//! The subcommands.

pub mod bench;
pub mod bench_envs;
pub mod episode;
pub mod inspect;
