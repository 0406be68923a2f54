-- Schema 1: runs and their episodes, API tokens, and server-held values (the hidden secret).
CREATE TABLE meta (
    key   TEXT PRIMARY KEY,
    value BLOB NOT NULL
);

CREATE TABLE tokens (
    id         INTEGER PRIMARY KEY,
    name       TEXT NOT NULL UNIQUE,
    digest     BLOB NOT NULL UNIQUE,   -- SHA-256 of the token; the token itself is never stored
    created_at REAL NOT NULL,          -- Unix seconds
    revoked_at REAL
);

CREATE TABLE runs (
    id                INTEGER PRIMARY KEY,
    env_id            TEXT NOT NULL,
    spec_hash         TEXT NOT NULL,
    server_version    TEXT NOT NULL,
    controller        TEXT NOT NULL,   -- the name shown on the leaderboard
    controller_kind   TEXT NOT NULL CHECK (controller_kind IN ('builtin', 'external')),
    controller_config TEXT NOT NULL,   -- JSON: a built-in's law, or what the external one declared
    suite             TEXT NOT NULL CHECK (suite IN ('public', 'hidden')),
    episodes          INTEGER NOT NULL,
    seeds             TEXT NOT NULL,   -- JSON array of the suite's seeds, in order
    success_rate      REAL NOT NULL,
    iqm_steps         REAL,
    mean_path_length  REAL,
    aggregate         TEXT NOT NULL,   -- JSON: every aggregate with its interval
    token_id          INTEGER REFERENCES tokens(id),
    started_at        REAL NOT NULL,
    finished_at       REAL NOT NULL
);
CREATE INDEX runs_by_env ON runs (env_id, success_rate DESC);

CREATE TABLE episodes (
    run_id  INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
    episode INTEGER NOT NULL,
    seed    INTEGER NOT NULL,          -- u64 seed stored as its i64 bit pattern
    success INTEGER NOT NULL,
    steps   INTEGER NOT NULL,
    metrics TEXT NOT NULL,             -- JSON: EpisodeMetrics
    actions BLOB,                      -- external controllers: f64 little-endian, for replay
    PRIMARY KEY (run_id, episode)
);
