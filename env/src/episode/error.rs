//! Why a call on an env was refused.

use crate::scenario::SpecError;

/// Why a call was refused. A refused call changes nothing.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EnvError {
    #[error("{0}")]
    Spec(String),
    #[error("the env has not been reset; call reset first")]
    NotReset,
    #[error("the episode is over; call reset")]
    EpisodeOver,
    #[error("invalid action: {0}")]
    BadAction(String),
    #[error("invalid reset options: {0}")]
    BadOptions(String),
    #[error("no initial pose found: {0}")]
    NoInitialPose(String),
}

impl From<SpecError> for EnvError {
    fn from(e: SpecError) -> Self {
        Self::Spec(e.to_string())
    }
}
