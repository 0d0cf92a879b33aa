-- A job that waits for others (a diagnosis for its DEM runs, which run as
-- jobs of their own on any worker): it is claimed only once every job it
-- depends on has ended.
CREATE TABLE job_deps (
    job_id  TEXT NOT NULL REFERENCES jobs(id),
    dep_id  TEXT NOT NULL REFERENCES jobs(id),
    PRIMARY KEY (job_id, dep_id)
);
CREATE INDEX job_deps_dep ON job_deps(dep_id);
