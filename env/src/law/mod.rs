//! Servo laws: the classical law v_c = -lambda L^+ e (T-RO 2011 eq. (19), T-RO 2009 eq. (19)) with
//! the interaction matrix at the current or desired pose or their mean, the closed form of
//! T-RO 2011 eq. (20) for block-triangular sets, the 3-D estimates the matrix needs, gains and
//! saturation. PBVS is this law on the `pbvs` feature.

mod depth;
mod gain;
mod saturation;
mod servo;

pub use depth::{DepthSource, desired_depth_from_distance};
pub use gain::Gain;
pub use saturation::Saturation;
pub use servo::{Interaction, LawConfig, LawError, LawOutput, ServoLaw, Solver, condition_number};
