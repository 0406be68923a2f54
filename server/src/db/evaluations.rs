//! Scored evaluations as the database records them: one row per evaluation started over HTTP,
//! from its start to how it ended, whether or not it produced a run. Rate limits and the
//! leaderboard's attempts are counted from these rows, so they survive restarts and count the
//! evaluations that were abandoned.

use super::runs::write_run;
use super::{Db, NewRun, Result, now};
use rusqlite::{OptionalExtension, TransactionBehavior, params};
use servoarena_env::eval::{Nonce, SuiteKind};

/// An evaluation about to start.
pub struct NewEvaluation<'a> {
    pub token_id: i64,
    pub env_id: &'a str,
    pub spec_hash: u64,
    pub suite: SuiteKind,
    pub controller_name: &'a str,
    pub episodes: usize,
    /// The hidden draw's nonce.
    pub nonce: Option<Nonce>,
}

/// How an evaluation ended without a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EvaluationEnd {
    /// DELETE /v1/evaluations/{id}.
    Abandoned,
    /// No request within the idle TTL, or past the maximum age.
    Expired,
    /// Its token was revoked.
    Revoked,
    /// The server stopped while it ran.
    Interrupted,
}

impl EvaluationEnd {
    fn as_str(self) -> &'static str {
        match self {
            Self::Abandoned => "abandoned",
            Self::Expired => "expired",
            Self::Revoked => "revoked",
            Self::Interrupted => "interrupted",
        }
    }
}

/// A start refused by the per-token rate limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RateLimited {
    pub limit: u32,
    /// Seconds until the oldest start in the window leaves it.
    pub retry_after_s: u64,
}

/// The rate limit's window.
const HOUR_S: f64 = 3600.0;

impl Db {
    /// Records the start of an evaluation unless its token has started `per_hour` or more in the
    /// last hour (whatever became of them). The count and the insert are one write transaction,
    /// so concurrent starts cannot both slip under the limit.
    pub fn start_evaluation(
        &mut self,
        e: &NewEvaluation,
        per_hour: u32,
    ) -> Result<std::result::Result<i64, RateLimited>> {
        let tx = self.conn.transaction_with_behavior(TransactionBehavior::Immediate)?;
        let at = now();
        let since = at - HOUR_S;
        let started: i64 = tx.query_row(
            "SELECT COUNT(*) FROM evaluations WHERE token_id = ?1 AND started_at > ?2",
            params![e.token_id, since],
            |r| r.get(0),
        )?;
        if started >= i64::from(per_hour) {
            // The start whose leaving the window brings the count under the limit.
            let oldest: f64 = tx.query_row(
                "SELECT started_at FROM evaluations WHERE token_id = ?1 AND started_at > ?2 \
                 ORDER BY started_at LIMIT 1 OFFSET ?3",
                params![e.token_id, since, started - i64::from(per_hour)],
                |r| r.get(0),
            )?;
            return Ok(Err(RateLimited {
                limit: per_hour,
                retry_after_s: ((oldest + HOUR_S - at).ceil() as u64).max(1),
            }));
        }
        tx.execute(
            "INSERT INTO evaluations (token_id, env_id, spec_hash, suite, controller_name, episodes, nonce, \
             started_at) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
            params![
                e.token_id,
                e.env_id,
                format!("{:016x}", e.spec_hash),
                e.suite.as_str(),
                e.controller_name,
                e.episodes as i64,
                e.nonce.as_ref().map(|n| n.as_slice()),
                at
            ],
        )?;
        let id = tx.last_insert_rowid();
        tx.commit()?;
        Ok(Ok(id))
    }

    /// Forgets an evaluation that never started (the server had no room for it).
    pub fn forget_evaluation(&self, id: i64) -> Result<()> {
        self.conn
            .execute("DELETE FROM evaluations WHERE id = ?1 AND run_id IS NULL", params![id])?;
        Ok(())
    }

    /// Counts a finished episode.
    pub fn evaluation_progress(&self, id: i64, episodes_done: usize) -> Result<()> {
        self.conn.execute(
            "UPDATE evaluations SET episodes_done = ?2 WHERE id = ?1 AND status = 'running'",
            params![id, episodes_done as i64],
        )?;
        Ok(())
    }

    /// Ends a running evaluation without a run; false if it had already ended.
    pub fn end_evaluation(&self, id: i64, end: EvaluationEnd) -> Result<bool> {
        let n = self.conn.execute(
            "UPDATE evaluations SET status = ?2, ended_at = ?3 WHERE id = ?1 AND status = 'running'",
            params![id, end.as_str(), now()],
        )?;
        Ok(n > 0)
    }

