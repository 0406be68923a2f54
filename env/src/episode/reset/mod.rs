//! How an episode starts: the reset options, then a start drawn from the spec's distribution
//! (`draw`), placed on the plant (`place`) and rejected until the target is fully in view; or an
//! explicit start taken as it is, if it is valid. Scenario start distributions plug in here.

mod draw;
pub(super) mod options;
mod perturb;
mod place;

pub(super) use place::home_of;

use super::env::Env;
use super::error::EnvError;
use super::oracle::Oracle;
use super::settle::Settling;
use super::state::{Episode, Plant, empty_observation};
use crate::camera::{Camera, View};
use crate::geometry::{Pose, PoseVector};
use crate::plant::{Arm, FreeCamera};
use crate::scenario::{MAX_PIXEL_NOISE, PlantSpec};
use options::{PreparedReset, ResetOptions};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;

/// Seeded draws give up after this many rejected initial poses of a free camera (a pose and a
/// projection each): a wide tier keeps about one draw in a hundred, so a thousand failed one
/// reset in a few hundred...
const MAX_DRAWS: usize = 100_000;

/// ... and after this many of an arm, each of which solves IK: what bounds the work of a reset
/// whose draws are all refused.
const MAX_ARM_DRAWS: usize = 1000;

/// ... or after this many in view, each of which may cost a certification run: what bounds the
/// work of a reset whose starts are seen but never certified.
const MAX_IN_VIEW: usize = 1000;

impl Env {
    /// The episode a reset would start, worked out without touching the env: a vector env
    /// prepares every member's reset before it applies any, so that one refusal moves nothing.
    pub fn prepare_reset(&self, seed: Option<u64>, options: &ResetOptions) -> Result<PreparedReset, EnvError> {
        let noise = options.pixel_noise.unwrap_or(self.spec.pixel_noise);
        if !(0.0..=MAX_PIXEL_NOISE).contains(&noise) {
            return Err(EnvError::BadOptions("pixel_noise must be in [0, 100] px".into()));
        }
        if options.q.is_some() && self.arm_model.is_none() {
            return Err(EnvError::BadOptions("q applies to an arm".into()));
        }
        if options.q.is_some() && options.initial.is_some() {
            return Err(EnvError::BadOptions("give q or initial, not both".into()));
        }
        for p in [&options.initial, &options.desired].into_iter().flatten() {
            if !p.t.iter().chain(&p.tu).all(|x| x.is_finite()) {
                return Err(EnvError::BadOptions("poses must be finite".into()));
            }
        }
        let mut rng = match (seed, &self.rng) {
            (Some(s), _) => ChaCha8Rng::seed_from_u64(s),
            (None, Some(r)) => r.clone(),
            (None, None) => ChaCha8Rng::from_os_rng(),
        };
        let episode = start(self, &mut rng, options, noise)?;
        Ok(PreparedReset { rng, episode })
    }
}

