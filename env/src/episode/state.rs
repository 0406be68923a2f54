//! The state of one episode: the plant, the target's pose, what the controller was taught and
//! the last observation, and its hash. `Env` owns one; a reset replaces it whole.

use super::observation::Observation;
use super::settle::Settling;
use crate::camera::{Camera, View};
use crate::geometry::Pose;
use crate::object::Target;
use crate::plant::{Arm, FreeCamera};
use crate::scenario::Fnv1a;
use nalgebra::DVector;
use std::collections::VecDeque;

pub(super) enum Plant {
    Free(FreeCamera),
    Arm(Box<Arm>),
}

impl Plant {
    pub(super) fn camera_pose(&self) -> Pose {
        match self {
            Plant::Free(c) => c.w_t_c,
            Plant::Arm(a) => a.camera_pose(),
        }
    }

    /// Joint positions (arm), empty for a free camera.
    pub(super) fn q(&self) -> Vec<f64> {
        match self {
            Plant::Free(_) => Vec::new(),
            Plant::Arm(a) => a.q().to_vec(),
        }
    }
}

pub(super) struct Episode {
    pub(super) plant: Plant,
    /// wTo.
    pub(super) w_t_o: Pose,
    pub(super) reference: View,
    pub(super) s_star: DVector<f64>,
    pub(super) desired_depths: Vec<f64>,
    pub(super) pixel_noise: f64,
    /// The camera the image is read with: the true one, miscalibrated by the spec's fixed
    /// errors or by this episode's draw.
    pub(super) believed: Camera,
    /// The target as the controller is told it: R^ in place of R.
    pub(super) known: Target,
    pub(super) k: usize,
    pub(super) done: bool,
    /// The observation the controller was last given.
    pub(super) last: Observation,
    /// ||e|| of the newest image, without its pixel noise: what success and reward read.
    pub(super) e_norm: f64,
    /// Images taken but not yet given to the controller (`image_latency` of them, oldest first).
    pub(super) pending_images: VecDeque<Observation>,
    pub(super) image_latency: usize,
    /// Commands sent but not yet applied (`command_latency` of them, oldest first).
    pub(super) pending_commands: VecDeque<Vec<f64>>,
    /// The true pose's approach to the settle tolerance (v2; None at v1).
    pub(super) settling: Option<Settling>,
}

/// The observation an episode holds until its first image is read.
pub(super) fn empty_observation() -> Observation {
    Observation {
        s: Vec::new(),
        s_star: Vec::new(),
        q: Vec::new(),
        view: View {
            camera: Camera::default(),
            points: Vec::new(),
            ball: None,
            pose: Pose::identity(),
        },
        depths: Vec::new(),
    }
}

/// FNV-1a over the bits of the step count, the camera pose, the joint state and s, then of the
/// images and commands still in flight (none without latency), then (v2) of the settle state:
/// equal hashes mean the same episode state, across runs, processes and transports.
pub(super) fn state_hash(ep: &Episode) -> u64 {
    let mut h = Fnv1a::default();
    h.write(&(ep.k as u64).to_le_bytes());
    let m = ep.plant.camera_pose().to_homogeneous();
    let joints: &[&[f64]] = match &ep.plant {
        Plant::Free(_) => &[],
        Plant::Arm(a) => &[a.q(), a.q_dot()],
    };
    let in_flight = ep.pending_images.iter().flat_map(|o| &o.s);
    let commands = ep.pending_commands.iter().flatten();
    for x in m
        .iter()
        .chain(joints.iter().flat_map(|j| j.iter()))
        .chain(&ep.last.s)
        .chain(in_flight)
        .chain(commands)
    {
        h.write(&x.to_bits().to_le_bytes());
    }
    if let Some(s) = &ep.settling {
        s.hash_into(&mut h);
    }
    h.0
}
