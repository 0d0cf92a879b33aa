//! The job queue: jobs as stored, inserting and claiming them, leases and
//! heartbeats, completion, failure, retry and cancellation, and the job listings.

use super::{now_ms, Result, Store, REQUEUED_FRESH};
use crate::status::Status;
use serde::Serialize;
use sqlx::Row;

/// A job as stored.
#[derive(Debug, Clone, Serialize)]
pub struct JobRow {
    pub id: String,
    pub kind: String,
    #[serde(skip)]
    pub payload: String,
    pub study_id: Option<String>,
    pub state: Status,
    pub attempts: i64,
    pub max_attempts: i64,
    /// Times the process running it stopped (uncounted in `attempts`).
    pub interruptions: i64,
    pub lease_worker: Option<String>,
    pub lease_expires_ms: Option<i64>,
    pub cancel_requested: bool,
    pub error: Option<String>,
    pub progress: f64,
    pub particles: Option<i64>,
    pub created_ms: i64,
    pub started_ms: Option<i64>,
    pub finished_ms: Option<i64>,
    pub wall_s: Option<f64>,
}

const JOB_COLS: &str = "id, kind, payload, study_id, state, attempts, max_attempts, interruptions, lease_worker, \
     lease_expires_ms, cancel_requested, error, progress, particles, created_ms, started_ms, finished_ms, wall_s";

fn job_row(r: &sqlx::any::AnyRow) -> JobRow {
    JobRow {
        id: r.get("id"),
        kind: r.get("kind"),
        payload: r.get("payload"),
        study_id: r.get("study_id"),
        state: Status::stored(r.get("state")),
        attempts: r.get("attempts"),
        max_attempts: r.get("max_attempts"),
        interruptions: r.get("interruptions"),
        lease_worker: r.get("lease_worker"),
        lease_expires_ms: r.get("lease_expires_ms"),
        cancel_requested: r.get::<i64, _>("cancel_requested") != 0,
        error: r.get("error"),
        progress: r.get("progress"),
        particles: r.get("particles"),
        created_ms: r.get("created_ms"),
        started_ms: r.get("started_ms"),
        finished_ms: r.get("finished_ms"),
        wall_s: r.get("wall_s"),
    }
}

/// A job to insert.
#[derive(Debug, Clone)]
pub struct NewJob {
    pub id: String,
    pub kind: String,
    pub payload: String,
    pub study_id: Option<String>,
    pub max_attempts: i64,
    pub particles: Option<i64>,
}

/// A claimed job.
#[derive(Debug, Clone)]
pub struct Claimed {
    pub id: String,
    pub kind: String,
    pub payload: String,
    pub attempts: i64,
    pub max_attempts: i64,
    pub particles: Option<i64>,
    /// The study the job is a run of (none: a single simulation).
    pub study_id: Option<String>,
}

impl Store {
    /// Inserts one job unless the queue is full (then `Ok(false)`).
    pub async fn insert_job(&self, job: &NewJob, max_queued: i64) -> Result<bool> {
        let mut tx = self.begin().await?;
        if !self.queue_has_room(&mut tx, 1, max_queued).await? {
            return Ok(false);
        }
        self.insert_job_tx(&mut tx, job, now_ms()).await?;
        tx.commit().await?;
        Ok(true)
    }

    /// Inserts jobs and what they wait for (`(job, dependency)` pairs: the
    /// job is claimed only once its dependencies ended) in one transaction,
    /// unless they do not all fit in the queue (then `Ok(false)`).
    pub async fn insert_job_group(
        &self,
        jobs: &[NewJob],
        deps: &[(String, String)],
        max_queued: i64,
    ) -> Result<bool> {
        let mut tx = self.begin().await?;
        if !self.queue_has_room(&mut tx, jobs.len(), max_queued).await? {
            return Ok(false);
        }
        let now = now_ms();
        for j in jobs {
            self.insert_job_tx(&mut tx, j, now).await?;
        }
        for (job, dep) in deps {
            sqlx::query(&self.sql("INSERT INTO job_deps (job_id, dep_id) VALUES (?, ?)"))
                .bind(job)
                .bind(dep)
                .execute(&mut *tx)
                .await?;
        }
        tx.commit().await?;
        Ok(true)
    }

