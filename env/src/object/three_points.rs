use super::Target;

/// The equilateral triangle of T-RO 2011 §IV-A: P0 = (0, r, z), P1 = (r sqrt3/2, -r/2, z),
/// P2 = (-r sqrt3/2, -r/2, z), circumradius r (0.5 m in the paper), at height z in the object
/// frame. The paper prints P0 = r(0, 1, 0.30); its Fig. 6 comes out with z = 0.30 m, not with
/// z = 0.30 r (`servoarena reproduce`, case tro2011-readings).
pub fn three_points(r: f64, z: f64) -> Target {
    let h = 3f64.sqrt() / 2.0;
    Target {
        points: vec![[0.0, r, z], [h * r, -0.5 * r, z], [-h * r, -0.5 * r, z]],
        ball: None,
    }
}
