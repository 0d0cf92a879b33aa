//! Storage: SQLite through sqlx (WAL, foreign keys, migrations from
//! `migrations/` embedded in the binary and applied at open). Every write goes
//! through a one-connection pool so writers never race for SQLite's lock;
//! reads use a separate pool and see WAL snapshots.
//!
//! The queue's invariants live in the SQL here: a claim is one UPDATE … RETURNING,
//! a result is written in the same transaction that moves its job from
//! `running` (under this worker's lease) to `succeeded`, and `results` has the
//! job id as primary key, so a result is written at most once.

use crate::status::Status;
use serde::Serialize;
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
use sqlx::{Row, SqlitePool};
use std::borrow::Cow;
use std::str::FromStr;
use std::time::Duration;

pub type Result<T> = std::result::Result<T, sqlx::Error>;

/// Milliseconds since the Unix epoch.
pub fn now_ms() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_millis() as i64)
        .unwrap_or(0)
}

const MIGRATIONS: &[(i64, &str, &str)] = &[
    (1, "init", include_str!("../../migrations/0001_init.sql")),
    (
        2,
        "interruptions",
        include_str!("../../migrations/0002_interruptions.sql"),
    ),
];

fn migrator() -> sqlx::migrate::Migrator {
    let migrations = MIGRATIONS
        .iter()
        .map(|&(v, d, sql)| {
            sqlx::migrate::Migration::new(
                v,
                Cow::Borrowed(d),
                sqlx::migrate::MigrationType::Simple,
                Cow::Borrowed(sql),
                false,
            )
        })
        .collect::<Vec<_>>();
    sqlx::migrate::Migrator {
        migrations: Cow::Owned(migrations),
        ..sqlx::migrate::Migrator::DEFAULT
    }
}

/// The file behind a SQLite URL (`None` for an in-memory or unparsable one).
pub fn database_file(url: &str) -> Option<std::path::PathBuf> {
    let opts = SqliteConnectOptions::from_str(url).ok()?;
    let f = opts.get_filename();
    (f.to_str() != Some(":memory:")).then(|| f.to_path_buf())
}

/// The columns of a job put back in the queue with fresh attempts (retry,
/// resume).
const REQUEUED_FRESH: &str = "state = 'queued', attempts = 0, interruptions = 0, error = NULL, \
     lease_worker = NULL, lease_expires_ms = NULL, progress = 0, finished_ms = NULL";

#[derive(Clone)]
pub struct Store {
    /// Reads. The pools are the store's own: everything else goes through
    /// its methods, so a second backend (PostgreSQL) can stand behind them.
    read: SqlitePool,
    /// Writes (one connection).
    write: SqlitePool,
}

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

