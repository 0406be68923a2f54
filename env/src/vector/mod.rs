//! n envs of one spec stepped together, with gymnasium's vector-env autoreset modes: the one
//! implementation behind the server's /v1/batches and Python's in-process vector env. Members
//! are stepped in parallel, in fixed chunks, on the crew (`crew`): the caller steps the first
//! chunk, and any chunk a busy core's worker has not started.

mod crew;

use crate::episode::{Env, EnvError, Info, PreparedReset, ResetOptions};
use crate::plant::Dynamics;
use crate::scenario::{EnvSpec, PlantSpec};
use serde::{Deserialize, Serialize};
use std::sync::{Mutex, PoisonError};

/// What happens to a member whose episode ended (gymnasium's `AutoresetMode`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Autoreset {
    /// The next step resets it (its action is ignored; reward 0, not done).
    #[default]
    NextStep,
    /// It is reset within the step that ended it; the final obs and info go in its info.
    SameStep,
    /// It waits for a reset with a mask that selects it.
    Disabled,
}

/// Why a vector call was refused; nothing moved.
#[derive(Debug, thiserror::Error)]
pub enum VectorError {
    #[error("{what}: {expected} expected, got {got}")]
    Length {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("give seeds or seed, not both")]
    SeedsAndSeed,
    #[error("seed {0}: member i gets seed + i, which passes 2^64 - 1 for {1} members")]
    SeedRange(u64, usize),
    #[error("member {0} has never been reset; it must be in the mask")]
    NeverReset(usize),
    #[error("reset the vector env before stepping it")]
    NotReset,
    #[error("member {0}'s episode is over; reset it (mask) before stepping")]
    EpisodeOver(usize),
    #[error("member {0}: {1}")]
    Member(usize, EnvError),
}

/// One member after a reset: its observation, and its info where it was reset.
pub type MemberReset = (Vec<f32>, Option<Info>);

/// One member after a step.
#[derive(Clone, Debug)]
pub struct MemberStep {
    pub obs: Vec<f32>,
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    pub info: Info,
    /// `same_step`: the last observation and info of the episode that just ended.
    pub final_obs: Option<Vec<f32>>,
    pub final_info: Option<Info>,
}

pub struct VectorEnv {
    envs: Vec<Env>,
    mode: Autoreset,
    /// Members whose episode ended at the last step.
    ended: Vec<bool>,
    /// Members per chunk at least: a free-camera step is too short to be worth a thread of its own.
    min_len: usize,
    /// Keep the crew's workers awake between steps (`keep_warm`).
    keep_warm: bool,
    /// Threads a step uses at most, the caller's included (`set_threads`).
    threads: usize,
    /// The last step's results, one per member, lent to the caller until the next step. Each is
    /// replaced, and the one before it dropped, on the thread that steps that member, which
    /// made it, so that glibc's per-thread caches get back what they gave (results freed on the
    /// caller's thread measurably slowed the step).
    last: Vec<MemberStep>,
    /// A member's refusal at the last step, taken when the step returns.
    failed: Vec<Option<EnvError>>,
}

/// Chunks per thread in a step: more lets a thread that the scheduler puts off lose less of the
/// step; fewer keeps the claims cheap.
const CHUNKS_PER_THREAD: usize = 4;

/// The most members one vector env takes: each step's work, and each member's world (64 KiB
/// for an arm), is bounded.
pub const MAX_MEMBERS: usize = 1024;

/// The most Rapier solver passes one vector step may ask for, over its members: 1024 members
/// of the ArmDynamic envs take one each; a member that asks for 1000 a period (the most one
/// may) leaves room for 15 others.
pub const MAX_STEP_PASSES: usize = 16 * 1024;

/// The largest seed a reset of `members` envs takes: gymnasium gives member i the seed
/// seed + i, and past 2^64 - 1 there is no such seed. Every transport checks seeds with it.
pub fn max_seed(members: usize) -> u64 {
    u64::MAX - (members.max(1) as u64 - 1)
}

