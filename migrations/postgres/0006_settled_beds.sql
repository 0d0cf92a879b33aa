-- Settled beds a calibration's runs branch from: a `simulate` job with
-- `settle_only` leaves its bed here (a binary state, see dem::checkpoint) in
-- the transaction that marks it succeeded; jobs with `from_bed` read it.
CREATE TABLE settled_beds (
    job_id     TEXT PRIMARY KEY REFERENCES jobs(id),
    state      BYTEA NOT NULL,
    written_ms BIGINT NOT NULL
);
