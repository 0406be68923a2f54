//! The episode state machine `Env`, with gymnasium's semantics (`env`): the state of one episode
//! and its hash (`state`), how it starts (`reset/`: options, seeded draws, perturbations,
//! placement, rejection, certification by an `oracle`), what each call gives back
//! (`observation`), how actions are read (`action`), how a v2 episode's true pose settles
//! (`settle`), why a call is refused (`error`), what an env says of itself (`description`) and
//! its rendered frames (`frame`).
//!
//! Must not depend on `control` or `vector`: the loop that acts on an env is above it, and hands
//! a certified env its oracle.

mod action;
mod description;
mod env;
mod error;
mod frame;
mod observation;
mod oracle;
mod reset;
mod settle;
mod state;

pub use action::{ActionFault, check_action, clip_action, finite_action, read_action};
pub use description::{
    ActionSpace, Argument, Description, Element, ObservationBlock, ObservationSpace, RewardDescription,
    StartDistribution, Termination, TimeLimit,
};
pub use env::Env;
pub use error::EnvError;
pub use frame::{Ball, Frame, Image};
pub use observation::{Info, Observation, Reason, Step};
pub(crate) use oracle::Oracle;
pub use reset::options::{PreparedReset, ResetOptions};
pub use settle::SettleReport;
