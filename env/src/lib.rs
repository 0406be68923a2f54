//! servoarena-env: everything that is simulation, geometry, visual features, servo laws and scoring.
//!
//! The map is ARCHITECTURE.md and the conventions docs/conventions.md; equation numbers in doc comments refer to the two papers the project
//! implements: "T-RO 2011" (Tatsambon Fomena, Tahri, Chaumette, three points) and "T-RO 2009"
//! (Tatsambon Fomena, Chaumette, spherical targets).

pub mod camera;
pub mod control;
pub mod episode;
pub mod eval;
pub mod features;
pub mod geometry;
pub mod law;
pub mod object;
pub mod plant;
pub mod scenario;
pub mod vector;