    /// The jobs `job` waits for: (id, state, progress, error).
    pub async fn dependencies(
        &self,
        job: &str,
    ) -> Result<Vec<(String, String, f64, Option<String>)>> {
        let rows = sqlx::query(&self.sql(
            "SELECT j.id, j.state, j.progress, j.error FROM job_deps d JOIN jobs j ON j.id = d.dep_id \
             WHERE d.job_id = ? ORDER BY j.created_ms, j.rowid",
        ))
        .bind(job)
        .fetch_all(&self.read)
        .await?;
        Ok(rows
            .iter()
            .map(|r| {
                (
                    r.get("id"),
                    r.get("state"),
                    r.get("progress"),
                    r.get("error"),
                )
            })
            .collect())
    }

    /// Cancels the unfinished jobs `job` waits for; returns their ids.
    pub async fn cancel_dependencies(&self, job: &str) -> Result<Vec<String>> {
        sqlx::query_scalar(&self.sql(
            "UPDATE jobs SET state = 'cancelled', cancel_requested = 1, finished_ms = ?, \
               lease_worker = NULL, lease_expires_ms = NULL \
             WHERE id IN (SELECT dep_id FROM job_deps WHERE job_id = ?) AND state IN ('queued', 'running') \
             RETURNING id",
        ))
        .bind(now_ms())
        .bind(job)
        .fetch_all(&self.write)
        .await
    }

    /// Claims the oldest queued job for `worker` with a lease of `lease_ms`.
    pub async fn claim(&self, worker: &str, lease_ms: i64) -> Result<Option<Claimed>> {
        let now = now_ms();
        // PostgreSQL: workers on other hosts claim at the same time; a row
        // another claim holds is skipped, not waited for and then missed
        let lock = match self.backend {
            super::Backend::Sqlite => "",
            super::Backend::Postgres => " FOR UPDATE SKIP LOCKED",
        };
        let row = sqlx::query(&self.sql(&format!(
            "UPDATE jobs SET state = 'running', attempts = attempts + 1, lease_worker = ?1, \
               lease_heartbeat_ms = ?2, lease_expires_ms = ?3, started_ms = ?2, progress = 0, error = NULL \
             WHERE id = (SELECT q.id FROM jobs q WHERE q.state = 'queued' AND q.cancel_requested = 0 \
                           AND NOT EXISTS (SELECT 1 FROM job_deps d JOIN jobs dj ON dj.id = d.dep_id \
                                           WHERE d.job_id = q.id AND dj.state IN ('queued', 'running')) \
                         ORDER BY q.created_ms, q.rowid LIMIT 1{lock}) AND state = 'queued' \
             RETURNING id, kind, payload, attempts, max_attempts, particles, study_id"
        )))
        .bind(worker)
        .bind(now)
        .bind(now + lease_ms)
        .fetch_optional(&self.write)
        .await?;
        Ok(row.map(|r| Claimed {
            id: r.get("id"),
            kind: r.get("kind"),
            payload: r.get("payload"),
            attempts: r.get("attempts"),
            max_attempts: r.get("max_attempts"),
            particles: r.get("particles"),
            study_id: r.get("study_id"),
        }))
    }