impl VectorEnv {
    /// `n` members (1..=`MAX_MEMBERS`) of `spec`.
    pub fn new(spec: EnvSpec, n: usize, mode: Autoreset) -> Result<Self, EnvError> {
        if !(1..=MAX_MEMBERS).contains(&n) {
            return Err(EnvError::Spec(format!(
                "a vector env has 1..={MAX_MEMBERS} members, not {n}"
            )));
        }
        let passes = match &spec.plant {
            PlantSpec::Arm(a) if a.dynamics == Dynamics::Dynamic => a.substeps() * a.solver_iterations,
            _ => 0,
        };
        if n * passes > MAX_STEP_PASSES {
            return Err(EnvError::Spec(format!(
                "{n} members of {passes} solver passes a period each pass the {MAX_STEP_PASSES} a vector step may take"
            )));
        }
        let min_len = match spec.plant {
            PlantSpec::FreeCamera { .. } => 8,
            PlantSpec::Arm(_) => 1,
        };
        let first = Env::new(spec)?;
        let mut envs: Vec<Env> = (1..n).map(|_| first.twin()).collect();
        envs.insert(0, first);
        Ok(Self {
            envs,
            mode,
            ended: vec![false; n],
            min_len,
            keep_warm: false,
            threads: usize::MAX,
            last: (0..n).map(|_| MemberStep::unset()).collect(),
            failed: (0..n).map(|_| None).collect(),
        })
    }

    /// Keeps the crew's workers awake for 0.3 ms after each step (`crew.rs`), spinning and then
    /// yielding, so that the next step finds them running: for a caller that steps back to back
    /// (a training loop, a client's batch requests). Off, they park after each step.
    pub fn keep_warm(&mut self, on: bool) {
        self.keep_warm = on;
    }

    /// Steps on at most `threads` threads, the caller's included (EnvPool's `num_threads`);
    /// 0 means every core's. One thread steps every member on the caller's.
    pub fn set_threads(&mut self, threads: usize) {
        self.threads = if threads == 0 { usize::MAX } else { threads };
    }

    /// The threads a step uses: the crew's workers and the caller, at most `set_threads`.
    pub fn threads(&self) -> usize {
        (crew::workers() + 1).min(self.threads)
    }

