-- PostgreSQL: the schema of ../0001_init.sql in PostgreSQL types; `seq` orders
-- rows where SQLite uses its rowid.
-- Remora service schema: studies, their design points (runs), the durable job
-- queue, results (one per job) and idempotency keys. Times are Unix milliseconds.

CREATE TABLE studies (
    id              TEXT PRIMARY KEY,
    seq             BIGSERIAL NOT NULL,
    name            TEXT NOT NULL,
    -- the study as posted (JSON, defaults filled in)
    spec            TEXT NOT NULL,
    -- the doe::Design the runs were made from (JSON)
    design          TEXT NOT NULL,
    cancelled       BIGINT NOT NULL DEFAULT 0,
    -- the confirmation run at the best solution, once queued
    confirmation_job_id TEXT,
    confirmation_point  TEXT,
    created_ms      BIGINT NOT NULL
);

-- The queue. kind: simulate (one DEM scenario); later calibrate, ...
CREATE TABLE jobs (
    id              TEXT PRIMARY KEY,
    seq             BIGSERIAL NOT NULL,
    kind            TEXT NOT NULL,
    -- the kind's input (JSON); for simulate {"scenario": {...}}
    payload         TEXT NOT NULL,
    study_id        TEXT REFERENCES studies(id),
    state           TEXT NOT NULL CHECK (state IN ('queued','running','succeeded','failed','cancelled')),
    attempts        BIGINT NOT NULL DEFAULT 0,
    max_attempts    BIGINT NOT NULL DEFAULT 3,
    lease_worker    TEXT,
    lease_heartbeat_ms BIGINT,
    lease_expires_ms   BIGINT,
    cancel_requested BIGINT NOT NULL DEFAULT 0,
    error           TEXT,
    progress        DOUBLE PRECISION NOT NULL DEFAULT 0,
    particles       BIGINT,
    created_ms      BIGINT NOT NULL,
    started_ms      BIGINT,
    finished_ms     BIGINT,
    -- wall seconds of the last attempt's computation
    wall_s          DOUBLE PRECISION
);
CREATE INDEX jobs_queue ON jobs(state, created_ms, seq);
CREATE INDEX jobs_study ON jobs(study_id);

-- One design point of a study: the factor values and the scenario they make.
CREATE TABLE runs (
    id          TEXT PRIMARY KEY,
    study_id    TEXT NOT NULL REFERENCES studies(id),
    std_order   BIGINT NOT NULL,
    run_order   BIGINT NOT NULL,
    block       BIGINT NOT NULL DEFAULT 1,
    -- {"factor name": value} in actual units
    factors     TEXT NOT NULL,
    job_id      TEXT NOT NULL UNIQUE REFERENCES jobs(id),
    UNIQUE (study_id, std_order)
);
CREATE INDEX runs_study ON runs(study_id, std_order);

-- Exactly one result per job (the primary key makes a second write a no-op).
CREATE TABLE results (
    job_id      TEXT PRIMARY KEY REFERENCES jobs(id),
    -- SimResult.scalars (JSON object)
    scalars     TEXT NOT NULL,
    -- the whole SimResult (JSON)
    result      TEXT NOT NULL,
    particle_steps_per_s DOUBLE PRECISION,
    written_ms  BIGINT NOT NULL
);

-- Idempotency-Key of POSTs: the first answer is replayed for the same key and body.
CREATE TABLE idempotency_keys (
    key          TEXT NOT NULL,
    route        TEXT NOT NULL,
    request_hash TEXT NOT NULL,
    status       BIGINT,
    location     TEXT,
    body         TEXT,
    created_ms   BIGINT NOT NULL,
    PRIMARY KEY (key, route)
);
