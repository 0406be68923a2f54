//! Reading an action: its length, finite numbers, its bounds and what is done outside them. The
//! env, the vector env, the server and the Python package (both transports) read actions here.

use super::env::EnvError;
use super::spec::OutOfBounds;

/// Refuses an action with a component that is not a finite number (the Python remote env checks
/// what it sends with this too: JSON cannot carry one).
pub fn finite_action(action: &[f64]) -> Result<(), EnvError> {
    match action.iter().position(|a| !a.is_finite()) {
        Some(i) => Err(EnvError::BadAction(format!("component {i} is not a finite number"))),
        None => Ok(()),
    }
}

/// Whether a step takes `action` under `bounds` (one per component): its length, finite numbers,
/// and the bounds themselves under the `reject` policy.
pub fn check_action(action: &[f64], bounds: &[f64], policy: OutOfBounds) -> Result<(), EnvError> {
    if action.len() != bounds.len() {
        return Err(EnvError::BadAction(format!(
            "{} numbers expected, got {}",
            bounds.len(),
            action.len()
        )));
    }
    finite_action(action)?;
    if policy == OutOfBounds::Reject
        && let Some(i) = action.iter().zip(bounds).position(|(a, b)| a.abs() > *b)
    {
        return Err(EnvError::BadAction(format!(
            "component {i} is {} outside its bound +-{}",
            action[i], bounds[i]
        )));
    }
    Ok(())
}

/// The action a checked `action` is applied as, clipped to its bounds, and whether it was.
pub fn clip_action(action: &[f64], bounds: &[f64]) -> (Vec<f64>, bool) {
    let clipped: Vec<f64> = action.iter().zip(bounds).map(|(a, b)| a.clamp(-b, *b)).collect();
    let was = clipped != action;
    (clipped, was)
}