    pub fn len(&self) -> usize {
        self.envs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    pub fn mode(&self) -> Autoreset {
        self.mode
    }

    pub fn envs(&self) -> &[Env] {
        &self.envs
    }

    /// The seeds of a reset: one per member, or `seed + i` for member i, or none.
    pub fn seeds(&self, seeds: Option<&[u64]>, seed: Option<u64>) -> Result<Vec<Option<u64>>, VectorError> {
        let n = self.len();
        match (seeds, seed) {
            (Some(_), Some(_)) => Err(VectorError::SeedsAndSeed),
            (Some(v), None) if v.len() != n => Err(VectorError::Length {
                what: "seeds",
                expected: n,
                got: v.len(),
            }),
            (Some(v), None) => Ok(v.iter().map(|s| Some(*s)).collect()),
            (None, Some(s)) if s > max_seed(n) => Err(VectorError::SeedRange(s, n)),
            (None, Some(s)) => Ok((0..n as u64).map(|i| Some(s + i)).collect()),
            (None, None) => Ok(vec![None; n]),
        }
    }

    /// gymnasium's vector reset: every member, or those the mask selects. Gives each member's
    /// observation and, where it was reset, its info. Every selected member's reset is worked
    /// out before any is applied: a refusal (the first selected member's) moves none.
    pub fn reset(
        &mut self,
        seeds: &[Option<u64>],
        options: &ResetOptions,
        mask: Option<&[bool]>,
    ) -> Result<Vec<MemberReset>, VectorError> {
        let n = self.len();
        let all = vec![true; n];
        let mask = mask.unwrap_or(&all);
        if seeds.len() != n || mask.len() != n {
            let (what, got) = if seeds.len() != n {
                ("seeds", seeds.len())
            } else {
                ("mask", mask.len())
            };
            return Err(VectorError::Length { what, expected: n, got });
        }
        if let Some(i) = (0..n).find(|i| !mask[*i] && self.envs[*i].last_observation().is_none()) {
            return Err(VectorError::NeverReset(i));
        }
        let mut prepared = Vec::with_capacity(n);
        for i in 0..n {
            prepared.push(match mask[i] {
                true => Some(
                    self.envs[i]
                        .prepare_reset(seeds[i], options)
                        .map_err(|e| VectorError::Member(i, e))?,
                ),
                false => None,
            });
        }
        Ok(prepared
            .into_iter()
            .enumerate()
            .map(|(i, p)| match p {
                Some(p) => {
                    let (o, info) = self.envs[i].apply_reset(p);
                    self.ended[i] = false;
                    (o.vector(), Some(info))
                }
                None => (
                    self.envs[i].last_observation().map(|o| o.vector()).unwrap_or_default(),
                    None,
                ),
            })
            .collect())
    }

    /// gymnasium's vector step, the members in parallel. Checked in full before any member moves.
    /// The results are the vector env's own until the next step (see `last`).
    pub fn step(&mut self, actions: &[Vec<f64>]) -> Result<&[MemberStep], VectorError> {
        self.step_while(actions, || {})
    }

    /// `step`, running `meanwhile` on the calling thread once the other threads have their
    /// members and before it steps its own (not at all if the actions are refused): work that
    /// does not need the members' results overlaps their step instead of following it. Python
    /// makes the step's arrays there.
    pub fn step_while(&mut self, actions: &[Vec<f64>], meanwhile: impl FnOnce()) -> Result<&[MemberStep], VectorError> {
        let n = self.len();
        if actions.len() != n {
            return Err(VectorError::Length {
                what: "actions",
                expected: n,
                got: actions.len(),
            });
        }
        for (i, env) in self.envs.iter().enumerate() {
            let waiting = self.mode == Autoreset::NextStep && self.ended[i];
            match env.status() {
                "running" => env.check_action(&actions[i]).map_err(|e| VectorError::Member(i, e))?,
                // Its action is ignored: the step resets it.
                _ if waiting => {}
                "needs_reset" => return Err(VectorError::NotReset),
                _ => return Err(VectorError::EpisodeOver(i)),
            }
        }
        let mode = self.mode;
        // A few chunks per thread, each thread's own run of them stepped by it from step to step
        // (the members' state stays in its core's cache), so that a thread kept off its core
        // loses its chunks to the others a few at a time (crew.rs).
        let threads = self.threads();
        let chunk = self.min_len.max(n.div_ceil(threads * CHUNKS_PER_THREAD));
        if mode == Autoreset::NextStep && self.ended.contains(&true) {
            self.autoreset(chunk)?;
        }
        let ended = &self.ended;
        let parts = self
            .envs
            .chunks_mut(chunk)
            .zip(self.last.chunks_mut(chunk))
            .zip(self.failed.chunks_mut(chunk))
            .enumerate()
            .map(|(k, ((envs, outs), failed))| (k * chunk, envs, outs, failed));
        let work = |(start, envs, outs, failed): Chunk<'_>| {
            for (j, ((env, out), failed)) in envs.iter_mut().zip(outs.iter_mut()).zip(failed.iter_mut()).enumerate() {
                if mode == Autoreset::NextStep && ended[start + j] {
                    // Reset by `autoreset`: its result is in place.
                    continue;
                }
                match step_member(env, &actions[start + j], mode) {
                    // The result it replaces is dropped here, on the thread that made it.
                    Ok(m) => *out = m,
                    Err(e) => *failed = Some(e),
                }
            }
        };
        in_parallel(threads, self.keep_warm, parts, &work, meanwhile);
        // Only a same_step reset that finds no initial pose can fail here, after every member
        // stepped (which members end is only known then): the step is refused, that member's
        // episode is over (a vector reset brings it back), and the other members' results of
        // this step are not handed out.
        let mut refused = None;
        for (i, (failed, m)) in self.failed.iter_mut().zip(&self.last).enumerate() {
            match failed.take() {
                Some(e) => {
                    refused.get_or_insert(VectorError::Member(i, e));
                }
                None => self.ended[i] = m.terminated || m.truncated,
            }
        }
        match refused {
            Some(e) => Err(e),
            None => Ok(&self.last),
        }
    }

