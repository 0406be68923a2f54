//! What certifies a drawn start (`initial.certified`): a privileged reference that must reach
//! the desired pose from it. The layer that runs episodes supplies it, so that a reset never
//! imports the episode loop that calls reset.

use super::reset::options::ResetOptions;

pub trait Oracle: Send + Sync {
    /// Whether the reference reaches the desired pose from `start`, an explicit start; why not
    /// otherwise.
    fn certify(&self, start: &ResetOptions) -> Result<(), String>;

    /// The same reference for a twin of the env (a vector env's member).
    fn twin(&self) -> Box<dyn Oracle>;
}
