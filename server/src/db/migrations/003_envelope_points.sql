-- Schema 3: a run may score one point of a robustness envelope instead of a suite of its env id.
-- envelope names the point (`base`, or `<axis>=<magnitude>`); NULL for a suite run, the only
-- kind the leaderboard ranks.
ALTER TABLE runs ADD COLUMN envelope TEXT;
CREATE INDEX runs_by_envelope ON runs (env_id, envelope) WHERE envelope IS NOT NULL;