    /// `next_step`'s autoresets of the members that ended at the last step: all worked out (on
    /// the threads that step those members) before any is applied, so that one that finds no
    /// initial pose refuses the step with nothing moved; the next step tries it again, and a
    /// vector reset with a seed gets the member out. Each reset's result is its member's result
    /// of this step.
    fn autoreset(&mut self, chunk: usize) -> Result<(), VectorError> {
        let threads = self.threads();
        let mut next: Vec<Option<Prepared>> = self.envs.iter().map(|_| None).collect();
        let parts = self
            .envs
            .chunks_mut(chunk)
            .zip(self.ended.chunks(chunk))
            .zip(next.chunks_mut(chunk))
            .map(|((envs, ended), next)| (envs, ended, next));
        let work = |(envs, ended, next): (&mut [Env], &[bool], &mut [Option<Prepared>])| {
            for ((env, ended), next) in envs.iter().zip(ended).zip(next) {
                if *ended {
                    *next = Some(env.prepare_reset(None, &ResetOptions::default()));
                }
            }
        };
        in_parallel(threads, self.keep_warm, parts, &work, || {});
        let mut ready = Vec::new();
        for (i, p) in next.into_iter().enumerate() {
            if let Some(p) = p {
                ready.push((i, p.map_err(|e| VectorError::Member(i, e))?));
            }
        }
        for (i, p) in ready {
            let (o, info) = self.envs[i].apply_reset(p);
            self.last[i] = MemberStep {
                obs: o.vector(),
                reward: 0.0,
                terminated: false,
                truncated: false,
                info,
                final_obs: None,
                final_info: None,
            };
        }
        Ok(())
    }
}

/// Runs `work` on every part at the same time on the crew: part 0 on the calling thread, after
/// `meanwhile`; the others on up to `threads - 1` workers, or here when no worker has started
/// them by the time part 0 is done.
fn in_parallel<P: Send>(
    threads: usize,
    warm: bool,
    parts: impl ExactSizeIterator<Item = P>,
    work: &(impl Fn(P) + Sync),
    meanwhile: impl FnOnce(),
) {
    let parts: Vec<_> = parts.map(|p| Mutex::new(Some(p))).collect();
    let job = |k: usize| {
        let part = parts[k].lock().unwrap_or_else(PoisonError::into_inner).take();
        if let Some(p) = part {
            work(p);
        }
    };
    crew::run(parts.len(), threads, warm, &job, meanwhile);
}

/// A member's autoreset, worked out (or refused).
type Prepared = Result<PreparedReset, EnvError>;

/// One thread's share of a step: the index of its first member, its members, their results,
/// their refusals.
type Chunk<'a> = (usize, &'a mut [Env], &'a mut [MemberStep], &'a mut [Option<EnvError>]);

impl MemberStep {
    /// What `last` holds before a member's first step; never lent out.
    fn unset() -> Self {
        Self {
            obs: Vec::new(),
            reward: 0.0,
            terminated: false,
            truncated: false,
            info: Info {
                step: 0,
                e2: 0.0,
                reason: None,
                is_success: false,
                action_clipped: false,
                arm: None,
                state_hash: 0,
                spec_hash: 0,
                settle: None,
            },
            final_obs: None,
            final_info: None,
        }
    }
}

/// Steps one member under the autoreset mode (next_step resets are done before the step).
fn step_member(env: &mut Env, action: &[f64], mode: Autoreset) -> Result<MemberStep, EnvError> {
    let s = env.step(action)?;
    let mut m = MemberStep {
        obs: s.obs.vector(),
        reward: s.reward,
        terminated: s.terminated,
        truncated: s.truncated,
        info: s.info,
        final_obs: None,
        final_info: None,
    };
    if mode == Autoreset::SameStep && (s.terminated || s.truncated) {
        let (o, reset_info) = env.reset(None, &ResetOptions::default())?;
        m.final_obs = Some(std::mem::replace(&mut m.obs, o.vector()));
        m.final_info = Some(std::mem::replace(&mut m.info, reset_info));
    }
    Ok(m)
}
