//! The leaderboard store: SQLite (bundled), WAL mode, versioned migrations. Runs are written in
//! one transaction when complete, so a crash mid-evaluation leaves no trace of it; tokens are
//! stored as SHA-256 digests; the hidden suites' secret lives here too.

mod runs;
mod tokens;

pub use runs::{EpisodeRow, NewRun, RunController, RunRow};

use rusqlite::{Connection, params};
use std::path::Path;
use std::time::Duration;

pub type Result<T> = std::result::Result<T, rusqlite::Error>;

/// One connection to the database file.
pub struct Db {
    conn: Connection,
}

/// Migration i brings the schema from version i to i + 1 (`PRAGMA user_version`). Never edit a
/// released one: add the next.
const MIGRATIONS: &[&str] = &[include_str!("migrations/001_runs_episodes_tokens.sql")];

impl Db {
    /// Opens (creating) the database, in WAL mode, and brings its schema up to date.
    pub fn open(path: &Path) -> Result<Self> {
        let mut conn = Connection::open(path)?;
        conn.busy_timeout(Duration::from_secs(10))?;
        // Returns the mode it set ("memory" for an in-memory database).
        conn.pragma_update_and_check(None, "journal_mode", "WAL", |r| r.get::<_, String>(0))?;
        conn.pragma_update(None, "synchronous", "NORMAL")?;
        conn.pragma_update(None, "foreign_keys", "ON")?;
        migrate(&mut conn)?;
        Ok(Self { conn })
    }

    /// The schema version (the number of migrations applied).
    pub fn schema_version(&self) -> Result<i64> {
        self.conn.pragma_query_value(None, "user_version", |r| r.get(0))
    }

    /// The secret the hidden suites are drawn from: made once, on first use, from the OS's RNG.
    pub fn hidden_secret(&self) -> Result<[u8; 32]> {
        let fresh: [u8; 32] = rand::random();
        self.conn.execute(
            "INSERT OR IGNORE INTO meta (key, value) VALUES ('hidden_suite_secret', ?1)",
            params![fresh.as_slice()],
        )?;
        let stored: Vec<u8> =
            self.conn
                .query_row("SELECT value FROM meta WHERE key = 'hidden_suite_secret'", [], |r| {
                    r.get(0)
                })?;
        stored
            .try_into()
            .map_err(|_| rusqlite::Error::InvalidColumnType(0, "value".into(), rusqlite::types::Type::Blob))
    }
}

fn migrate(conn: &mut Connection) -> Result<()> {
    let version: i64 = conn.pragma_query_value(None, "user_version", |r| r.get(0))?;
    for (i, sql) in MIGRATIONS.iter().enumerate().skip(version.max(0) as usize) {
        let tx = conn.transaction()?;
        tx.execute_batch(sql)?;
        tx.pragma_update(None, "user_version", i as i64 + 1)?;
        tx.commit()?;
    }
    Ok(())
}

/// Seconds since the Unix epoch.
pub fn now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}
