//! The session store, for sessions, batches and evaluations alike: each one's env is owned by one
//! `Mutex`, locked only on blocking threads; the map itself is locked only to look a session up.
//! Idle sessions expire after a TTL (renewed by every request), every session after an absolute
//! age; the count is capped.

use super::error::ApiError;
use crate::db::RunController;
use axum::http::StatusCode;
use servoarena_env::eval::Evaluation;
use servoarena_env::task::{Env, VectorEnv};
use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime};

/// A session id: 128 random bits, as 32 hex digits on the wire.
pub type SessionId = u128;

pub fn parse_id(text: &str) -> Result<SessionId, ApiError> {
    let unknown = || ApiError::not_found("unknown_session", format!("no session {text:?}"));
    // 32 hex digits exactly (from_str_radix alone would take a sign).
    if text.len() != 32 || !text.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err(unknown());
    }
    u128::from_str_radix(text, 16).map_err(|_| unknown())
}

pub fn format_id(id: SessionId) -> String {
    format!("{id:032x}")
}

/// The limits the store enforces.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    pub idle_ttl: Duration,
    pub max_age: Duration,
    pub max_sessions: usize,
}

/// The most envs the sessions may hold together: a batch holds n, each with its own world
/// (about 50 KiB an arm), so the session count alone does not bound the memory.
pub const MAX_ENVS: usize = 8192;

/// One client's env, or a batch of envs stepped together.
pub struct Session {
    pub env: SessionEnv,
    pub env_id: String,
    /// Step requests over the session's life.
    pub steps: u64,
}

/// What a session steps: one env, a batch, or a scored evaluation's env.
pub enum SessionEnv {
    Single(Box<Env>),
    Batch(VectorEnv),
    /// A scored evaluation: the server's seeds, the client's actions.
    Evaluation(Box<ScoredEvaluation>),
}

/// An evaluation in progress, and what its run will record.
pub struct ScoredEvaluation {
    /// Its row in the database's `evaluations` table.
    pub row: i64,
    pub evaluation: Evaluation,
    /// The client, as the leaderboard will name it.
    pub controller: RunController,
    pub started_at: f64,
    /// Set once the complete run is stored.
    pub run_id: Option<i64>,
}

/// The three kinds of session, each served by its own routes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Single,
    Batch,
    Evaluation,
}

impl Kind {
    fn of(env: &SessionEnv) -> Self {
        match env {
            SessionEnv::Single(_) => Kind::Single,
            SessionEnv::Batch(_) => Kind::Batch,
            SessionEnv::Evaluation(_) => Kind::Evaluation,
        }
    }

    /// The 404 a route of this kind gives for an id of another kind.
    fn mismatch(self, got: Kind) -> ApiError {
        let (code, want) = match self {
            Kind::Single => ("unknown_session", "a session"),
            Kind::Batch => ("unknown_batch", "a batch"),
            Kind::Evaluation => ("unknown_evaluation", "an evaluation"),
        };
        let route = match got {
            Kind::Single => "/v1/sessions/{session_id}",
            Kind::Batch => "/v1/batches/{batch_id}",
            Kind::Evaluation => "/v1/evaluations/{evaluation_id}",
        };
        ApiError::not_found(code, format!("this id is not {want}: use {route}"))
    }
}

impl Session {
    pub fn single(env: Env, env_id: String) -> Self {
        Self {
            env: SessionEnv::Single(Box::new(env)),
            env_id,
            steps: 0,
        }
    }

    /// The env of a single session (`lock_kind(.., Kind::Single)` checked the kind).
    pub fn single_env(&mut self) -> &mut Env {
        match &mut self.env {
            SessionEnv::Single(e) => e,
            _ => unreachable!("lock_kind checked that this is a single session"),
        }
    }

    /// The envs of a batch (`lock_kind(.., Kind::Batch)` checked the kind).
    pub fn batch(&mut self) -> &mut VectorEnv {
        match &mut self.env {
            SessionEnv::Batch(b) => b,
            _ => unreachable!("lock_kind checked that this is a batch"),
        }
    }

    /// The evaluation (`lock_kind(.., Kind::Evaluation)` checked the kind).
    pub fn evaluation(&mut self) -> &mut ScoredEvaluation {
        match &mut self.env {
            SessionEnv::Evaluation(e) => e,
            _ => unreachable!("lock_kind checked that this is an evaluation"),
        }
    }

