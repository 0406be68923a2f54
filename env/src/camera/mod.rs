//! Cameras: intrinsics and the pixel <-> metre conversion, the unified central catadioptric model
//! (perspective is its xi = 0, phi = 1 case), point projection and lifting to the unit sphere, and
//! the image of a sphere as an ellipse with its moments.

mod model;
mod sphere_image;
mod view;

pub use model::{Camera, CameraError, Intrinsics};
pub use sphere_image::{EllipseMoments, conic_of_sphere, moments_of_conic};
pub use view::View;
