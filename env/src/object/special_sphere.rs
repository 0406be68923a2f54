use super::{Ball, Target};

/// The special sphere (T-RO 2009 §V-B): a sphere with two marks P1, P2 on its surface.
///
/// Object frame as for the CC target: P1 = (0, 0, -R) and P2 `angle` away from it in the (y, z)
/// plane, so that P1P2 = lambda1 r3 + lambda2 r2 as eq. (29) requires.
pub fn special_sphere(radius: f64, angle: f64) -> Target {
    Target {
        points: vec![[0.0, 0.0, -radius], [0.0, radius * angle.sin(), -radius * angle.cos()]],
        ball: Some(Ball {
            centre: [0.0; 3],
            radius,
        }),
    }
}
