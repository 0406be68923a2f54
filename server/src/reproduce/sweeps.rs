//! The seeded draws behind the sweep cases. An initial camera pose c*Tc is drawn around the
//! desired one: a translation uniform in a box, a rotation about a uniformly drawn axis by an
//! angle uniform in [0, max_angle]. A draw is kept when the whole target is in the true camera's
//! image with `margin` pixels to spare, or, for poses near the visibility boundary, when it is in
//! the image but not with the margin. Same seed, same poses.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use servoarena_env::camera::View;
use servoarena_env::geometry::PoseVector;
use servoarena_env::task::ServoConfig;

/// The region initial poses are drawn from.
pub struct Draw {
    /// Half-widths of the translation box (m), per axis of the desired camera frame.
    pub translation: [f64; 3],
    /// The largest rotation angle (rad).
    pub max_angle: f64,
    /// Pixels the target must keep from the border.
    pub margin: f64,
    /// Rotate about the target's origin rather than the camera's centre (a view of the target
    /// from another direction: large rotations that keep it in sight).
    pub orbit: bool,
}

/// Whether the whole target is in the image of `config`'s true camera, `margin` px inside.
fn visible(config: &ServoConfig, initial: &PoseVector, margin: f64) -> bool {
    let target = config.target.build();
    let c_t_o = initial.to_pose().inverse() * config.desired.to_pose();
    let mut inner = config.camera;
    inner.intrinsics.u0 -= margin;
    inner.intrinsics.v0 -= margin;
    inner.width -= 2.0 * margin;
    inner.height -= 2.0 * margin;
    View::capture(&inner, &inner, &c_t_o, &target).is_ok()
}

/// `inside` poses with the target `draw.margin` px inside the image, then `near` poses with the
/// target in the image but closer than the margin to its border.
pub fn poses(config: &ServoConfig, draw: &Draw, seed: u64, inside: usize, near: usize) -> Vec<PoseVector> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut kept, mut close) = (Vec::new(), Vec::new());
    // Enough draws for any region the cases use; a region too narrow gives fewer poses, which
    // the case's counts show.
    for _ in 0..2_000_000 {
        if kept.len() == inside && close.len() == near {
            break;
        }
        let t: [f64; 3] = std::array::from_fn(|i| rng.random_range(-1.0..=1.0) * draw.translation[i]);
        // A uniform axis: a point of the unit ball, kept when not too close to the centre.
        let (axis, norm) = loop {
            let a: [f64; 3] = std::array::from_fn(|_| rng.random_range(-1.0..=1.0));
            let n = a.iter().map(|x| x * x).sum::<f64>().sqrt();
            if (0.1..=1.0).contains(&n) {
                break (a, n);
            }
        };
        let angle = rng.random_range(0.0..=draw.max_angle);
        let tu = axis.map(|a| a / norm * angle);
        let t = if draw.orbit {
            // c*Tc = [R | p - R p + t] with p the target's origin in the desired frame.
            let r = PoseVector { t: [0.0; 3], tu }.to_pose().rotation;
            let p = nalgebra::Vector3::from(config.desired.t);
            let moved = p - r * p + nalgebra::Vector3::from(t);
            [moved.x, moved.y, moved.z]
        } else {
            t
        };
        let pose = PoseVector { t, tu };
        if visible(config, &pose, draw.margin) {
            if kept.len() < inside {
                kept.push(pose);
            }
        } else if visible(config, &pose, 0.0) && close.len() < near {
            close.push(pose);
        }
    }
    kept.extend(close);
    kept
}
