-- The comparison of a study's optimum with a baseline (the flat tape): one
-- row per replicate run of each arm, queued once the optimum is known.
CREATE TABLE comparison_runs (
    study_id    TEXT NOT NULL REFERENCES studies(id),
    arm         TEXT NOT NULL CHECK (arm IN ('optimum', 'baseline')),
    replicate   BIGINT NOT NULL,
    job_id      TEXT NOT NULL UNIQUE REFERENCES jobs(id),
    PRIMARY KEY (study_id, arm, replicate)
);
-- the optimum's factor values the comparison ran at (JSON array, actual units)
ALTER TABLE studies ADD COLUMN comparison_point TEXT;
