//! Acting on an env: the `Controller` trait and the built-in laws as controllers
//! (`controller`), the one episode loop `drive` and its trace (`run`), the certifier of drawn
//! starts and `Env::new`, which hands it over (`certify`), and the papers' cases run as env
//! episodes under their law (`simulate`).
//!
//! Must not depend on `vector` or `eval`; `episode` never depends on it.

mod certify;
mod controller;
mod run;
mod simulate;

pub use controller::{Controller, LawController, Task, Zero};
pub use run::{EpisodeEnd, EpisodeRun, EpisodeSummary, Event, TraceStep, drive, run_episode};
pub use simulate::{Commands, DIVERGED, FirstCommands, Iteration, Run, Summary, first_commands, simulate};
