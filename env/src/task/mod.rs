//! Config-driven runs of a built-in law on the FreeCamera: the `features` and `simulate`
//! inspection tools. Versioned scenarios and gymnasium episodes come with the arm issue.

mod config;
mod simulate;

pub use config::depths;
pub use config::{ConfigError, ServoConfig};
pub use simulate::{Commands, FirstCommands, Iteration, Outcome, Run, ServoLoop, Summary, first_commands, simulate};
