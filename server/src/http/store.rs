//! The session store, for sessions, batches and evaluations alike: each one's env is owned by one
//! `Mutex`, locked only on blocking threads; the map itself is locked only to look a session up.
//! Idle sessions expire after a TTL (renewed by every request), every session after an absolute
//! age. Capacity is split so that no kind of client can starve another: anonymous sessions and
//! batches share one cap (sessions and envs), of which each client address may hold only a
//! share; scored evaluations have a cap of their own, of which each token may hold only a share,
//! and an evaluation holds its place only while it runs: from its start, if its first reset comes
//! within the start timeout, to its last step or its DELETE.

use super::error::ApiError;
use crate::db::RunController;
use axum::http::StatusCode;
use servoarena_env::eval::Evaluation;
use servoarena_env::{episode::Env, vector::VectorEnv};
use std::collections::{HashMap, VecDeque};
use std::net::IpAddr;
use std::sync::atomic::{AtomicBool, Ordering};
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
    /// Anonymous sessions and batches held at once, by all clients.
    pub max_sessions: usize,
    /// Anonymous sessions and batches one client address may hold: so that one client cannot
    /// take the whole `max_sessions`.
    pub max_sessions_per_client: usize,
    /// Envs (a batch's members one by one) one client address may hold, of `MAX_ENVS`.
    pub max_envs_per_client: usize,
    /// Scored evaluations held at once: a capacity of their own, which anonymous clients
    /// cannot fill.
    pub max_evaluations: usize,
    /// Running evaluations one token may hold, of `max_evaluations`.
    pub max_evaluations_per_token: usize,
    /// How long an evaluation may wait for its first reset before it expires.
    pub evaluation_start_timeout: Duration,
    /// Whether a client address with a running evaluation is refused plain sessions and batches
    /// of its target and plant (`exclusive_evaluation`).
    pub exclusive_evaluations: bool,
}

impl Limits {
    /// A client's default share of a cap: a quarter, at least one.
    pub fn default_share(cap: usize) -> usize {
        (cap / 4).max(1)
    }

    /// A token's default share of the evaluations: a sixteenth, at least one, so that sixteen
    /// tokens at their full share fit at once (and a 16-worker sweep fits in one).
    pub fn default_token_share(cap: usize) -> usize {
        (cap / 16).max(1)
    }
}

/// Who holds a session, for the capacity it counts against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Holder {
    /// An anonymous session or batch, by the address of the client that opened it.
    Client(IpAddr),
    /// A scored evaluation, by the token that started it (checked before it is opened) and the
    /// address it was opened from.
    Evaluation { token: i64, client: IpAddr },
}

/// The simulator a session runs, as the fairness rule compares them: its target and plant, of
/// any tier and version (a config turns a base id into any of its tiers).
pub fn plant_of(env_id: &str) -> Option<String> {
    servoarena_env::scenario::id_parts(env_id).map(|p| format!("{}-{}", p.target, p.plant))
}

/// Where a scored evaluation stands, as its capacity counts it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// Opened, never reset: it expires after the start timeout.
    Waiting,
    Running,
    /// Its last episode ended: it answers GET until its idle TTL but holds no place.
    Complete,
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
    /// Set once the complete runs are stored: one per leg (an envelope's points, in order).
    pub run_ids: Option<Vec<i64>>,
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
    holder: Holder,
    /// Its target and plant (the fairness rule's key).
    plant: Option<String>,
    /// An evaluation's phase (`Running` for the other kinds).
    phase: Phase,
    /// The addresses that opened or reset an evaluation (a few at most).
    clients: Vec<IpAddr>,
    created: Instant,
    last_used: Instant,
}

impl Slot {
    /// Whether it takes one of the evaluations' places.
    fn holds_evaluation_place(&self) -> bool {
        matches!(self.holder, Holder::Evaluation { .. }) && self.phase != Phase::Complete
    }
}

/// Why a session is gone (410).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Gone {
    Idle,
    MaxAge,
    /// An evaluation not reset within the start timeout.
    NotStarted,
    Deleted,
    /// An evaluation whose token was revoked.
    Revoked,
}

impl Gone {
    fn message(self) -> &'static str {
        match self {
            Gone::Idle => "the session expired: no request within its idle TTL",
            Gone::MaxAge => "the session expired: it reached the maximum session age",
            Gone::NotStarted => "the session expired: its first reset did not come within the start timeout",
            Gone::Deleted => "the session was deleted",
            Gone::Revoked => "the evaluation ended: its token was revoked",
        }
    }
}

