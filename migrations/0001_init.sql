-- Remora service schema: studies, their design points (runs), the durable job
-- queue, results (one per job) and idempotency keys. Times are Unix milliseconds.

CREATE TABLE studies (
    id              TEXT PRIMARY KEY,
    name            TEXT NOT NULL,
    -- the study as posted (JSON, defaults filled in)
    spec            TEXT NOT NULL,
    -- the doe::Design the runs were made from (JSON)
    design          TEXT NOT NULL,
    cancelled       INTEGER NOT NULL DEFAULT 0,
    -- the confirmation run at the best solution, once queued
    confirmation_job_id TEXT,
    confirmation_point  TEXT,
    created_ms      INTEGER NOT NULL
);

-- One design point of a study: the factor values and the scenario they make.
CREATE TABLE runs (
    id          TEXT PRIMARY KEY,
    study_id    TEXT NOT NULL REFERENCES studies(id),
    std_order   INTEGER NOT NULL,
    run_order   INTEGER NOT NULL,
    block       INTEGER NOT NULL DEFAULT 1,
    -- {"factor name": value} in actual units
    factors     TEXT NOT NULL,
    job_id      TEXT NOT NULL UNIQUE REFERENCES jobs(id),
    UNIQUE (study_id, std_order)
);
CREATE INDEX runs_study ON runs(study_id, std_order);

-- The queue. kind: simulate (one DEM scenario); later calibrate, ...
CREATE TABLE jobs (
    id              TEXT PRIMARY KEY,
    kind            TEXT NOT NULL,
    -- the kind's input (JSON); for simulate {"scenario": {...}}
    payload         TEXT NOT NULL,
    study_id        TEXT REFERENCES studies(id),
    state           TEXT NOT NULL CHECK (state IN ('queued','running','succeeded','failed','cancelled')),
    attempts        INTEGER NOT NULL DEFAULT 0,
    max_attempts    INTEGER NOT NULL DEFAULT 3,
    lease_worker    TEXT,
    lease_heartbeat_ms INTEGER,
    lease_expires_ms   INTEGER,
    cancel_requested INTEGER NOT NULL DEFAULT 0,
    error           TEXT,
    progress        REAL NOT NULL DEFAULT 0,
    particles       INTEGER,
    created_ms      INTEGER NOT NULL,
    started_ms      INTEGER,
    finished_ms     INTEGER,
    -- wall seconds of the last attempt's computation
    wall_s          REAL
);
CREATE INDEX jobs_queue ON jobs(state);
CREATE INDEX jobs_study ON jobs(study_id);

-- Exactly one result per job (the primary key makes a second write a no-op).
CREATE TABLE results (
    job_id      TEXT PRIMARY KEY REFERENCES jobs(id),
    -- SimResult.scalars (JSON object)
    scalars     TEXT NOT NULL,
    -- the whole SimResult (JSON)
    result      TEXT NOT NULL,
    particle_steps_per_s REAL,
    written_ms  INTEGER NOT NULL
);

-- Idempotency-Key of POSTs: the first answer is replayed for the same key and body.
CREATE TABLE idempotency_keys (
    key          TEXT NOT NULL,
    route        TEXT NOT NULL,
    request_hash TEXT NOT NULL,
    status       INTEGER,
    location     TEXT,
    body         TEXT,
    created_ms   INTEGER NOT NULL,
    PRIMARY KEY (key, route)
);