    /// needs_reset, running or done (of the first member, for a batch).
    pub fn status(&self) -> &'static str {
        match &self.env {
            SessionEnv::Single(e) => e.status(),
            SessionEnv::Batch(b) => b.envs()[0].status(),
            SessionEnv::Evaluation(e) => e.evaluation.env().status(),
        }
    }
}

/// The session locked, if it is of the kind the route serves; a poisoned lock is taken over (the
/// env state is whole after any refused call).
pub fn lock_kind(session: &Mutex<Session>, kind: Kind) -> Result<std::sync::MutexGuard<'_, Session>, ApiError> {
    let g = session.lock().unwrap_or_else(|p| p.into_inner());
    let got = Kind::of(&g.env);
    if got == kind { Ok(g) } else { Err(kind.mismatch(got)) }
}

struct Slot {
    session: Arc<Mutex<Session>>,
    /// Fixed for the session's life: read here without locking the session.
    kind: Kind,
    /// Its envs (a batch's members).
    envs: usize,
    created: Instant,
    last_used: Instant,
}

/// Why a session is gone (410).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Gone {
    Idle,
    MaxAge,
    Deleted,
    /// An evaluation whose token was revoked.
    Revoked,
}

impl Gone {
    fn message(self) -> &'static str {
        match self {
            Gone::Idle => "the session expired: no request within its idle TTL",
            Gone::MaxAge => "the session expired: it reached the maximum session age",
            Gone::Deleted => "the session was deleted",
            Gone::Revoked => "the evaluation ended: its token was revoked",
        }
    }
}

/// Remember this many ended sessions, so that they answer 410 rather than 404.
const REMEMBERED: usize = 100_000;

pub struct Store {
    slots: Mutex<HashMap<SessionId, Slot>>,
    gone: Mutex<(HashMap<SessionId, Gone>, VecDeque<SessionId>)>,
    /// Evaluations that expired, until the reaper records them (`take_expired_evaluations`).
    expired_evaluations: Mutex<Vec<Arc<Mutex<Session>>>>,
    pub limits: Limits,
}

impl Store {
    pub fn new(limits: Limits) -> Self {
        Self {
            slots: Mutex::new(HashMap::new()),
            gone: Mutex::new((HashMap::new(), VecDeque::new())),
            expired_evaluations: Mutex::new(Vec::new()),
            limits,
        }
    }

    fn lock_slots(&self) -> std::sync::MutexGuard<'_, HashMap<SessionId, Slot>> {
        self.slots.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Keeps an expired evaluation for the reaper, which records how it ended.
    fn expired_evaluation(&self, slot: Slot) {
        if slot.kind == Kind::Evaluation {
            self.expired_evaluations
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .push(slot.session);
        }
    }

    /// The evaluations that expired since the last call.
    pub fn take_expired_evaluations(&self) -> Vec<Arc<Mutex<Session>>> {
        std::mem::take(&mut *self.expired_evaluations.lock().unwrap_or_else(|p| p.into_inner()))
    }

    fn bury(&self, id: SessionId, why: Gone) {
        let mut g = self.gone.lock().unwrap_or_else(|p| p.into_inner());
        if g.0.insert(id, why).is_none() {
            g.1.push_back(id);
            if g.1.len() > REMEMBERED
                && let Some(old) = g.1.pop_front()
            {
                g.0.remove(&old);
            }
        }
    }

    fn gone(&self, id: SessionId) -> Option<Gone> {
        self.gone.lock().unwrap_or_else(|p| p.into_inner()).0.get(&id).copied()
    }

    /// Adds a session; 429 with Retry-After when the store is full.
    pub fn insert(&self, session: Session) -> Result<SessionId, ApiError> {
        self.reap();
        let mut slots = self.lock_slots();
        let envs = match &session.env {
            SessionEnv::Batch(b) => b.len(),
            _ => 1,
        };
        let held: usize = slots.values().map(|s| s.envs).sum();
        if held + envs > MAX_ENVS {
            let mut e = ApiError::new(
                StatusCode::TOO_MANY_REQUESTS,
                "too_many_envs",
                format!("the sessions hold {held} of the server's {MAX_ENVS} envs; this one needs {envs}"),
            );
            e.retry_after = Some(self.limits.idle_ttl.as_secs().clamp(1, 60));
            return Err(e);
        }
        if slots.len() >= self.limits.max_sessions {
            let mut e = ApiError::new(
                StatusCode::TOO_MANY_REQUESTS,
                "too_many_sessions",
                format!(
                    "the server holds its maximum of {} sessions; delete one or retry later",
                    self.limits.max_sessions
                ),
            );
            e.retry_after = Some(self.limits.idle_ttl.as_secs().clamp(1, 60));
            return Err(e);
        }
        let id = loop {
            let id: SessionId = rand::random();
            if !slots.contains_key(&id) && self.gone(id).is_none() {
                break id;
            }
        };
        let now = Instant::now();
        slots.insert(
            id,
            Slot {
                kind: Kind::of(&session.env),
                envs,
                session: Arc::new(Mutex::new(session)),
                created: now,
                last_used: now,
            },
        );
        Ok(id)
    }