    /// Renews the lease and records progress. `false`: the job is no longer ours
    /// (cancelled, or re-queued after the lease expired).
    pub async fn heartbeat(
        &self,
        job: &str,
        worker: &str,
        progress: f64,
        lease_ms: i64,
    ) -> Result<bool> {
        let now = now_ms();
        let r = sqlx::query(&self.sql(
            "UPDATE jobs SET lease_heartbeat_ms = ?, lease_expires_ms = ?, progress = ? \
             WHERE id = ? AND lease_worker = ? AND state = 'running' AND cancel_requested = 0",
        ))
        .bind(now)
        .bind(now + lease_ms)
        .bind(progress)
        .bind(job)
        .bind(worker)
        .execute(&self.write)
        .await?;
        Ok(r.rows_affected() == 1)
    }

    /// Writes a job's result in `tx`; `false`: one was stored already (the
    /// `results` key is the job: a result is written at most once).
    async fn insert_result(
        &self,
        tx: &mut sqlx::AnyConnection,
        job: &str,
        scalars: &str,
        result: &str,
        particle_steps_per_s: f64,
        now: i64,
    ) -> Result<bool> {
        let ins = sqlx::query(&self.sql(
            "INSERT INTO results (job_id, scalars, result, particle_steps_per_s, written_ms) \
             VALUES (?, ?, ?, ?, ?) ON CONFLICT(job_id) DO NOTHING",
        ))
        .bind(job)
        .bind(scalars)
        .bind(result)
        .bind(particle_steps_per_s)
        .bind(now)
        .execute(tx)
        .await?;
        Ok(ins.rows_affected() == 1)
    }

    /// Writes the result and marks the job succeeded, if this worker still holds
    /// it. `false`: it did not (nothing written).
    /// A settled bed it leaves (a `settle_only` job's) is stored with it.
    #[allow(clippy::too_many_arguments)]
    pub async fn complete(
        &self,
        job: &str,
        worker: &str,
        scalars: &str,
        result: &str,
        particle_steps_per_s: f64,
        wall_s: f64,
        bed: Option<&[u8]>,
    ) -> Result<bool> {
        let now = now_ms();
        let mut tx = self.begin().await?;
        let r = sqlx::query(&self.sql(
            "UPDATE jobs SET state = 'succeeded', progress = 1, finished_ms = ?, wall_s = ?, \
               lease_worker = NULL, lease_expires_ms = NULL \
             WHERE id = ? AND lease_worker = ? AND state = 'running'",
        ))
        .bind(now)
        .bind(wall_s)
        .bind(job)
        .bind(worker)
        .execute(&mut *tx)
        .await?;
        if r.rows_affected() != 1 {
            return Ok(false);
        }
        if !self
            .insert_result(&mut tx, job, scalars, result, particle_steps_per_s, now)
            .await?
        {
            tracing::warn!(job, "a result was already stored; the new one is dropped");
        }
        if let Some(bed) = bed {
            sqlx::query(&self.sql(
                "INSERT INTO settled_beds (job_id, state, written_ms) VALUES (?, ?, ?) \
                 ON CONFLICT(job_id) DO NOTHING",
            ))
            .bind(job)
            .bind(bed)
            .bind(now)
            .execute(&mut *tx)
            .await?;
        }
        tx.commit().await?;
        Ok(true)
    }

    /// Stores a result computed outside the queue (by another engine, e.g.
    /// `remora import lammps`) for a queued job: marks it succeeded and writes
    /// the result in one transaction, if it is still queued and not
    /// cancelled. `false`: it was not (a worker claimed it meanwhile; nothing
    /// written).
    pub async fn complete_external(
        &self,
        job: &str,
        scalars: &str,
        result: &str,
        particle_steps_per_s: f64,
        wall_s: f64,
    ) -> Result<bool> {
        let now = now_ms();
        let mut tx = self.begin().await?;
        let r = sqlx::query(&self.sql("UPDATE jobs SET state = 'succeeded', progress = 1, started_ms = COALESCE(started_ms, ?1), \
               finished_ms = ?1, wall_s = ?2, error = NULL, lease_worker = NULL, lease_expires_ms = NULL \
             WHERE id = ?3 AND state = 'queued' AND cancel_requested = 0",))
        .bind(now)
        .bind(wall_s)
        .bind(job)
        .execute(&mut *tx)
        .await?;
        if r.rows_affected() != 1 {
            return Ok(false);
        }
        if !self
            .insert_result(&mut tx, job, scalars, result, particle_steps_per_s, now)
            .await?
        {
            // one result per job: a stored one is never replaced
            return Ok(false);
        }
        tx.commit().await?;
        Ok(true)
    }

