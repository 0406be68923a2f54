//! The subcommands.

pub mod bench;
pub mod episode;
pub mod inspect;
