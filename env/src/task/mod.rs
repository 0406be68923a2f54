//! Scenarios and episodes.
//!
//! - The scenario: its spec and hash (`spec`), the versioned ids (`registry`), the reward
//!   (`reward`).
//! - The episode state machine `Env` (`env`), with gymnasium's semantics: the state of one
//!   episode (`episode`), how it starts (`reset`: options, draws, placement, rejection), what
//!   each call gives back (`observation`: observation, info, reason), how actions are read
//!   (`action`), the observation space's bounds (`bounds`) and the state hash (`hash`).
//! - Acting on it: the `Controller` trait and the built-in laws (`controller`), the one episode
//!   loop `drive` and its trace (`run`), n envs stepped together (`vector`), rendered frames
//!   (`frame`).
//! - The papers' cases as config files (`config`), run through the same loop (`simulate`).

mod action;
mod bounds;
mod config;
mod controller;
mod description;
mod env;
mod episode;
mod frame;
mod hash;
mod observation;
mod registry;
mod reset;
mod reward;
mod run;
mod simulate;
mod spec;
mod vector;

pub use action::{ActionFault, check_action, clip_action, finite_action, read_action};
pub use config::{ConfigError, ServoConfig};
pub use controller::{Controller, LawController, Task, Zero};
pub use description::{
    ActionSpace, Argument, Description, Element, ObservationBlock, ObservationSpace, RewardDescription,
    StartDistribution, Termination, TimeLimit,
};
pub use env::{Env, EnvError};
pub use frame::{Ball, Frame, Image};
pub use hash::Fnv1a;
pub use observation::{Info, Observation, Reason, Step};
pub use registry::{env_ids, family_of, make_spec, make_spec_with};
pub use reset::{PreparedReset, ResetOptions};
pub use reward::reward;
pub use run::{EpisodeEnd, EpisodeRun, EpisodeSummary, Event, TraceStep, drive, run_episode};
pub use simulate::{Commands, DIVERGED, FirstCommands, Iteration, Run, Summary, first_commands, simulate};
pub use spec::{
    ActionSpec, DepthInfo, EnvSpec, InitialPoses, JointStarts, MAX_LATENCY, NearBoundary, OutOfBounds, Perturbations,
    PlantSpec, RewardSpec, Rotations, SpecError,
};
pub use vector::{Autoreset, MAX_MEMBERS, MemberReset, MemberStep, VectorEnv, VectorError, max_seed};
