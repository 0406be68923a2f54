//! Bearer tokens for starting scored evaluations: shown once at creation, stored as SHA-256.

use super::{Db, Result, now};
use rusqlite::{OptionalExtension, params};
use serde::Serialize;
use sha2::{Digest, Sha256};

#[derive(Clone, Debug, Serialize)]
pub struct TokenRow {
    pub id: i64,
    pub name: String,
    pub created_at: f64,
    pub revoked_at: Option<f64>,
}

fn digest(token: &str) -> Vec<u8> {
    Sha256::digest(token.as_bytes()).to_vec()
}

impl Db {
    /// A new token named `name` (unique): `sa_` and 64 hex digits from the OS's RNG.
    pub fn create_token(&self, name: &str) -> Result<(i64, String)> {
        let bytes: [u8; 32] = rand::random();
        let token = format!("sa_{}", bytes.iter().map(|b| format!("{b:02x}")).collect::<String>());
        self.conn.execute(
            "INSERT INTO tokens (name, digest, created_at) VALUES (?1, ?2, ?3)",
            params![name, digest(&token), now()],
        )?;
        Ok((self.conn.last_insert_rowid(), token))
    }

    pub fn tokens(&self) -> Result<Vec<TokenRow>> {
        let mut q = self
            .conn
            .prepare("SELECT id, name, created_at, revoked_at FROM tokens ORDER BY id")?;
        q.query_map([], |r| {
            Ok(TokenRow {
                id: r.get(0)?,
                name: r.get(1)?,
                created_at: r.get(2)?,
                revoked_at: r.get(3)?,
            })
        })?
        .collect()
    }

    /// Revokes the token with this name or id and, in the same transaction, ends its running
    /// evaluations as `revoked` (a server holding them refuses their next request and never
    /// stores them); false when there is none (or it was revoked).
    pub fn revoke_token(&self, name_or_id: &str) -> Result<bool> {
        let tx = self.conn.unchecked_transaction()?;
        let at = now();
        let id: Option<i64> = tx
            .query_row(
                "UPDATE tokens SET revoked_at = ?2 WHERE (name = ?1 OR CAST(id AS TEXT) = ?1) AND revoked_at IS NULL \
                 RETURNING id",
                params![name_or_id, at],
                |r| r.get(0),
            )
            .optional()?;
        if let Some(id) = id {
            tx.execute(
                "UPDATE evaluations SET status = 'revoked', ended_at = ?2 WHERE token_id = ?1 AND status = 'running'",
                params![id, at],
            )?;
        }
        tx.commit()?;
        Ok(id.is_some())
    }

    /// What this token is: checked on every evaluation request, so that a revocation from the CLI
    /// (another process) takes effect at once. One indexed lookup (`digest` is unique).
    pub fn check_token(&self, token: &str) -> Result<TokenCheck> {
        let row: Option<(i64, Option<f64>)> = self
            .conn
            .prepare_cached("SELECT id, revoked_at FROM tokens WHERE digest = ?1")?
            .query_row(params![digest(token)], |r| Ok((r.get(0)?, r.get(1)?)))
            .optional()?;
        Ok(match row {
            None => TokenCheck::Unknown,
            Some((id, None)) => TokenCheck::Valid(id),
            Some((id, Some(_))) => TokenCheck::Revoked(id),
        })
    }
}

/// A token as the database knows it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TokenCheck {
    Unknown,
    Valid(i64),
    Revoked(i64),
}
