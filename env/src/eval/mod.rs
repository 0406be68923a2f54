//! Evaluation suites: fixed seed sets per env id (`suite`), what one episode scored (`metrics`),
//! what a run of episodes scored (`aggregate`), one score across a family's tiers (`family`),
//! the built-in baselines a suite is run with
//! (`baselines`), robustness envelopes (`envelope`), the parallel runner (`runner`), a run computed elsewhere (`results`), the
//! laws' gains tuned on training seeds (`tuned`, as shipped; `tuning`, the search) and the client-driven form a server scores
//! (`evaluation`). Built-in laws and external controllers share the episode code and the scoring.

mod aggregate;
mod baselines;
mod envelope;
mod evaluation;
mod family;
mod metrics;
mod results;
mod runner;
mod suite;
pub mod tuned;
pub mod tuning;

pub use aggregate::{Aggregate, Interval, bootstrap_iqm, iqm, wilson};
pub use baselines::{Builtin, all_baselines};
pub use envelope::{
    AxisEnvelope, PointScore, Reach, axis_envelopes, point_key, point_of_key, points_of, run_points, spec_at,
};
pub use evaluation::{Evaluation, EvaluationError};
pub use family::family_score;
pub use metrics::{EpisodeMetrics, Recorder};
pub use results::RunResults;
pub use runner::{MakeController, Recorded, ReplayStep, ScoredEpisode, evaluate, replay};
pub use suite::{Nonce, PUBLIC_SEED_BASE, SUITE_EPISODES, Suite, SuiteKind};
