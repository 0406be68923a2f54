//! The leaderboard store: SQLite (bundled), WAL mode, versioned migrations. Runs are written in
//! one transaction when complete, so a crash mid-evaluation leaves no partial run; every scored
//! evaluation started over HTTP is recorded with how it ended; tokens are stored as SHA-256
//! digests; hidden runs keep a commitment to their seeds, never the seeds. The hidden suites'
//! secret lives here too, so the file is created readable by its owner only (0600).

mod evaluations;
mod runs;
mod tokens;

pub use evaluations::{EvaluationEnd, NewEvaluation};
pub use runs::{EpisodeRow, NewRun, RunController, RunRow};
pub use tokens::TokenCheck;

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
const MIGRATIONS: &[&str] = &[
    include_str!("migrations/001_runs_episodes_tokens.sql"),
    include_str!("migrations/002_evaluations_hidden_commitments.sql"),
];

impl Db {
    /// Opens (creating) the database, in WAL mode, and brings its schema up to date. The file
    /// and its -wal and -shm files are made owner-only (0600): they hold the hidden secret.
    pub fn open(path: &Path) -> Result<Self> {
        owner_only(path);
        let mut conn = Connection::open(path)?;
        conn.busy_timeout(Duration::from_secs(10))?;
        // Returns the mode it set ("memory" for an in-memory database).
        conn.pragma_update_and_check(None, "journal_mode", "WAL", |r| r.get::<_, String>(0))?;
        conn.pragma_update(None, "synchronous", "NORMAL")?;
        conn.pragma_update(None, "foreign_keys", "ON")?;
        // Deleted content (seeds scrubbed by a migration) is overwritten, not left in free pages.
        conn.pragma_update(None, "secure_delete", "ON")?;
        migrate(&mut conn)?;
        // SQLite gives -wal and -shm the main file's mode; files left by an older server may not.
        owner_only(path);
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

/// Creates the file 0600 if it is missing and takes group and other permissions off it and its
/// -wal and -shm files (an in-memory database has no file). Failures are left to `open`.
fn owner_only(path: &Path) {
    #[cfg(unix)]
    {
        use std::os::unix::fs::{OpenOptionsExt, PermissionsExt};
        if path.as_os_str() == ":memory:" || path.as_os_str().is_empty() {
            return;
        }
        std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(false)
            .mode(0o600)
            .open(path)
            .ok();
        for suffix in ["", "-wal", "-shm"] {
            let mut p = path.as_os_str().to_owned();
            p.push(suffix);
            if let Ok(meta) = std::fs::metadata(&p)
                && meta.permissions().mode() & 0o077 != 0
            {
                std::fs::set_permissions(&p, std::fs::Permissions::from_mode(meta.permissions().mode() & 0o7700)).ok();
            }
        }
    }
    #[cfg(not(unix))]
    let _ = path;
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
