//! The subcommands.

pub mod broken_pipe;
pub mod envelope;
pub mod episode;
pub mod eval;
pub mod inspect;
mod remote_policy;
pub mod token;
pub mod tune;
