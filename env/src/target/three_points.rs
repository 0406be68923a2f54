use super::Target;

/// The equilateral triangle of T-RO 2011 §IV-A: P0 = r(0, 1, 0.3), P1 = r(sqrt3/2, -1/2, 0.3),
/// P2 = r(-sqrt3/2, -1/2, 0.3), circumradius r (0.5 m in the paper).
///
/// Reading chosen: the factor r multiplies the z component too, so the points lie at z = 0.15 m
/// in the object frame and, with the paper's desired pose c*t_o = (0, 0, 2.35) m, at a depth of
/// exactly 2.5 m in the desired camera frame (the other reading, z = 0.30 m, gives 2.65 m).
pub fn three_points(r: f64) -> Target {
    let h = 3f64.sqrt() / 2.0;
    Target {
        points: vec![
            [0.0, r, 0.3 * r],
            [h * r, -0.5 * r, 0.3 * r],
            [-h * r, -0.5 * r, 0.3 * r],
        ],
        ball: None,
    }
}
