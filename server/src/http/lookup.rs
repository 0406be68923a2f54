//! The session a `/{id}` route names, found before its handler runs: the id parsed and looked up
//! in the store (which renews its idle TTL), so that every session and batch route answers an
//! unknown, expired or ill-formed id alike.

use super::AppState;
use super::error::{ApiError, PathParam};
use super::store::{Session, SessionId, parse_id};
use axum::extract::FromRequestParts;
use axum::http::request::Parts;
use std::sync::{Arc, Mutex};

/// The named session, not yet locked: locking may wait, so it happens on a blocking thread, where
/// `lock_kind` also checks its kind.
pub struct Found {
    pub id: SessionId,
    pub session: Arc<Mutex<Session>>,
}

impl FromRequestParts<Arc<AppState>> for Found {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, s: &Arc<AppState>) -> Result<Self, Self::Rejection> {
        let id = path_id(parts, s).await?;
        Ok(Self {
            id,
            session: s.sessions.get(id)?,
        })
    }
}

/// The id in a `/{id}` route's path: 404 `unknown_session` when it is not one.
pub async fn path_id<S: Send + Sync>(parts: &mut Parts, s: &S) -> Result<SessionId, ApiError> {
    let PathParam(text) = PathParam::<String>::from_request_parts(parts, s).await?;
    parse_id(&text)
}