    /// Ends an attempt that failed: back to the queue while attempts remain and
    /// `retry`, else failed.
    pub async fn fail_attempt(
        &self,
        job: &str,
        worker: &str,
        error: &str,
        retry: bool,
    ) -> Result<()> {
        sqlx::query(&self.sql("UPDATE jobs SET state = CASE WHEN ?1 AND attempts < max_attempts THEN 'queued' ELSE 'failed' END, \
               error = ?2, finished_ms = ?3, lease_worker = NULL, lease_expires_ms = NULL \
             WHERE id = ?4 AND lease_worker = ?5 AND state = 'running'",))
        .bind(retry)
        .bind(error)
        .bind(now_ms())
        .bind(job)
        .bind(worker)
        .execute(&self.write)
        .await?;
        if retry {
            self.announce_work_now().await?;
        }
        Ok(())
    }

    /// Re-queues running jobs whose lease expired: the process running them
    /// stopped (its heartbeat renews the lease however long the run takes).
    /// That is not the run's failure, so the attempt is not counted; a job
    /// interrupted `max_interruptions` times (one that takes its process down
    /// with it) fails. Returns how many were touched.
    pub async fn requeue_expired(&self, max_interruptions: i64) -> Result<u64> {
        let r = sqlx::query(&self.sql("UPDATE jobs SET state = CASE WHEN interruptions + 1 < ?2 THEN 'queued' ELSE 'failed' END, \
               error = 'lease of ' || COALESCE(lease_worker, '?') || ' expired: the process running it stopped (interruption ' \
                 || (interruptions + 1) || ' of at most ' || ?2 || '; not counted as an attempt)', \
               attempts = CASE WHEN attempts > 0 THEN attempts - 1 ELSE 0 END, interruptions = interruptions + 1, \
               lease_worker = NULL, lease_expires_ms = NULL, progress = 0, \
               finished_ms = CASE WHEN interruptions + 1 < ?2 THEN finished_ms ELSE ?1 END \
             WHERE state = 'running' AND lease_expires_ms < ?1",))
        .bind(now_ms())
        .bind(max_interruptions)
        .execute(&self.write)
        .await?;
        if r.rows_affected() > 0 {
            self.announce_work_now().await?;
        }
        Ok(r.rows_affected())
    }

    /// Re-queues a failed job with fresh attempts and returns it as re-queued
    /// (read in the same statement, so a worker that claims it at once does
    /// not change the answer); `None` when there is no such job or it is not
    /// failed (it is then left as it is).
    pub async fn retry_job(&self, id: &str) -> Result<Option<JobRow>> {
        let row = sqlx::query(&self.sql(&format!(
            "UPDATE jobs SET {REQUEUED_FRESH} WHERE id = ? AND state = 'failed' RETURNING {JOB_COLS}"
        )))
        .bind(id)
        .fetch_optional(&self.write)
        .await?;
        if row.is_some() {
            self.announce_work_now().await?;
        }
        Ok(row.as_ref().map(job_row))
    }

    /// Hands back the jobs a stopping process holds (worker ids starting with
    /// `instance`), so they run again at once elsewhere or at the next start;
    /// the interrupted attempt is not counted.
    pub async fn release_leases(&self, instance: &str) -> Result<u64> {
        let r = sqlx::query(&self.sql("UPDATE jobs SET state = 'queued', attempts = CASE WHEN attempts > 0 THEN attempts - 1 ELSE 0 END, lease_worker = NULL, \
               lease_expires_ms = NULL, progress = 0 \
             WHERE state = 'running' AND substr(lease_worker, 1, length(?1)) = ?1",))
        .bind(format!("{instance}-"))
        .execute(&self.write)
        .await?;
        if r.rows_affected() > 0 {
            self.announce_work_now().await?;
        }
        Ok(r.rows_affected())
    }