fn job_row(r: &sqlx::sqlite::SqliteRow) -> JobRow {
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

/// A design point to insert (with its job).
#[derive(Debug, Clone)]
pub struct NewRun {
    pub id: String,
    pub std_order: i64,
    pub run_order: i64,
    pub block: i64,
    pub factors: String,
    pub job: NewJob,
}

#[derive(Debug, Clone)]
pub struct StudyRow {
    pub id: String,
    pub name: String,
    pub spec: String,
    pub design: String,
    pub cancelled: bool,
    pub confirmation_job_id: Option<String>,
    pub confirmation_point: Option<String>,
    pub created_ms: i64,
}

fn study_row(r: &sqlx::sqlite::SqliteRow) -> StudyRow {
    StudyRow {
        id: r.get("id"),
        name: r.get("name"),
        spec: r.get("spec"),
        design: r.get("design"),
        cancelled: r.get::<i64, _>("cancelled") != 0,
        confirmation_job_id: r.get("confirmation_job_id"),
        confirmation_point: r.get("confirmation_point"),
        created_ms: r.get("created_ms"),
    }
}

/// A design point with its job's state and result.
#[derive(Debug, Clone)]
pub struct RunView {
    pub id: String,
    pub std_order: i64,
    pub run_order: i64,
    pub block: i64,
    pub factors: String,
    pub job_id: String,
    pub state: Status,
    pub progress: f64,
    pub attempts: i64,
    pub error: Option<String>,
    pub scalars: Option<String>,
    /// The `seed` of the run's scenario (its placement seed), when it has one.
    pub seed: Option<i64>,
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

/// Outcome of starting an idempotent request.
#[derive(Debug, Clone)]
pub enum IdemBegin {
    /// First use of the key: go on, then call `idempotency_finish`.
    New,
    /// Seen with the same body: replay this answer.
    Replay {
        status: u16,
        location: Option<String>,
        body: String,
    },
    /// Seen with the same body, still being answered.
    InProgress,
    /// Seen with another body.
    Mismatch,
}

impl Store {
    /// Opens (creating the file and its folder if needed) and migrates.
    pub async fn open(url: &str) -> anyhow::Result<Store> {
        use anyhow::Context;
        let opts = SqliteConnectOptions::from_str(url)
            .with_context(|| format!("--db: not a SQLite URL: {url}"))?
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(SqliteSynchronous::Normal)
            .foreign_keys(true)
            .busy_timeout(Duration::from_secs(10));
        let file = opts.get_filename().to_path_buf();
        if let Some(dir) = file.parent() {
            if !dir.as_os_str().is_empty() && file.to_str() != Some(":memory:") {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("cannot create {}", dir.display()))?;
            }
        }
        let write = SqlitePoolOptions::new()
            .max_connections(1)
            .connect_with(opts.clone())
            .await
            .with_context(|| format!("cannot open {url}"))?;
        migrator()
            .run(&write)
            .await
            .context("applying migrations")?;
        let read = SqlitePoolOptions::new()
            .max_connections(4)
            .connect_with(opts)
            .await
            .with_context(|| format!("cannot open {url}"))?;
        Ok(Store { read, write })
    }

    pub async fn ping(&self) -> Result<()> {
        sqlx::query("SELECT 1")
            .execute(&self.read)
            .await
            .map(|_| ())
    }

    pub async fn integrity_check(&self) -> Result<String> {
        sqlx::query_scalar("PRAGMA integrity_check")
            .fetch_one(&self.write)
            .await
    }

    async fn insert_job_tx(tx: &mut sqlx::SqliteConnection, j: &NewJob, now: i64) -> Result<()> {
        sqlx::query(
            "INSERT INTO jobs (id, kind, payload, study_id, state, max_attempts, particles, created_ms) \
             VALUES (?, ?, ?, ?, 'queued', ?, ?, ?)",
        )
        .bind(&j.id)
        .bind(&j.kind)
        .bind(&j.payload)
        .bind(&j.study_id)
        .bind(j.max_attempts)
        .bind(j.particles)
        .bind(now)
        .execute(tx)
        .await
        .map(|_| ())
    }

    /// Inserts a study, its runs and their jobs in one transaction, unless that
    /// would put more than `max_queued` jobs in the queue (then `Ok(false)`).
    pub async fn insert_study(
        &self,
        study: &StudyRow,
        runs: &[NewRun],
        max_queued: i64,
    ) -> Result<bool> {
        let mut tx = self.write.begin().await?;
        let queued: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE state = 'queued'")
            .fetch_one(&mut *tx)
            .await?;
        if queued + runs.len() as i64 > max_queued {
            return Ok(false);
        }
        sqlx::query(
            "INSERT INTO studies (id, name, spec, design, created_ms) VALUES (?, ?, ?, ?, ?)",
        )
        .bind(&study.id)
        .bind(&study.name)
        .bind(&study.spec)
        .bind(&study.design)
        .bind(study.created_ms)
        .execute(&mut *tx)
        .await?;
        for r in runs {
            Self::insert_job_tx(&mut tx, &r.job, study.created_ms).await?;
            sqlx::query(
                "INSERT INTO runs (id, study_id, std_order, run_order, block, factors, job_id) \
                 VALUES (?, ?, ?, ?, ?, ?, ?)",
            )
            .bind(&r.id)
            .bind(&study.id)
            .bind(r.std_order)
            .bind(r.run_order)
            .bind(r.block)
            .bind(&r.factors)
            .bind(&r.job.id)
            .execute(&mut *tx)
            .await?;
        }
        tx.commit().await?;
        Ok(true)
    }

    /// Inserts one job unless the queue is full (then `Ok(false)`).
    pub async fn insert_job(&self, job: &NewJob, max_queued: i64) -> Result<bool> {
        let mut tx = self.write.begin().await?;
        let queued: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE state = 'queued'")
            .fetch_one(&mut *tx)
            .await?;
        if queued + 1 > max_queued {
            return Ok(false);
        }
        Self::insert_job_tx(&mut tx, job, now_ms()).await?;
        tx.commit().await?;
        Ok(true)
    }

    /// Records the confirmation job of a study (once: `false` if one was already set).
    pub async fn set_confirmation(
        &self,
        study_id: &str,
        job: &NewJob,
        point: &str,
        max_queued: i64,
    ) -> Result<bool> {
        let mut tx = self.write.begin().await?;
        let done: Option<Option<String>> =
            sqlx::query_scalar("SELECT confirmation_job_id FROM studies WHERE id = ?")
                .bind(study_id)
                .fetch_optional(&mut *tx)
                .await?;
        if !matches!(done, Some(None)) {
            return Ok(false);
        }
        let queued: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE state = 'queued'")
            .fetch_one(&mut *tx)
            .await?;
        if queued + 1 > max_queued {
            return Ok(false);
        }
        Self::insert_job_tx(&mut tx, job, now_ms()).await?;
        sqlx::query(
            "UPDATE studies SET confirmation_job_id = ?, confirmation_point = ? WHERE id = ?",
        )
        .bind(&job.id)
        .bind(point)
        .bind(study_id)
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(true)
    }

    /// Claims the oldest queued job for `worker` with a lease of `lease_ms`.
    pub async fn claim(&self, worker: &str, lease_ms: i64) -> Result<Option<Claimed>> {
        let now = now_ms();
        let row = sqlx::query(
            "UPDATE jobs SET state = 'running', attempts = attempts + 1, lease_worker = ?1, \
               lease_heartbeat_ms = ?2, lease_expires_ms = ?3, started_ms = ?2, progress = 0, error = NULL \
             WHERE id = (SELECT id FROM jobs WHERE state = 'queued' AND cancel_requested = 0 \
                         ORDER BY created_ms, rowid LIMIT 1) \
             RETURNING id, kind, payload, attempts, max_attempts, particles, study_id",
        )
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
        let r = sqlx::query(
            "UPDATE jobs SET lease_heartbeat_ms = ?, lease_expires_ms = ?, progress = ? \
             WHERE id = ? AND lease_worker = ? AND state = 'running' AND cancel_requested = 0",
        )
        .bind(now)
        .bind(now + lease_ms)
        .bind(progress)
        .bind(job)
        .bind(worker)
        .execute(&self.write)
        .await?;
        Ok(r.rows_affected() == 1)
    }

    /// Writes the result and marks the job succeeded, if this worker still holds
    /// it. `false`: it did not (nothing written).
    pub async fn complete(
        &self,
        job: &str,
        worker: &str,
        scalars: &str,
        result: &str,
        particle_steps_per_s: f64,
        wall_s: f64,
    ) -> Result<bool> {
        let now = now_ms();
        let mut tx = self.write.begin().await?;
        let r = sqlx::query(
            "UPDATE jobs SET state = 'succeeded', progress = 1, finished_ms = ?, wall_s = ?, \
               lease_worker = NULL, lease_expires_ms = NULL \
             WHERE id = ? AND lease_worker = ? AND state = 'running'",
        )
        .bind(now)
        .bind(wall_s)
        .bind(job)
        .bind(worker)
        .execute(&mut *tx)
        .await?;
        if r.rows_affected() != 1 {
            return Ok(false);
        }
        let ins = sqlx::query(
            "INSERT INTO results (job_id, scalars, result, particle_steps_per_s, written_ms) \
             VALUES (?, ?, ?, ?, ?) ON CONFLICT(job_id) DO NOTHING",
        )
        .bind(job)
        .bind(scalars)
        .bind(result)
        .bind(particle_steps_per_s)
        .bind(now)
        .execute(&mut *tx)
        .await?;
        if ins.rows_affected() != 1 {
            tracing::warn!(job, "a result was already stored; the new one is dropped");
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
        sqlx::query(
            "UPDATE jobs SET state = CASE WHEN ?1 AND attempts < max_attempts THEN 'queued' ELSE 'failed' END, \
               error = ?2, finished_ms = ?3, lease_worker = NULL, lease_expires_ms = NULL \
             WHERE id = ?4 AND lease_worker = ?5 AND state = 'running'",
        )
        .bind(retry)
        .bind(error)
        .bind(now_ms())
        .bind(job)
        .bind(worker)
        .execute(&self.write)
        .await
        .map(|_| ())
    }

    /// Re-queues running jobs whose lease expired: the process running them
    /// stopped (its heartbeat renews the lease however long the run takes).
    /// That is not the run's failure, so the attempt is not counted; a job
    /// interrupted `max_interruptions` times (one that takes its process down
    /// with it) fails. Returns how many were touched.
    pub async fn requeue_expired(&self, max_interruptions: i64) -> Result<u64> {
        let r = sqlx::query(
            "UPDATE jobs SET state = CASE WHEN interruptions + 1 < ?2 THEN 'queued' ELSE 'failed' END, \
               error = 'lease of ' || COALESCE(lease_worker, '?') || ' expired: the process running it stopped (interruption ' \
                 || (interruptions + 1) || ' of at most ' || ?2 || '; not counted as an attempt)', \
               attempts = MAX(attempts - 1, 0), interruptions = interruptions + 1, \
               lease_worker = NULL, lease_expires_ms = NULL, progress = 0, \
               finished_ms = CASE WHEN interruptions + 1 < ?2 THEN finished_ms ELSE ?1 END \
             WHERE state = 'running' AND lease_expires_ms < ?1",
        )
        .bind(now_ms())
        .bind(max_interruptions)
        .execute(&self.write)
        .await?;
        Ok(r.rows_affected())
    }

    /// Re-queues a failed job with fresh attempts and returns it as re-queued
    /// (read in the same statement, so a worker that claims it at once does
    /// not change the answer); `None` when there is no such job or it is not
    /// failed (it is then left as it is).
    pub async fn retry_job(&self, id: &str) -> Result<Option<JobRow>> {
        let row = sqlx::query(&format!(
            "UPDATE jobs SET {REQUEUED_FRESH} WHERE id = ? AND state = 'failed' RETURNING {JOB_COLS}"
        ))
        .bind(id)
        .fetch_optional(&self.write)
        .await?;
        Ok(row.as_ref().map(job_row))
    }

    /// Hands back the jobs a stopping process holds (worker ids starting with
    /// `instance`), so they run again at once elsewhere or at the next start;
    /// the interrupted attempt is not counted.
    pub async fn release_leases(&self, instance: &str) -> Result<u64> {
        let r = sqlx::query(
            "UPDATE jobs SET state = 'queued', attempts = MAX(attempts - 1, 0), lease_worker = NULL, \
               lease_expires_ms = NULL, progress = 0 \
             WHERE state = 'running' AND substr(lease_worker, 1, length(?1)) = ?1",
        )
        .bind(format!("{instance}-"))
        .execute(&self.write)
        .await?;
        Ok(r.rows_affected())
    }

    /// A job's state (None: no such job), read on the writer so it sees the
    /// write just made.
    async fn job_state(&self, id: &str) -> Result<Option<String>> {
        sqlx::query_scalar("SELECT state FROM jobs WHERE id = ?")
            .bind(id)
            .fetch_optional(&self.write)
            .await
    }

    /// Cancels a queued or running job; returns its state afterwards (None: no such job).
    pub async fn cancel_job(&self, id: &str) -> Result<Option<String>> {
        sqlx::query(
            "UPDATE jobs SET state = 'cancelled', cancel_requested = 1, finished_ms = ?, \
               lease_worker = NULL, lease_expires_ms = NULL \
             WHERE id = ? AND state IN ('queued', 'running')",
        )
        .bind(now_ms())
        .bind(id)
        .execute(&self.write)
        .await?;
        self.job_state(id).await
    }

    /// Cancels a study and its unfinished jobs; returns the ids of the jobs cancelled.
    pub async fn cancel_study(&self, id: &str) -> Result<Option<Vec<String>>> {
        let mut tx = self.write.begin().await?;
        let r = sqlx::query("UPDATE studies SET cancelled = 1 WHERE id = ?")
            .bind(id)
            .execute(&mut *tx)
            .await?;
        if r.rows_affected() == 0 {
            return Ok(None);
        }
        let ids: Vec<String> = sqlx::query_scalar(
            "UPDATE jobs SET state = 'cancelled', cancel_requested = 1, finished_ms = ?, \
               lease_worker = NULL, lease_expires_ms = NULL \
             WHERE study_id = ? AND state IN ('queued', 'running') RETURNING id",
        )
        .bind(now_ms())
        .bind(id)
        .fetch_all(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(Some(ids))
    }

    /// Puts a study back to work: re-queues its failed jobs (and with
    /// `cancelled` also its cancelled ones, clearing the study's cancelled
    /// flag: `remora study resume`) with fresh attempts. Succeeded jobs keep
    /// their results; running ones keep their lease (a dead holder's lease
    /// expires and the reaper re-queues it). Returns how many jobs were
    /// re-queued; `None` when there is no such study.
    pub async fn requeue_study(&self, id: &str, cancelled: bool) -> Result<Option<u64>> {
        let mut tx = self.write.begin().await?;
        let exists: Option<String> = sqlx::query_scalar("SELECT id FROM studies WHERE id = ?")
            .bind(id)
            .fetch_optional(&mut *tx)
            .await?;
        if exists.is_none() {
            return Ok(None);
        }
        if cancelled {
            sqlx::query("UPDATE studies SET cancelled = 0 WHERE id = ?")
                .bind(id)
                .execute(&mut *tx)
                .await?;
        }
        let n = sqlx::query(&format!(
            "UPDATE jobs SET {REQUEUED_FRESH}, cancel_requested = 0 \
             WHERE study_id = ?1 AND (state = 'failed' OR (?2 AND state = 'cancelled'))"
        ))
        .bind(id)
        .bind(cancelled)
        .execute(&mut *tx)
        .await?
        .rows_affected();
        tx.commit().await?;
        Ok(Some(n))
    }

    /// Deletes a study outright: its results, runs and jobs (the
    /// confirmation run's too) and the study, in one transaction. Returns
    /// false when there is no such study.
    pub async fn purge_study(&self, id: &str) -> Result<bool> {
        let mut tx = self.write.begin().await?;
        sqlx::query("DELETE FROM results WHERE job_id IN (SELECT id FROM jobs WHERE study_id = ?)")
            .bind(id)
            .execute(&mut *tx)
            .await?;
        sqlx::query("DELETE FROM runs WHERE study_id = ?")
            .bind(id)
            .execute(&mut *tx)
            .await?;
        sqlx::query("DELETE FROM jobs WHERE study_id = ?")
            .bind(id)
            .execute(&mut *tx)
            .await?;
        let n = sqlx::query("DELETE FROM studies WHERE id = ?")
            .bind(id)
            .execute(&mut *tx)
            .await?
            .rows_affected();
        tx.commit().await?;
        Ok(n > 0)
    }

    pub async fn get_study(&self, id: &str) -> Result<Option<StudyRow>> {
        let r = sqlx::query("SELECT * FROM studies WHERE id = ?")
            .bind(id)
            .fetch_optional(&self.read)
            .await?;
        Ok(r.as_ref().map(study_row))
    }

    pub async fn list_studies(&self, limit: i64, offset: i64) -> Result<(Vec<StudyRow>, i64)> {
        let rows = sqlx::query(
            "SELECT * FROM studies ORDER BY created_ms DESC, rowid DESC LIMIT ? OFFSET ?",
        )
        .bind(limit)
        .bind(offset)
        .fetch_all(&self.read)
        .await?;
        let total = sqlx::query_scalar("SELECT COUNT(*) FROM studies")
            .fetch_one(&self.read)
            .await?;
        Ok((rows.iter().map(study_row).collect(), total))
    }

    pub async fn study_runs(&self, study: &str) -> Result<Vec<RunView>> {
        let rows = sqlx::query(
            "SELECT r.id, r.std_order, r.run_order, r.block, r.factors, r.job_id, j.state, j.progress, \
               j.attempts, j.error, res.scalars, json_extract(j.payload, '$.scenario.seed') AS seed \
             FROM runs r JOIN jobs j ON j.id = r.job_id LEFT JOIN results res ON res.job_id = r.job_id \
             WHERE r.study_id = ? ORDER BY r.std_order",
        )
        .bind(study)
        .fetch_all(&self.read)
        .await?;
        Ok(rows
            .iter()
            .map(|r| RunView {
                id: r.get("id"),
                std_order: r.get("std_order"),
                run_order: r.get("run_order"),
                block: r.get("block"),
                factors: r.get("factors"),
                job_id: r.get("job_id"),
                state: Status::stored(r.get("state")),
                progress: r.get("progress"),
                attempts: r.get("attempts"),
                error: r.get("error"),
                scalars: r.get("scalars"),
                seed: r.try_get::<Option<i64>, _>("seed").ok().flatten(),
            })
            .collect())
    }

    pub async fn get_job(&self, id: &str) -> Result<Option<JobRow>> {
        let r = sqlx::query(&format!("SELECT {JOB_COLS} FROM jobs WHERE id = ?"))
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
        let rows = sqlx::query(&format!(
            "SELECT {JOB_COLS} FROM jobs {filter} ORDER BY created_ms, rowid LIMIT ?3 OFFSET ?4"
        ))
        .bind(state)
        .bind(study)
        .bind(limit)
        .bind(offset)
        .fetch_all(&self.read)
        .await?;
        let total = sqlx::query_scalar(&format!("SELECT COUNT(*) FROM jobs {filter}"))
            .bind(state)
            .bind(study)
            .fetch_one(&self.read)
            .await?;
        Ok((rows.iter().map(job_row).collect(), total))
    }

    /// The stored result of a job (the SimResult JSON).
    pub async fn job_result(&self, id: &str) -> Result<Option<String>> {
        sqlx::query_scalar("SELECT result FROM results WHERE job_id = ?")
            .bind(id)
            .fetch_optional(&self.read)
            .await
    }

    pub async fn jobs_by_state(&self) -> Result<Vec<(String, i64)>> {
        let rows = sqlx::query("SELECT state, COUNT(*) AS n FROM jobs GROUP BY state")
            .fetch_all(&self.read)
            .await?;
        Ok(rows.iter().map(|r| (r.get("state"), r.get("n"))).collect())
    }

    pub async fn results_count(&self) -> Result<i64> {
        sqlx::query_scalar("SELECT COUNT(*) FROM results")
            .fetch_one(&self.read)
            .await
    }

    /// `legacy`: the same body's fingerprint as an older version stored it,
    /// accepted as a match for keys stored then.
    pub async fn idempotency_begin(
        &self,
        key: &str,
        route: &str,
        hash: &str,
        legacy: Option<&str>,
    ) -> Result<IdemBegin> {
        let ins = sqlx::query(
            "INSERT INTO idempotency_keys (key, route, request_hash, created_ms) VALUES (?, ?, ?, ?) \
             ON CONFLICT(key, route) DO NOTHING",
        )
        .bind(key)
        .bind(route)
        .bind(hash)
        .bind(now_ms())
        .execute(&self.write)
        .await?;
        if ins.rows_affected() == 1 {
            return Ok(IdemBegin::New);
        }
        let r = sqlx::query(
            "SELECT request_hash, status, location, body FROM idempotency_keys WHERE key = ? AND route = ?",
        )
        .bind(key)
        .bind(route)
        .fetch_one(&self.write)
        .await?;
        let stored: String = r.get("request_hash");
        if stored != hash && legacy != Some(stored.as_str()) {
            return Ok(IdemBegin::Mismatch);
        }
        Ok(match r.get::<Option<i64>, _>("status") {
            None => {
                // a request that never finished (the process died): take it over after a minute
                let took = sqlx::query(
                    "UPDATE idempotency_keys SET created_ms = ? \
                     WHERE key = ? AND route = ? AND status IS NULL AND created_ms < ?",
                )
                .bind(now_ms())
                .bind(key)
                .bind(route)
                .bind(now_ms() - 60_000)
                .execute(&self.write)
                .await?;
                if took.rows_affected() == 1 {
                    IdemBegin::New
                } else {
                    IdemBegin::InProgress
                }
            }
            Some(s) => IdemBegin::Replay {
                status: s as u16,
                location: r.get("location"),
                body: r.get::<Option<String>, _>("body").unwrap_or_default(),
            },
        })
    }

    pub async fn idempotency_finish(
        &self,
        key: &str,
        route: &str,
        status: u16,
        location: Option<&str>,
        body: &str,
    ) -> Result<()> {
        sqlx::query("UPDATE idempotency_keys SET status = ?, location = ?, body = ? WHERE key = ? AND route = ?")
            .bind(status as i64)
            .bind(location)
            .bind(body)
            .bind(key)
            .bind(route)
            .execute(&self.write)
            .await
            .map(|_| ())
    }

    /// Forgets a key whose request was refused (so a corrected retry may use it).
    pub async fn idempotency_abort(&self, key: &str, route: &str) -> Result<()> {
        sqlx::query("DELETE FROM idempotency_keys WHERE key = ? AND route = ? AND status IS NULL")
            .bind(key)
            .bind(route)
            .execute(&self.write)
            .await
            .map(|_| ())
    }
}