/// The first state of an episode: the desired view, the plant, and an initial pose drawn (and
/// redrawn while rejected) or given.
fn start(env: &Env, rng: &mut ChaCha8Rng, options: &ResetOptions, noise: f64) -> Result<Episode, EnvError> {
    let spec = &env.spec;
    let c_t_o_desired = options.desired.unwrap_or(spec.desired).to_pose();
    if c_t_o_desired.translation.vector.norm() > spec.max_range {
        return Err(EnvError::BadOptions(
            "the desired pose is farther from the target than max_range".into(),
        ));
    }
    // This episode's calibration, radius and latency: drawn first, and only for a spec that
    // asks (v1 draws stay as they were).
    let (mut drawn, (mut reference, mut desired_depths, mut s_star)) = match &spec.perturbations {
        Some(p) => perturb::draw_readable(p, env, &c_t_o_desired, rng)?,
        None => {
            let drawn = perturb::Drawn {
                believed: env.believed,
                known: env.told_target(),
                image_latency: 0,
            };
            let desired = env
                .desired_at(&c_t_o_desired, &drawn.believed, &drawn.known)
                .map_err(EnvError::BadOptions)?;
            (drawn, desired)
        }
    };
    let command_latency =
        spec.perturbations.map_or(0, |p| p.command_latency) + spec.fixed_errors.map_or(0, |f| f.command_latency);
    let w_t_o = env.w_t_desired * c_t_o_desired;
    let (mut plant, home) = match (&spec.plant, &env.arm_model) {
        (PlantSpec::FreeCamera { dt }, _) => (Plant::Free(FreeCamera::new(env.w_t_desired, *dt)), vec![]),
        (PlantSpec::Arm(config), Some(model)) => {
            let home = home_of(config.home.as_deref(), &config.urdf, model.dof())?;
            let obstacles = [place::target_obstacle(&env.target, &w_t_o)];
            let arm = Arm::new(model.clone(), (**config).clone(), &obstacles, &home)
                .map_err(|e| EnvError::Spec(e.to_string()))?;
            (Plant::Arm(Box::new(arm)), home)
        }
        (PlantSpec::Arm(_), None) => unreachable!("an arm spec has a model"),
    };
    // Where the episode starts: the target in view, `margin` px inside the border for draws.
    let explicit = options.initial.is_some() || options.q.is_some();
    let m = if explicit { 0.0 } else { spec.initial.margin };
    let inner = shrunk(&env.truth, m);
    // Whether this start must lie near the visibility boundary: decided once per reset, and
    // only drawn for a spec that asks (v1 draws stay as they were).
    let near = match spec.initial.near_boundary {
        Some(n) if !explicit => rng.random_bool(n.share).then_some(n.within),
        _ => None,
    };
    // Likewise whether a joint-space start must have a joint near a limit.
    let joints = spec.initial.joints.as_ref().filter(|_| !explicit);
    let near_limit = joints.and_then(|j| rng.random_bool(j.near_limit_share).then_some(j.near_limit));
    let mut why = String::new();
    let mut in_view = 0;
    let draws = match (&plant, explicit) {
        (_, true) => 1,
        // A joint draw needs no IK: it costs what a free camera's does.
        (Plant::Arm(_), false) if joints.is_some() => MAX_DRAWS,
        (Plant::Arm(_), false) => MAX_ARM_DRAWS,
        (Plant::Free(_), false) => MAX_DRAWS,
    };
    for _ in 0..draws {
        if in_view == MAX_IN_VIEW {
            break;
        }
        let placed = match (&mut plant, &options.q, joints) {
            (Plant::Arm(arm), Some(q), _) => place::place_joints(arm, q),
            (Plant::Arm(arm), None, Some(j)) => {
                let limits = &arm.model().limits;
                let q = draw::draw_joints(j, &home, limits, rng);
                match near_limit {
                    Some(within) if !draw::near_a_limit(&q, limits, within) => {
                        Err(format!("no joint is within {within} rad of a limit"))
                    }
                    _ => place::place_joints(arm, &q),
                }
            }
            (plant, _, _) => {
                let c_star_t_c = match options.initial {
                    Some(p) => p.to_pose(),
                    None => draw::draw(&spec.initial, rng),
                };
                place::place_camera(plant, &(env.w_t_desired * c_star_t_c))
            }
        };
        match placed
            .and_then(|_| {
                let c_t_o = plant.camera_pose().inverse() * w_t_o;
                View::capture(&inner, &inner, &c_t_o, &env.target)
                    .map(|_| ())
                    .map_err(|e| format!("target not visible: {e}"))?;
                match near {
                    Some(within) if View::capture(&shrunk(&inner, within), &inner, &c_t_o, &env.target).is_ok() => {
                        Err(format!("the target is more than {within} px inside the border"))
                    }
                    _ => Ok(()),
                }
            })
            .inspect(|_| in_view += 1)
            .and_then(|_| match &env.oracle {
                Some(oracle) if !explicit => certify(oracle.as_ref(), &plant, env.w_t_desired, options.desired),
                _ => Ok(()),
            }) {
            Ok(()) => {
                let mut episode = Episode {
                    plant,
                    w_t_o,
                    reference,
                    s_star,
                    desired_depths,
                    pixel_noise: noise,
                    believed: drawn.believed,
                    known: drawn.known,
                    k: 0,
                    done: false,
                    last: empty_observation(),
                    e_norm: f64::NAN,
                    pending_images: VecDeque::with_capacity(drawn.image_latency + 1),
                    image_latency: drawn.image_latency,
                    pending_commands: std::iter::repeat_n(vec![0.0; env.action_bounds().len()], command_latency)
                        .collect(),
                    settling: spec.settle.map(|s| Settling::new(s, spec.dt())),
                };
                // The controller's camera and radius may be wrong: a start whose image it cannot
                // read (a mark seen on the ball's rim) is rejected like one out of view.
                match env.observe(&episode, rng) {
                    Ok(observed) => {
                        (episode.last, episode.e_norm) = observed;
                        return Ok(episode);
                    }
                    Err(e) => why = format!("the feature cannot be computed: {e}"),
                }
                // Take back what the next draw reuses.
                (plant, reference, s_star, desired_depths, drawn.known) = (
                    episode.plant,
                    episode.reference,
                    episode.s_star,
                    episode.desired_depths,
                    episode.known,
                );
            }
            Err(e) => why = e,
        }
    }
    Err(if explicit {
        EnvError::BadOptions(why)
    } else {
        EnvError::NoInitialPose(format!("every draw rejected ({in_view} in view); last: {why}"))
    })
}

/// The camera's image less a border of `m` px.
fn shrunk(camera: &Camera, m: f64) -> Camera {
    let mut inner = *camera;
    inner.intrinsics.u0 -= m;
    inner.intrinsics.v0 -= m;
    inner.width -= 2.0 * m;
    inner.height -= 2.0 * m;
    inner
}

/// Whether the privileged reference (`oracle`) reaches the desired pose from the start the plant
/// is in, given to it as an explicit start.
fn certify(oracle: &dyn Oracle, plant: &Plant, w_t_desired: Pose, desired: Option<PoseVector>) -> Result<(), String> {
    let start = match plant {
        Plant::Arm(arm) => ResetOptions {
            q: Some(arm.q().to_vec()),
            desired,
            ..Default::default()
        },
        Plant::Free(camera) => ResetOptions {
            initial: Some(PoseVector::from_pose(&(w_t_desired.inverse() * camera.w_t_c))),
            desired,
            ..Default::default()
        },
    };
    oracle.certify(&start)
}
