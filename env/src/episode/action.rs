//! Reading an action: its length, finite numbers, its bounds and what is done outside them. The
//! env, the vector env, the server and the Python package (both transports) read actions here.

use super::error::EnvError;
use crate::scenario::OutOfBounds;

/// Why an action is refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ActionFault {
    #[error("{expected} numbers expected, got {got}")]
    Length { expected: usize, got: usize },
    #[error("component {index} is not a finite number")]
    NotFinite { index: usize },
    #[error("component {index} is {value} outside its bound +-{bound}")]
    OutOfBounds { index: usize, value: f64, bound: f64 },
}

impl From<ActionFault> for EnvError {
    fn from(f: ActionFault) -> Self {
        EnvError::BadAction(f.to_string())
    }
}

/// An action of `len` finite numbers: what every transport reads before anything else (JSON
/// cannot carry a number that is not finite, so the Python remote env checks what it sends).
pub fn read_action(action: &[f64], len: usize) -> Result<(), ActionFault> {
    if action.len() != len {
        return Err(ActionFault::Length {
            expected: len,
            got: action.len(),
        });
    }
    match action.iter().position(|a| !a.is_finite()) {
        Some(index) => Err(ActionFault::NotFinite { index }),
        None => Ok(()),
    }
}

/// Refuses an action with a component that is not a finite number, whatever its length.
pub fn finite_action(action: &[f64]) -> Result<(), EnvError> {
    Ok(read_action(action, action.len())?)
}

/// Whether a step takes `action` under `bounds` (one per component): `read_action`, then the
/// bounds themselves under the `reject` policy.
pub fn check_action(action: &[f64], bounds: &[f64], policy: OutOfBounds) -> Result<(), ActionFault> {
    read_action(action, bounds.len())?;
    if policy == OutOfBounds::Reject
        && let Some(index) = action.iter().zip(bounds).position(|(a, b)| a.abs() > *b)
    {
        return Err(ActionFault::OutOfBounds {
            index,
            value: action[index],
            bound: bounds[index],
        });
    }
    Ok(())
}

/// The action a checked `action` is applied as, clipped to its bounds, and whether it was.
pub fn clip_action(action: &[f64], bounds: &[f64]) -> (Vec<f64>, bool) {
    let clipped: Vec<f64> = action.iter().zip(bounds).map(|(a, b)| a.clamp(-b, *b)).collect();
    let was = clipped != action;
    (clipped, was)
}