    fn expired(&self, slot: &Slot, now: Instant) -> Option<Gone> {
        if now.duration_since(slot.created) > self.limits.max_age {
            Some(Gone::MaxAge)
        } else if now.duration_since(slot.last_used) > self.limits.idle_ttl {
            Some(Gone::Idle)
        } else {
            None
        }
    }

    /// Open sessions, batches and evaluations.
    pub fn len(&self) -> usize {
        self.lock_slots().len()
    }

    /// The session, its idle TTL renewed; 404 if it never existed, 410 if it is gone.
    pub fn get(&self, id: SessionId) -> Result<Arc<Mutex<Session>>, ApiError> {
        let now = Instant::now();
        let mut slots = self.lock_slots();
        if let Some(slot) = slots.get_mut(&id) {
            match self.expired(slot, now) {
                None => {
                    slot.last_used = now;
                    return Ok(slot.session.clone());
                }
                Some(why) => {
                    let slot = slots.remove(&id);
                    drop(slots);
                    self.bury(id, why);
                    slot.into_iter().for_each(|s| self.expired_evaluation(s));
                    return Err(gone_error(why));
                }
            }
        }
        drop(slots);
        Err(match self.gone(id) {
            Some(why) => gone_error(why),
            None => ApiError::not_found("unknown_session", format!("no session {}", format_id(id))),
        })
    }

    /// Unix time (s) at which the session expires if no request comes.
    pub fn expires_at(&self, id: SessionId) -> Option<f64> {
        let slots = self.lock_slots();
        let slot = slots.get(&id)?;
        let idle = slot.last_used + self.limits.idle_ttl;
        let age = slot.created + self.limits.max_age;
        let at = idle.min(age);
        let left = at.saturating_duration_since(Instant::now());
        let unix = SystemTime::now()
            .duration_since(SystemTime::UNIX_EPOCH)
            .unwrap_or_default();
        Some((unix + left).as_secs_f64())
    }

    /// Deletes a session of `kind`; deleting a deleted or expired one is not an error, an id of
    /// another kind is (404, naming its route).
    pub fn remove(&self, id: SessionId, kind: Kind) -> Result<(), ApiError> {
        let removed = {
            let mut slots = self.lock_slots();
            match slots.get(&id).map(|s| s.kind) {
                Some(got) if got != kind => return Err(kind.mismatch(got)),
                Some(_) => slots.remove(&id).is_some(),
                None => false,
            }
        };
        if removed {
            self.bury(id, Gone::Deleted);
            return Ok(());
        }
        match self.gone(id) {
            Some(_) => Ok(()),
            None => Err(ApiError::not_found(
                "unknown_session",
                format!("no session {}", format_id(id)),
            )),
        }
    }

    /// Ends an evaluation whose token was revoked: it answers 410 `token_revoked` from now on.
    pub fn revoke(&self, id: SessionId) {
        if self.lock_slots().remove(&id).is_some() {
            self.bury(id, Gone::Revoked);
        }
    }

    /// Drops every expired session.
    pub fn reap(&self) {
        let now = Instant::now();
        let mut dead = Vec::new();
        {
            let mut slots = self.lock_slots();
            let expired: Vec<(SessionId, Gone)> = slots
                .iter()
                .filter_map(|(id, slot)| self.expired(slot, now).map(|why| (*id, why)))
                .collect();
            for (id, why) in expired {
                dead.extend(slots.remove(&id).map(|slot| (id, why, slot)));
            }
        }
        for (id, why, slot) in dead {
            self.bury(id, why);
            self.expired_evaluation(slot);
        }
    }
}

fn gone_error(why: Gone) -> ApiError {
    let code = match why {
        Gone::Idle | Gone::MaxAge => "session_expired",
        Gone::Deleted => "session_deleted",
        Gone::Revoked => "token_revoked",
    };
    ApiError::new(StatusCode::GONE, code, why.message())
}
