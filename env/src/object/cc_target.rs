use super::{Ball, Target};

/// The CC target (T-RO 2009 §V-A): a sphere marked with a tangent vector P1P3 at P1.
///
/// Object frame: origin at the centre O, z axis r3 from P1 towards O (T-RO 2009 eq. (30)), so
/// P1 = (0, 0, -R); the mark runs along y (r2): P3 = (0, mark, -R), hence OP1 ⟂ P1P3.
pub fn cc_target(radius: f64, mark: f64) -> Target {
    Target {
        points: vec![[0.0, 0.0, -radius], [0.0, mark, -radius]],
        ball: Some(Ball {
            centre: [0.0; 3],
            radius,
        }),
    }
}
