//! Scenarios and episodes: versioned env specs (`registry`), the gymnasium-exact episode state
//! machine (`episode`), rewards, controllers and the one-episode runner; and the config-driven
//! FreeCamera runs behind `servoarena features|simulate`.

mod config;
mod controller;
mod crew;
mod episode;
mod frame;
mod registry;
mod reward;
mod run;
mod simulate;
mod spec;
mod vector;

pub use config::depths;
pub use config::{ConfigError, ServoConfig};
pub use controller::{Controller, LawController, Task, Zero};
pub use episode::{Env, EnvError, Info, Observation, PreparedReset, Reason, ResetOptions, Step, finite_action};
pub use frame::{Ball, Frame, Image};
pub use registry::{env_ids, make_spec};
pub use reward::reward;
pub use run::{Driven, EpisodeRun, EpisodeSummary, Event, TraceStep, drive, run_episode};
pub use simulate::{Commands, FirstCommands, Iteration, Outcome, Run, ServoLoop, Summary, first_commands, simulate};
pub use spec::{ActionSpec, DepthInfo, EnvSpec, Fnv1a, InitialPoses, OutOfBounds, PlantSpec, RewardSpec, SpecError};
pub use vector::{Autoreset, MAX_MEMBERS, MemberReset, MemberStep, VectorEnv, VectorError};
