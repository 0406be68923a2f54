//! The seeded draws behind the sweep cases. An initial camera pose c*Tc is drawn around the
//! desired one: a translation uniform in a box, and a rotation either about a uniformly drawn
//! axis by an angle uniform in [0, max_angle] or uniform over all orientations. A draw is kept
//! when the whole target is in the true camera's image with `margin` pixels to spare, or, for
//! poses near the visibility boundary, when it is in the image but not with the margin (or its
//! first mark is seen at a grazing angle). Same seed, same poses.

use nalgebra::{Point3, Quaternion, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use servoarena_env::camera::View;
use servoarena_env::geometry::PoseVector;
use servoarena_env::scenario::ServoConfig;

/// How the initial orientation is drawn.
pub enum Rotation {
    /// About a uniform axis by an angle uniform in [0, max_angle] (rad). With `orbit`, about the
    /// target's origin rather than the camera's centre: a view of the target from another
    /// direction, large rotations that keep it in sight.
    Bounded { max_angle: f64, orbit: bool },
    /// Uniform over SO(3): any direction of view and any roll about it.
    Uniform,
}

/// The region initial poses are drawn from.
pub struct Draw {
    /// Half-widths of the translation box (m), per axis of the desired camera frame.
    pub translation: [f64; 3],
    pub rotation: Rotation,
    /// Pixels the target must keep from the border.
    pub margin: f64,
    /// For a ball with marks: a start whose first mark is seen this far from face-on (rad) or
    /// farther is near the boundary too (the mark is about to go behind the ball's rim).
    pub grazing: Option<f64>,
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

/// The angle (rad) between the ball's outward normal at the first mark and the line from the mark
/// to the camera: 0 face-on, pi/2 on the rim. None for a target without a ball.
fn mark_angle(config: &ServoConfig, initial: &PoseVector) -> Option<f64> {
    let target = config.target.build();
    let ball = target.ball?;
    let c_t_o = initial.to_pose().inverse() * config.desired.to_pose();
    let p1 = (c_t_o * Point3::from(target.point(0))).coords;
    let o = (c_t_o * Point3::from(Vector3::from(ball.centre))).coords;
    Some((p1 - o).normalize().dot(&(-p1).normalize()).clamp(-1.0, 1.0).acos())
}

/// A rotation uniform over SO(3) (Shoemake's subgroup algorithm), as theta-u.
fn uniform_rotation(rng: &mut ChaCha8Rng) -> [f64; 3] {
    let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
    let tau = std::f64::consts::TAU;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let q = UnitQuaternion::from_quaternion(Quaternion::new(
        b * (tau * u3).cos(),
        a * (tau * u2).sin(),
        a * (tau * u2).cos(),
        b * (tau * u3).sin(),
    ));
    q.scaled_axis().into()
}

/// About a uniform axis (a point of the unit ball, kept when not too close to the centre) by an
/// angle uniform in [0, max_angle], as theta-u.
fn bounded_rotation(rng: &mut ChaCha8Rng, max_angle: f64) -> [f64; 3] {
    let (axis, norm) = loop {
        let a: [f64; 3] = std::array::from_fn(|_| rng.random_range(-1.0..=1.0));
        let n = a.iter().map(|x| x * x).sum::<f64>().sqrt();
        if (0.1..=1.0).contains(&n) {
            break (a, n);
        }
    };
    let angle = rng.random_range(0.0..=max_angle);
    axis.map(|a| a / norm * angle)
}

/// `inside` poses with the target `draw.margin` px inside the image (and its first mark seen
/// less obliquely than `draw.grazing`), then `near` poses near the visibility boundary: in the
/// image but closer than the margin to its border, or the mark seen at a grazing angle.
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
        let pose = match draw.rotation {
            Rotation::Uniform => PoseVector {
                t,
                tu: uniform_rotation(&mut rng),
            },
            Rotation::Bounded { max_angle, orbit } => {
                let tu = bounded_rotation(&mut rng, max_angle);
                let t = if orbit {
                    // c*Tc = [R | p - R p + t] with p the target's origin in the desired frame.
                    let r = PoseVector { t: [0.0; 3], tu }.to_pose().rotation;
                    let p = Vector3::from(config.desired.t);
                    (p - r * p + Vector3::from(t)).into()
                } else {
                    t
                };
                PoseVector { t, tu }
            }
        };
        if !visible(config, &pose, 0.0) {
            continue;
        }
        let grazing = draw
            .grazing
            .is_some_and(|g| mark_angle(config, &pose).is_some_and(|a| a >= g));
        if !grazing && visible(config, &pose, draw.margin) {
            if kept.len() < inside {
                kept.push(pose);
            }
        } else if close.len() < near {
            close.push(pose);
        }
    }
    kept.extend(close);
    kept
}
