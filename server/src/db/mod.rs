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
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The leaderboard database when neither `--db` nor `SERVOARENA_DB` names one: one file per
/// user, `$XDG_DATA_HOME/servoarena/servoarena.db` (else `~/.local/share/...`), so that
/// `serve` and `eval` share one board whatever directory each starts in.
pub fn default_path() -> PathBuf {
    let var = |name| std::env::var_os(name).filter(|v| !v.is_empty()).map(PathBuf::from);
    match var("XDG_DATA_HOME").or_else(|| var("HOME").map(|home| home.join(".local/share"))) {
        Some(data) => data.join("servoarena").join("servoarena.db"),
        None => PathBuf::from("servoarena.db"),
    }
}

/// How a database path reads in what the binary prints: absolute, so that a reader knows which
/// board it is.
pub fn shown(path: &Path) -> String {
    match path.as_os_str() == ":memory:" {
        true => ":memory: (gone when the process ends)".into(),
        false => std::path::absolute(path)
            .unwrap_or_else(|_| path.to_path_buf())
            .display()
            .to_string(),
    }
}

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
    include_str!("migrations/003_envelope_points.sql"),
];

impl Db {
    /// Opens (creating) the database, in WAL mode, and brings its schema up to date. The file
    /// and its -wal and -shm files are made owner-only (0600): they hold the hidden secret.
    pub fn open(path: &Path) -> Result<Self> {
        // The default lives in a data directory that a fresh account does not have yet.
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty() && !p.exists()) {
            std::fs::create_dir_all(parent).map_err(|e| {
                rusqlite::Error::SqliteFailure(
                    rusqlite::ffi::Error::new(rusqlite::ffi::SQLITE_CANTOPEN),
                    Some(format!("{}: {e}", parent.display())),
                )
            })?;
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schema_2_scrubs_the_hidden_seeds_a_schema_1_file_kept() {
        let path = std::env::temp_dir().join(format!("servoarena-migrate-{}.db", std::process::id()));
        std::fs::remove_file(&path).ok();
        {
            let c = Connection::open(&path).unwrap();
            c.execute_batch(MIGRATIONS[0]).unwrap();
            c.pragma_update(None, "user_version", 1).unwrap();
            for (id, suite, seed) in [(1, "public", 1_000_000), (2, "hidden", 987_654_321)] {
                c.execute(
                    "INSERT INTO runs (id, env_id, spec_hash, server_version, controller, controller_kind, \
                     controller_config, suite, episodes, seeds, success_rate, aggregate, started_at, finished_at) \
                     VALUES (?1, 'Sphere-FreeCamera-v1', '0', '0', 'zero', 'builtin', '{}', ?2, 1, ?3, 0, '{}', 0, 0)",
                    params![id, suite, format!("[{seed}]")],
                )
                .unwrap();
                c.execute(
                    "INSERT INTO episodes (run_id, episode, seed, success, steps, metrics) VALUES (?1, 0, ?2, 0, 1, '{}')",
                    params![id, seed],
                )
                .unwrap();
            }
        }
        let db = Db::open(&path).unwrap();
        let rows: Vec<(String, Option<String>, Option<i64>)> = db
            .conn
            .prepare("SELECT r.suite, r.seeds, e.seed FROM runs r JOIN episodes e ON e.run_id = r.id ORDER BY r.id")
            .unwrap()
            .query_map([], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)))
            .unwrap()
            .collect::<Result<_>>()
            .unwrap();
        assert_eq!(
            rows,
            [
                ("public".into(), Some("[1000000]".into()), Some(1_000_000)),
                ("hidden".into(), None, None),
            ]
        );
        drop(db);
        let bytes = std::fs::read(&path).unwrap();
        let wal = std::fs::read(format!("{}-wal", path.display())).unwrap_or_default();
        for file in [&bytes, &wal] {
            let text = String::from_utf8_lossy(file);
            assert!(!text.contains("987654321"), "the hidden seed is left in the file");
        }
        for suffix in ["", "-wal", "-shm"] {
            std::fs::remove_file(format!("{}{suffix}", path.display())).ok();
        }
    }
}
