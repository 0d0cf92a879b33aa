-- Times a job's lease expired because the process running it stopped (kill -9,
-- a crash, a power cut). Such an interruption is not the run's failure: it does
-- not use up an attempt, and only a run interrupted over and over (a job that
-- takes its process down with it) is failed, after `--max-interruptions`.
ALTER TABLE jobs ADD COLUMN interruptions BIGINT NOT NULL DEFAULT 0;
