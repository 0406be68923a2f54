use super::Target;

/// Any set of points given in the object frame (the features assume nothing but their count).
pub fn coplanar_points(points: &[[f64; 3]]) -> Target {
    Target {
        points: points.to_vec(),
        ball: None,
    }
}

/// The 4-point square of the classic IBVS tutorials (ViSP's tutorial-ibvs-4pts: side 0.2 m, z = 0).
pub fn four_point_square(side: f64) -> Target {
    let h = side / 2.0;
    coplanar_points(&[[-h, -h, 0.0], [h, -h, 0.0], [h, h, 0.0], [-h, h, 0.0]])
}
