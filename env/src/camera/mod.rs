//! Cameras: intrinsics and the pixel <-> metre conversion, the unified central catadioptric model
//! (perspective is its xi = 0, phi = 1 case), point projection and lifting to the unit sphere, and
//! the image of a sphere as an ellipse with its moments, and the pose of known points from an image.

mod model;
mod pose_estimation;
mod sphere_image;
mod view;

pub use model::{Camera, CameraError, Intrinsics};
pub use pose_estimation::{PoseEstimateError, estimate_pose, pose_from_depths, refine_pose};
pub use sphere_image::{EllipseMoments, conic_of_sphere, moments_of_conic};
pub use view::View;