    /// A job's state (None: no such job), read on the writer so it sees the
    /// write just made.
    async fn job_state(&self, id: &str) -> Result<Option<String>> {
        sqlx::query_scalar(&self.sql("SELECT state FROM jobs WHERE id = ?"))
            .bind(id)
            .fetch_optional(&self.write)
            .await
    }

    /// Cancels a queued or running job; returns its state afterwards (None: no such job).
    pub async fn cancel_job(&self, id: &str) -> Result<Option<String>> {
        sqlx::query(&self.sql(
            "UPDATE jobs SET state = 'cancelled', cancel_requested = 1, finished_ms = ?, \
               lease_worker = NULL, lease_expires_ms = NULL \
             WHERE id = ? AND state IN ('queued', 'running')",
        ))
        .bind(now_ms())
        .bind(id)
        .execute(&self.write)
        .await?;
        self.job_state(id).await
    }

    pub async fn get_job(&self, id: &str) -> Result<Option<JobRow>> {
        let r = sqlx::query(&self.sql(&format!("SELECT {JOB_COLS} FROM jobs WHERE id = ?")))
            .bind(id)
            .fetch_optional(&self.read)
            .await?;
        Ok(r.as_ref().map(job_row))
    }

    pub async fn list_jobs(
        &self,
        state: Option<Status>,
        study: Option<&str>,
        limit: i64,
        offset: i64,
    ) -> Result<(Vec<JobRow>, i64)> {
        let state = state.map(Status::as_str);
        let filter = "WHERE (?1 IS NULL OR state = ?1) AND (?2 IS NULL OR study_id = ?2)";
        let rows = sqlx::query(&self.sql(&format!(
            "SELECT {JOB_COLS} FROM jobs {filter} ORDER BY created_ms, rowid LIMIT ?3 OFFSET ?4"
        )))
        .bind(state)
        .bind(study)
        .bind(limit)
        .bind(offset)
        .fetch_all(&self.read)
        .await?;
        let total = sqlx::query_scalar(&self.sql(&format!("SELECT COUNT(*) FROM jobs {filter}")))
            .bind(state)
            .bind(study)
            .fetch_one(&self.read)
            .await?;
        Ok((rows.iter().map(job_row).collect(), total))
    }

    /// The stored result of a job (the SimResult JSON).
    /// The settled bed a `settle_only` job left (`None`: it left none).
    pub async fn settled_bed(&self, job_id: &str) -> Result<Option<Vec<u8>>> {
        sqlx::query_scalar(&self.sql("SELECT state FROM settled_beds WHERE job_id = ?"))
            .bind(job_id)
            .fetch_optional(&self.read)
            .await
    }

    pub async fn job_result(&self, id: &str) -> Result<Option<String>> {
        sqlx::query_scalar(&self.sql("SELECT result FROM results WHERE job_id = ?"))
            .bind(id)
            .fetch_optional(&self.read)
            .await
    }

    pub async fn jobs_by_state(&self) -> Result<Vec<(String, i64)>> {
        let rows = sqlx::query(&self.sql("SELECT state, COUNT(*) AS n FROM jobs GROUP BY state"))
            .fetch_all(&self.read)
            .await?;
        Ok(rows.iter().map(|r| (r.get("state"), r.get("n"))).collect())
    }

    pub async fn results_count(&self) -> Result<i64> {
        sqlx::query_scalar(&self.sql("SELECT COUNT(*) FROM results"))
            .fetch_one(&self.read)
            .await
    }
}
