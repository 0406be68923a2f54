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

    /// Revokes the token with this name or id; false when there is none (or it was revoked).
    pub fn revoke_token(&self, name_or_id: &str) -> Result<bool> {
        let n = self.conn.execute(
            "UPDATE tokens SET revoked_at = ?2 WHERE (name = ?1 OR CAST(id AS TEXT) = ?1) AND revoked_at IS NULL",
            params![name_or_id, now()],
        )?;
        Ok(n > 0)
    }

    /// The id of this token, if it exists and is not revoked.
    pub fn verify_token(&self, token: &str) -> Result<Option<i64>> {
        self.conn
            .query_row(
                "SELECT id FROM tokens WHERE digest = ?1 AND revoked_at IS NULL",
                params![digest(token)],
                |r| r.get(0),
            )
            .optional()
    }
}
