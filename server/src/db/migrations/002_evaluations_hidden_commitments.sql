-- Schema 2: every scored evaluation started over HTTP is recorded (rate limits and attempts are
-- counted from it); runs link to their evaluation; a hidden run keeps a commitment to its seeds,
-- never the seeds (runs.seeds and episodes.seed become NULL for hidden runs, old ones included).
CREATE TABLE evaluations (
    id              INTEGER PRIMARY KEY,   -- a row id: the bearer id given to the client is not stored
    token_id        INTEGER NOT NULL REFERENCES tokens(id),
    env_id          TEXT NOT NULL,
    spec_hash       TEXT NOT NULL,
    suite           TEXT NOT NULL CHECK (suite IN ('public', 'hidden')),
    controller_name TEXT NOT NULL,
    episodes        INTEGER NOT NULL,
    nonce           BLOB,                  -- the hidden draw's 16 random bytes (NULL: public)
    started_at      REAL NOT NULL,         -- Unix seconds
    ended_at        REAL,
    status          TEXT NOT NULL DEFAULT 'running'
                    CHECK (status IN ('running', 'complete', 'abandoned', 'expired', 'revoked', 'interrupted')),
    episodes_done   INTEGER NOT NULL DEFAULT 0,
    run_id          INTEGER REFERENCES runs_v2(id)
);
CREATE INDEX evaluations_by_token ON evaluations (token_id, started_at);
CREATE INDEX evaluations_by_entry ON evaluations (token_id, env_id, suite, controller_name);
CREATE INDEX evaluations_running ON evaluations (status) WHERE status = 'running';

CREATE TABLE runs_v2 (
    id                INTEGER PRIMARY KEY,
    env_id            TEXT NOT NULL,
    spec_hash         TEXT NOT NULL,
    server_version    TEXT NOT NULL,
    controller        TEXT NOT NULL,
    controller_kind   TEXT NOT NULL CHECK (controller_kind IN ('builtin', 'external')),
    controller_config TEXT NOT NULL,
    suite             TEXT NOT NULL CHECK (suite IN ('public', 'hidden')),
    episodes          INTEGER NOT NULL,
    seeds             TEXT CHECK ((suite = 'public') = (seeds IS NOT NULL)),  -- JSON array; public only
    seeds_commitment  BLOB,               -- hidden: SHA-256(nonce || seeds as u64 LE); NULL before schema 2
    success_rate      REAL NOT NULL,
    iqm_steps         REAL,
    mean_path_length  REAL,
    aggregate         TEXT NOT NULL,
    token_id          INTEGER REFERENCES tokens(id),
    evaluation_id     INTEGER REFERENCES evaluations(id),  -- NULL: run by `servoarena eval`
    started_at        REAL NOT NULL,
    finished_at       REAL NOT NULL
);
INSERT INTO runs_v2 (id, env_id, spec_hash, server_version, controller, controller_kind, controller_config,
                     suite, episodes, seeds, success_rate, iqm_steps, mean_path_length, aggregate, token_id,
                     started_at, finished_at)
    SELECT id, env_id, spec_hash, server_version, controller, controller_kind, controller_config, suite,
           episodes, CASE WHEN suite = 'public' THEN seeds END, success_rate, iqm_steps, mean_path_length,
           aggregate, token_id, started_at, finished_at
    FROM runs;

CREATE TABLE episodes_v2 (
    run_id  INTEGER NOT NULL REFERENCES runs_v2(id) ON DELETE CASCADE,
    episode INTEGER NOT NULL,
    seed    INTEGER,                   -- public only: u64 seed stored as its i64 bit pattern
    success INTEGER NOT NULL,
    steps   INTEGER NOT NULL,
    metrics TEXT NOT NULL,
    actions BLOB,
    PRIMARY KEY (run_id, episode)
);
INSERT INTO episodes_v2 (run_id, episode, seed, success, steps, metrics, actions)
    SELECT e.run_id, e.episode, CASE WHEN r.suite = 'public' THEN e.seed END, e.success, e.steps, e.metrics,
           e.actions
    FROM episodes e JOIN runs r ON r.id = e.run_id;

DROP TABLE episodes;
DROP TABLE runs;
ALTER TABLE runs_v2 RENAME TO runs;
ALTER TABLE episodes_v2 RENAME TO episodes;
CREATE INDEX runs_by_env ON runs (env_id, success_rate DESC);
CREATE INDEX runs_by_entry ON runs (env_id, suite, controller);