/// Remember this many ended sessions, so that they answer 410 rather than 404.
const REMEMBERED: usize = 100_000;

/// The ended sessions remembered, with their kind and why, and their ids oldest first.
type Graveyard = (HashMap<SessionId, (Kind, Gone)>, VecDeque<SessionId>);

pub struct Store {
    slots: Mutex<HashMap<SessionId, Slot>>,
    gone: Mutex<Graveyard>,
    /// Evaluations that expired, until the reaper records them (`take_expired_evaluations`).
    expired_evaluations: Mutex<Vec<Arc<Mutex<Session>>>>,
    /// Set when a session is dropped: the reaper then gives the freed heap back to the OS.
    freed: AtomicBool,
    pub limits: Limits,
}

/// How many of each kind are open.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    pub sessions: usize,
    pub batches: usize,
    pub evaluations: usize,
}

impl Store {
    pub fn new(limits: Limits) -> Self {
        Self {
            slots: Mutex::new(HashMap::new()),
            gone: Mutex::new((HashMap::new(), VecDeque::new())),
            expired_evaluations: Mutex::new(Vec::new()),
            freed: AtomicBool::new(false),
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

    fn bury(&self, id: SessionId, kind: Kind, why: Gone) {
        self.freed.store(true, Ordering::Relaxed);
        let mut g = self.gone.lock().unwrap_or_else(|p| p.into_inner());
        if g.0.insert(id, (kind, why)).is_none() {
            g.1.push_back(id);
            if g.1.len() > REMEMBERED
                && let Some(old) = g.1.pop_front()
            {
                g.0.remove(&old);
            }
        }
    }

    fn gone(&self, id: SessionId) -> Option<(Kind, Gone)> {
        self.gone.lock().unwrap_or_else(|p| p.into_inner()).0.get(&id).copied()
    }

    /// Adds a session held by `holder`; 429 with Retry-After when its capacity is full: the
    /// evaluations' cap for an evaluation; else the server's sessions and envs, and the client's
    /// share of them.
    pub fn insert(&self, session: Session, holder: Holder) -> Result<SessionId, ApiError> {
        self.reap();
        let mut slots = self.lock_slots();
        let envs = match &session.env {
            SessionEnv::Batch(b) => b.len(),
            _ => 1,
        };
        let full = |code: &'static str, message: String| {
            let mut e = ApiError::new(StatusCode::TOO_MANY_REQUESTS, code, message);
            e.retry_after = Some(self.limits.idle_ttl.as_secs().clamp(1, 60));
            Err(e)
        };
        match holder {
            Holder::Evaluation { token, .. } => {
                let running = slots.values().filter(|s| s.holds_evaluation_place());
                let ours = |s: &Slot| matches!(s.holder, Holder::Evaluation { token: t, .. } if t == token);
                let (open, mine) = running.fold((0, 0), |(n, m), s| (n + 1, m + usize::from(ours(s))));
                if open >= self.limits.max_evaluations {
                    return full(
                        "too_many_evaluations",
                        format!(
                            "the server runs its maximum of {} evaluations; finish or delete one, or retry later",
                            self.limits.max_evaluations
                        ),
                    );
                }
                if mine >= self.limits.max_evaluations_per_token {
                    return full(
                        "too_many_token_evaluations",
                        format!(
                            "token {token} runs its maximum of {} evaluations at once; finish or delete one",
                            self.limits.max_evaluations_per_token
                        ),
                    );
                }
            }
            Holder::Client(_) => {
                let anonymous = slots.values().filter(|s| matches!(s.holder, Holder::Client(_)));
                let (held, open) = anonymous.fold((0, 0), |(e, n), s| (e + s.envs, n + 1));
                let mine = slots.values().filter(|s| s.holder == holder);
                let (my_envs, my_open) = mine.fold((0, 0), |(e, n), s| (e + s.envs, n + 1));
                if held + envs > MAX_ENVS {
                    return full(
                        "too_many_envs",
                        format!("the sessions hold {held} of the server's {MAX_ENVS} envs; this one needs {envs}"),
                    );
                }
                if open >= self.limits.max_sessions {
                    return full(
                        "too_many_sessions",
                        format!(
                            "the server holds its maximum of {} sessions; delete one or retry later",
                            self.limits.max_sessions
                        ),
                    );
                }
                if my_envs + envs > self.limits.max_envs_per_client {
                    return full(
                        "too_many_client_envs",
                        format!(
                            "this client address holds {my_envs} of the {} envs one client may hold; this one needs {envs}",
                            self.limits.max_envs_per_client
                        ),
                    );
                }
                if my_open >= self.limits.max_sessions_per_client {
                    return full(
                        "too_many_client_sessions",
                        format!(
                            "this client address holds its maximum of {} sessions and batches; delete one or retry later",
                            self.limits.max_sessions_per_client
                        ),
                    );
                }
            }
        }
        let id = loop {
            let id: SessionId = rand::random();
            if !slots.contains_key(&id) && self.gone(id).is_none() {
                break id;
            }
        };
        let now = Instant::now();
        let kind = Kind::of(&session.env);
        slots.insert(
            id,
            Slot {
                kind,
                envs,
                holder,
                plant: plant_of(&session.env_id),
                phase: match holder {
                    Holder::Evaluation { .. } => Phase::Waiting,
                    Holder::Client(_) => Phase::Running,
                },
                clients: vec![match holder {
                    Holder::Client(ip) | Holder::Evaluation { client: ip, .. } => ip,
                }],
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
        } else if slot.phase == Phase::Waiting
            && now.duration_since(slot.created) > self.limits.evaluation_start_timeout
        {
            Some(Gone::NotStarted)
        } else if now.duration_since(slot.last_used) > self.limits.idle_ttl {
            Some(Gone::Idle)
        } else {
            None
        }
    }

    /// Open sessions, batches and evaluations.
    pub fn counts(&self) -> Counts {
        let mut c = Counts::default();
        for slot in self.lock_slots().values() {
            match slot.kind {
                Kind::Single => c.sessions += 1,
                Kind::Batch => c.batches += 1,
                Kind::Evaluation => c.evaluations += 1,
            }
        }
        c
    }

    /// Whether a session was dropped since the last call.
    pub fn take_freed(&self) -> bool {
        self.freed.swap(false, Ordering::Relaxed)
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
                    let kind = slot.kind;
                    let slot = slots.remove(&id);
                    drop(slots);
                    self.bury(id, kind, why);
                    slot.into_iter().for_each(|s| self.expired_evaluation(s));
                    return Err(gone_error(kind, why));
                }
            }
        }
        drop(slots);
        Err(match self.gone(id) {
            Some((kind, why)) => gone_error(kind, why),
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
            self.bury(id, kind, Gone::Deleted);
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

    /// Records that `client` reset the evaluation `id`: it runs, and the fairness rule now also
    /// binds that address.
    pub fn evaluation_reset(&self, id: SessionId, client: IpAddr) {
        if let Some(slot) = self.lock_slots().get_mut(&id) {
            if slot.phase == Phase::Waiting {
                slot.phase = Phase::Running;
            }
            // A few addresses are enough to bind a client; more would only grow the slot.
            if !slot.clients.contains(&client) && slot.clients.len() < 8 {
                slot.clients.push(client);
            }
        }
    }

    /// Releases a complete evaluation's place at once; it still answers GET until its idle TTL.
    pub fn evaluation_complete(&self, id: SessionId) {
        if let Some(slot) = self.lock_slots().get_mut(&id) {
            slot.phase = Phase::Complete;
        }
    }

    /// 409 `evaluation_running` when the fairness rule is on and `client` opened or reset an
    /// evaluation of `env_id`'s target and plant that still runs: a plain session beside it
    /// would be the scored episode's exact simulator.
    pub fn check_exclusive(&self, env_id: &str, client: IpAddr) -> Result<(), ApiError> {
        if !self.limits.exclusive_evaluations {
            return Ok(());
        }
        let Some(plant) = plant_of(env_id) else { return Ok(()) };
        let slots = self.lock_slots();
        let running = slots.values().any(|s| {
            s.holds_evaluation_place() && s.plant.as_deref() == Some(plant.as_str()) && s.clients.contains(&client)
        });
        if running {
            return Err(ApiError::new(
                StatusCode::CONFLICT,
                "evaluation_running",
                format!(
                    "this client address runs a scored evaluation of {plant}: no plain session or batch of that \
                     target and plant may be opened or reset from it until the evaluation ends"
                ),
            ));
        }
        Ok(())
    }

    /// Ends an evaluation whose token was revoked: it answers 410 `token_revoked` from now on.
    pub fn revoke(&self, id: SessionId) {
        if self.lock_slots().remove(&id).is_some() {
            self.bury(id, Kind::Evaluation, Gone::Revoked);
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
            self.bury(id, slot.kind, why);
            self.expired_evaluation(slot);
        }
    }
}

/// 410, with a code that names the kind that is gone (`batch_deleted`, `session_expired`) or
/// why (`token_revoked`).
fn gone_error(kind: Kind, why: Gone) -> ApiError {
    if why == Gone::Revoked {
        return ApiError::new(StatusCode::GONE, "token_revoked", why.message());
    }
    let expired = matches!(why, Gone::Idle | Gone::MaxAge | Gone::NotStarted);
    let code = match (kind, expired) {
        (Kind::Single, true) => "session_expired",
        (Kind::Single, false) => "session_deleted",
        (Kind::Batch, true) => "batch_expired",
        (Kind::Batch, false) => "batch_deleted",
        (Kind::Evaluation, true) => "evaluation_expired",
        (Kind::Evaluation, false) => "evaluation_deleted",
    };
    let message = match kind {
        Kind::Single => why.message().to_string(),
        Kind::Batch => why.message().replacen("session", "batch", 1),
        Kind::Evaluation => why.message().replacen("session", "evaluation", 1),
    };
    ApiError::new(StatusCode::GONE, code, message)
}

#[cfg(test)]
mod tests {
    use super::*;
    use servoarena_env::scenario::make_spec;

    fn limits(max_sessions: usize, per_client: usize, max_evaluations: usize) -> Limits {
        Limits {
            idle_ttl: Duration::from_secs(60),
            max_age: Duration::from_secs(600),
            max_sessions,
            max_sessions_per_client: per_client,
            max_envs_per_client: MAX_ENVS,
            max_evaluations,
            max_evaluations_per_token: max_evaluations,
            evaluation_start_timeout: Duration::from_secs(60),
            exclusive_evaluations: true,
        }
    }

    fn store(max_sessions: usize, per_client: usize, max_evaluations: usize) -> Store {
        Store::new(limits(max_sessions, per_client, max_evaluations))
    }

    /// An evaluation by `token` from 127.0.0.`last` (a session stands in for its env: the
    /// accounting reads only the holder).
    fn evaluation(token: i64, last: u8) -> Holder {
        Holder::Evaluation {
            token,
            client: IpAddr::from([127, 0, 0, last]),
        }
    }

    fn session() -> Session {
        Session::single(
            Env::new(make_spec("Sphere-FreeCamera-v1").unwrap()).unwrap(),
            "Sphere-FreeCamera-v1".into(),
        )
    }

    fn client(last: u8) -> Holder {
        Holder::Client(IpAddr::from([127, 0, 0, last]))
    }

    fn code(r: Result<SessionId, ApiError>) -> &'static str {
        let e = r.expect_err("refused");
        assert_eq!(e.status, StatusCode::TOO_MANY_REQUESTS);
        assert!(e.retry_after.is_some());
        e.code
    }

    #[test]
    fn one_client_over_its_share_is_refused_while_another_is_served() {
        let s = store(4, 2, 1);
        s.insert(session(), client(1)).unwrap();
        s.insert(session(), client(1)).unwrap();
        assert_eq!(code(s.insert(session(), client(1))), "too_many_client_sessions");
        s.insert(session(), client(2)).unwrap();
        s.insert(session(), client(2)).unwrap();
        // The server's cap is reached: a third client is refused by it, not by its share.
        assert_eq!(code(s.insert(session(), client(3))), "too_many_sessions");
        assert_eq!(s.counts().sessions, 4);
    }

    #[test]
    fn a_deleted_session_frees_its_clients_share() {
        let s = store(4, 1, 1);
        let a = s.insert(session(), client(1)).unwrap();
        assert_eq!(code(s.insert(session(), client(1))), "too_many_client_sessions");
        s.remove(a, Kind::Single).unwrap();
        assert!(s.take_freed());
        assert!(!s.take_freed());
        s.insert(session(), client(1)).unwrap();
    }

    #[test]
    fn anonymous_sessions_cannot_fill_the_evaluations_capacity() {
        let s = store(2, 2, 1);
        s.insert(session(), client(1)).unwrap();
        s.insert(session(), client(1)).unwrap();
        assert_eq!(code(s.insert(session(), client(2))), "too_many_sessions");
        // An evaluation still gets its place...
        s.insert(session(), evaluation(1, 3)).unwrap();
        // ...and evaluations have a cap of their own, which does not take anonymous places.
        assert_eq!(code(s.insert(session(), evaluation(2, 3))), "too_many_evaluations");
        let c = s.counts();
        assert_eq!((c.sessions, c.evaluations), (3, 0));
    }

    #[test]
    fn a_gone_id_names_its_kind() {
        let s = store(4, 4, 1);
        let id = s.insert(session(), client(1)).unwrap();
        s.remove(id, Kind::Single).unwrap();
        let e = s.get(id).err().unwrap();
        assert_eq!((e.status, e.code), (StatusCode::GONE, "session_deleted"));
        assert_eq!(gone_error(Kind::Batch, Gone::Deleted).code, "batch_deleted");
        assert_eq!(gone_error(Kind::Batch, Gone::Idle).code, "batch_expired");
        assert_eq!(gone_error(Kind::Evaluation, Gone::MaxAge).code, "evaluation_expired");
        assert!(gone_error(Kind::Batch, Gone::Deleted).message.contains("batch"));
    }

    #[test]
    fn a_token_holds_its_share_of_the_evaluations_and_a_complete_one_holds_none() {
        let s = Store::new(Limits {
            max_evaluations_per_token: 2,
            ..limits(4, 4, 3)
        });
        let a = s.insert(session(), evaluation(1, 1)).unwrap();
        s.insert(session(), evaluation(1, 1)).unwrap();
        assert_eq!(
            code(s.insert(session(), evaluation(1, 2))),
            "too_many_token_evaluations"
        );
        s.insert(session(), evaluation(2, 2)).unwrap();
        assert_eq!(code(s.insert(session(), evaluation(3, 3))), "too_many_evaluations");
        // Its last step released `a`'s place; the evaluation still answers.
        s.evaluation_complete(a);
        s.insert(session(), evaluation(1, 1)).unwrap();
        assert!(s.get(a).is_ok());
    }

    #[test]
    fn an_evaluation_never_reset_expires_after_the_start_timeout() {
        let s = Store::new(Limits {
            evaluation_start_timeout: Duration::from_millis(20),
            ..limits(4, 4, 4)
        });
        let waiting = s.insert(session(), evaluation(1, 1)).unwrap();
        let reset = s.insert(session(), evaluation(1, 1)).unwrap();
        let plain = s.insert(session(), client(1)).unwrap();
        s.evaluation_reset(reset, IpAddr::from([127, 0, 0, 1]));
        std::thread::sleep(Duration::from_millis(40));
        // (A single session stands in for it: the code names that kind.)
        let e = s.get(waiting).err().expect("expired");
        assert_eq!((e.status, e.code), (StatusCode::GONE, "session_expired"));
        assert!(e.message.contains("start timeout"), "{}", e.message);
        assert!(s.get(reset).is_ok() && s.get(plain).is_ok());
    }

    #[test]
    fn a_running_evaluation_binds_the_addresses_that_opened_and_reset_it() {
        let s = store(4, 4, 4);
        let id = s.insert(session(), evaluation(1, 1)).unwrap();
        s.evaluation_reset(id, IpAddr::from([127, 0, 0, 2]));
        let at = |last: u8| IpAddr::from([127, 0, 0, last]);
        for env in ["Sphere-FreeCamera-v1", "Sphere-FreeCamera-Perturbed-v2"] {
            for last in [1, 2] {
                let e = s.check_exclusive(env, at(last)).expect_err("refused");
                assert_eq!((e.status, e.code), (StatusCode::CONFLICT, "evaluation_running"));
            }
            assert!(s.check_exclusive(env, at(3)).is_ok(), "another address");
        }
        assert!(s.check_exclusive("Sphere-Arm-v1", at(1)).is_ok(), "another plant");
        assert!(
            s.check_exclusive("FourPoints-FreeCamera-v1", at(1)).is_ok(),
            "another target"
        );
        s.evaluation_complete(id);
        assert!(s.check_exclusive("Sphere-FreeCamera-v1", at(1)).is_ok(), "it ended");
        let off = Store::new(Limits {
            exclusive_evaluations: false,
            ..limits(4, 4, 4)
        });
        off.insert(session(), evaluation(1, 1)).unwrap();
        assert!(
            off.check_exclusive("Sphere-FreeCamera-v1", at(1)).is_ok(),
            "the rule is off"
        );
    }
}
