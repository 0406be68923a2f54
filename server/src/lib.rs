//! The parts of the `servoarena` binary, as a library so that `servoarena-bench` can start the
//! same server in-process: the subcommands (`cli`), the HTTP API (`http`), the leaderboard
//! database (`db`), the PNG figures (`plot`) and the papers' reproduction (`reproduce`).

pub mod cli;
pub mod db;
pub mod http;
pub mod plot;
pub mod reproduce;
