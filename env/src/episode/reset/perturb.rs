//! One episode's draw of the spec's `Perturbations`: the camera the controller believes, the
//! target as it is told it, and how late its images arrive.

use crate::camera::{Camera, Intrinsics, View};
use crate::episode::env::Env;
use crate::episode::error::EnvError;
use crate::geometry::Pose;
use crate::object::Target;
use crate::scenario::Perturbations;
use nalgebra::DVector;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// What one episode's loop gets wrong.
pub(super) struct Drawn {
    pub(super) believed: Camera,
    pub(super) known: Target,
    pub(super) image_latency: usize,
}

/// A camera and radius so wrong that the desired image cannot be read (a mark seen on the
/// ball's rim) are drawn again, at most this many times.
const MAX_TRIES: usize = 100;

/// The desired view, its depths and s*, as the controller reads them.
type Desired = (View, Vec<f64>, DVector<f64>);

/// The episode's errors with the desired view, depths and s* read through them: drawn again
/// while the controller could not read its own desired image.
pub(super) fn draw_readable(
    p: &Perturbations,
    env: &Env,
    c_t_o_desired: &Pose,
    rng: &mut ChaCha8Rng,
) -> Result<(Drawn, Desired), EnvError> {
    let mut why = String::new();
    for _ in 0..MAX_TRIES {
        let drawn = draw(p, &env.truth, &env.told_target(), rng);
        match env.desired_at(c_t_o_desired, &drawn.believed, &drawn.known) {
            Ok(desired) => return Ok((drawn, desired)),
            Err(e) => why = e,
        }
    }
    Err(EnvError::BadOptions(why))
}

/// The episode's errors, drawn in a fixed order (p_x, p_y, u_0, v_0, R^, latency) so that a
/// seed gives the same ones on every platform.
fn draw(p: &Perturbations, truth: &Camera, target: &Target, rng: &mut ChaCha8Rng) -> Drawn {
    let mut within = |b: f64| if b > 0.0 { rng.random_range(-b..=b) } else { 0.0 };
    let c = p.calibration;
    let errors = Intrinsics {
        px: within(c.px),
        py: within(c.py),
        u0: within(c.u0),
        v0: within(c.v0),
    };
    // Log-uniform: R^ = 2R is as likely as R^ = R/2.
    let scale = within(p.radius.ln()).exp();
    let mut known = target.clone();
    if let Some(ball) = &mut known.ball {
        ball.radius *= scale;
    }
    let [lo, hi] = p.image_latency;
    Drawn {
        believed: truth.with_relative_errors(&errors),
        known,
        image_latency: rng.random_range(lo..=hi),
    }
}