    /// Stores the complete runs of a running evaluation (one per leg: an envelope has one per
    /// point) and marks it complete, in one transaction; its row names the first run. If the evaluation has ended meanwhile (its token revoked from the CLI), nothing
    /// is stored and the answer is how it ended.
    pub fn complete_evaluation(&mut self, id: i64, runs: &[NewRun]) -> Result<std::result::Result<Vec<i64>, String>> {
        let tx = self.conn.transaction_with_behavior(TransactionBehavior::Immediate)?;
        let status: Option<String> = tx
            .query_row("SELECT status FROM evaluations WHERE id = ?1", params![id], |r| {
                r.get(0)
            })
            .optional()?;
        match status.as_deref() {
            Some("running") => {}
            other => return Ok(Err(other.unwrap_or("unknown").to_string())),
        }
        let run_ids = runs
            .iter()
            .map(|run| write_run(&tx, run, Some(id)))
            .collect::<Result<Vec<_>>>()?;
        let episodes: usize = runs.iter().map(|r| r.results.len()).sum();
        tx.execute(
            "UPDATE evaluations SET status = 'complete', ended_at = ?2, episodes_done = ?3, run_id = ?4 \
             WHERE id = ?1",
            params![id, now(), episodes as i64, run_ids.first()],
        )?;
        tx.commit()?;
        Ok(Ok(run_ids))
    }

    /// Marks every evaluation still `running` as `interrupted`: at start-up, those are what a
    /// stopped server left (its sessions lived in its memory); returns how many.
    pub fn interrupt_running(&self) -> Result<usize> {
        self.conn.execute(
            "UPDATE evaluations SET status = ?1, ended_at = ?2 WHERE status = 'running'",
            params![EvaluationEnd::Interrupted.as_str(), now()],
        )
    }

    /// The status of an evaluation row.
    #[cfg(test)]
    pub fn evaluation_status(&self, id: i64) -> Result<Option<String>> {
        self.conn
            .query_row("SELECT status FROM evaluations WHERE id = ?1", params![id], |r| {
                r.get(0)
            })
            .optional()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::db::RunController;
    use servoarena_env::eval::Suite;
    use std::path::Path;

    fn new(token_id: i64) -> NewEvaluation<'static> {
        NewEvaluation {
            token_id,
            env_id: "Sphere-FreeCamera-v1",
            spec_hash: 1,
            suite: SuiteKind::Public,
            controller_name: "me",
            episodes: 1,
            nonce: None,
        }
    }

    #[test]
    fn the_rate_limit_counts_every_start_of_the_token_however_it_ended() {
        let mut db = Db::open(Path::new(":memory:")).unwrap();
        let (a, _) = db.create_token("a").unwrap();
        let (b, _) = db.create_token("b").unwrap();
        let first = db.start_evaluation(&new(a), 2).unwrap().unwrap();
        assert!(db.end_evaluation(first, EvaluationEnd::Abandoned).unwrap());
        assert!(
            !db.end_evaluation(first, EvaluationEnd::Expired).unwrap(),
            "it had ended"
        );
        db.start_evaluation(&new(a), 2).unwrap().unwrap();
        let limited = db.start_evaluation(&new(a), 2).unwrap().unwrap_err();
        assert_eq!(limited.limit, 2);
        assert!((1..=3600).contains(&limited.retry_after_s), "{limited:?}");
        db.start_evaluation(&new(b), 2).unwrap().unwrap();
        assert_eq!(db.evaluation_status(first).unwrap().as_deref(), Some("abandoned"));
    }

    #[test]
    fn a_revoked_evaluation_is_never_stored_and_running_ones_end_at_start_up() {
        let mut db = Db::open(Path::new(":memory:")).unwrap();
        let (a, _) = db.create_token("a").unwrap();
        let revoked = db.start_evaluation(&new(a), 10).unwrap().unwrap();
        let running = db.start_evaluation(&new(a), 10).unwrap().unwrap();
        let forgotten = db.start_evaluation(&new(a), 10).unwrap().unwrap();
        db.forget_evaluation(forgotten).unwrap();
        assert_eq!(db.evaluation_status(forgotten).unwrap(), None);
        db.end_evaluation(revoked, EvaluationEnd::Revoked).unwrap();
        let suite = Suite::of("Sphere-FreeCamera-v1", SuiteKind::Public, &[0; 32], 1);
        let controller = RunController::Client {
            name: "me".into(),
            token_id: a,
            card: None,
        };
        let run = NewRun {
            spec_hash: 1,
            controller: &controller,
            suite: &suite,
            results: &[],
            started_at: 0.0,
            envelope: None,
        };
        assert_eq!(
            db.complete_evaluation(revoked, std::slice::from_ref(&run)).unwrap(),
            Err("revoked".to_string())
        );
        assert_eq!(db.interrupt_running().unwrap(), 1);
        assert_eq!(db.evaluation_status(running).unwrap().as_deref(), Some("interrupted"));
        let runs: i64 = db
            .conn
            .query_row("SELECT COUNT(*) FROM runs", [], |r| r.get(0))
            .unwrap();
        assert_eq!(runs, 0);
    }
}
