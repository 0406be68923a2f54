use super::{Ball, Target};

/// A plain sphere of radius `radius` centred at the object origin (T-RO 2009 §II).
pub fn sphere(radius: f64) -> Target {
    Target {
        points: vec![],
        ball: Some(Ball {
            centre: [0.0; 3],
            radius,
        }),
    }
}
