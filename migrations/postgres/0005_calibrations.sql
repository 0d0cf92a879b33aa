-- Calibrations (POST /api/v1/calibrations): the request, the ask/tell
-- state after its last step, and the runs it asked for, each linked to the
-- job that runs it. A step (asking runs, or telling a wave's results) is one
-- transaction, so a restarted server resumes where the database says.
CREATE TABLE calibrations (
    id          TEXT PRIMARY KEY,
    flow        TEXT NOT NULL CHECK (flow IN ('general', 'adhesion', 'radius', 'contacts')),
    request     TEXT NOT NULL,
    recordings  TEXT NOT NULL,
    state       TEXT NOT NULL,
    status      TEXT NOT NULL CHECK (status IN ('running', 'succeeded', 'failed')),
    report      TEXT,
    error       TEXT,
    dem_runs    BIGINT NOT NULL DEFAULT 0,
    planned_runs BIGINT NOT NULL DEFAULT 0,
    created_ms  BIGINT NOT NULL,
    updated_ms  BIGINT NOT NULL
);
CREATE TABLE calibration_runs (
    calibration_id TEXT NOT NULL REFERENCES calibrations(id),
    run_key        TEXT NOT NULL,
    job_id         TEXT NOT NULL REFERENCES jobs(id),
    seq            BIGSERIAL NOT NULL,
    label          TEXT NOT NULL,
    PRIMARY KEY (calibration_id, run_key)
);
