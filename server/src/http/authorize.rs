//! Who may touch a scored evaluation. Every evaluation route takes a `Scored` (the id in its path
//! and the bearer token of its request) and opens the evaluation through it on the blocking
//! thread that runs the route, so the token check adds no second hop to a step.

use super::AppState;
use super::connections::Peer;
use super::error::ApiError;
use super::lookup::path_id;
use super::store::{Kind, ScoredEvaluation, Session, SessionId, format_id, lock_kind};
use crate::db::{EvaluationEnd, TokenCheck};
use axum::extract::FromRequestParts;
use axum::http::request::Parts;
use axum::http::{HeaderMap, StatusCode, header};
use std::sync::Arc;

fn unauthorized(m: &str) -> ApiError {
    ApiError::new(StatusCode::UNAUTHORIZED, "unauthorized", m)
}

/// The token of `Authorization: Bearer <token>` (the scheme in any case, RFC 7235), unchecked:
/// 401 without one.
pub fn bearer(headers: &HeaderMap) -> Result<String, ApiError> {
    let value = headers
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .ok_or_else(|| {
            unauthorized("a scored evaluation needs Authorization: Bearer <token> (servoarena token create)")
        })?;
    value
        .split_once(' ')
        .filter(|(scheme, _)| scheme.eq_ignore_ascii_case("bearer"))
        .map(|(_, token)| token.trim().to_string())
        .filter(|t| !t.is_empty())
        .ok_or_else(|| unauthorized("the Authorization header must be Bearer <token>"))
}

/// Who calls, looked up in the database on every request so that a revocation from the CLI
/// (another process) takes effect at once: the token's id, and whether it was revoked. 401 for a
/// token the database does not know.
#[derive(Clone, Copy)]
pub struct Caller {
    id: i64,
    revoked: bool,
}

impl Caller {
    pub fn of(s: &AppState, token: &str) -> Result<Self, ApiError> {
        match s.db().check_token(token).map_err(ApiError::store_unavailable)? {
            TokenCheck::Unknown => Err(unauthorized("unknown or revoked token")),
            TokenCheck::Valid(id) => Ok(Self { id, revoked: false }),
            TokenCheck::Revoked(id) => Ok(Self { id, revoked: true }),
        }
    }

    /// The token's id, for a request that starts an evaluation: a revoked token starts nothing.
    pub fn starting(self) -> Result<i64, ApiError> {
        if self.revoked {
            Err(unauthorized("unknown or revoked token"))
        } else {
            Ok(self.id)
        }
    }

    /// Whether this caller may touch the evaluation `id`. With another token it is 404
    /// `unknown_session` (its existence is not confirmed); once its own token is revoked it ends,
    /// recorded `revoked` and never stored, and answers 410 `token_revoked`.
    fn may_touch(self, s: &AppState, id: SessionId, scored: &ScoredEvaluation) -> Result<(), ApiError> {
        if scored.controller.token_id() != Some(self.id) {
            return Err(ApiError::not_found(
                "unknown_session",
                format!("no session {}", format_id(id)),
            ));
        }
        if self.revoked {
            s.sessions.revoke(id);
            if let Err(e) = s.db().end_evaluation(scored.row, EvaluationEnd::Revoked) {
                ApiError::store_unavailable(e);
            }
            return Err(revoked_error());
        }
        Ok(())
    }
}

pub fn revoked_error() -> ApiError {
    ApiError::new(
        StatusCode::GONE,
        "token_revoked",
        "the evaluation ended: its token was revoked",
    )
}

/// A request to an evaluation route: the evaluation's id (404 when ill-formed) and the bearer
/// token (401 when missing), read from the request before its body.
pub struct Scored {
    pub id: SessionId,
    /// The address the request came from (the fairness rule binds it to the evaluation).
    pub peer: Peer,
    token: String,
}

impl FromRequestParts<Arc<AppState>> for Scored {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, s: &Arc<AppState>) -> Result<Self, Self::Rejection> {
        let id = path_id(parts, s).await?;
        let Ok(peer) = Peer::from_request_parts(parts, s).await;
        Ok(Self {
            id,
            peer,
            token: bearer(&parts.headers)?,
        })
    }
}

impl Scored {
    /// Runs `f` on the evaluation, locked, once the token is checked and allowed to touch it: on a
    /// blocking thread (the database and the lock may wait).
    pub fn open<R>(&self, s: &AppState, f: impl FnOnce(&mut Session) -> Result<R, ApiError>) -> Result<R, ApiError> {
        let caller = Caller::of(s, &self.token)?;
        let session = s.sessions.get(self.id)?;
        let mut g = lock_kind(&session, Kind::Evaluation)?;
        caller.may_touch(s, self.id, g.evaluation())?;
        f(&mut g)
    }
}
