//! Storage: SQLite through sqlx (WAL, foreign keys, migrations from
//! `migrations/` embedded in the binary and applied at open). Every write goes
//! through a one-connection pool so writers never race for SQLite's lock;
//! reads use a separate pool and see WAL snapshots.
//!
//! The queue's invariants live in the SQL here: a claim is one UPDATE … RETURNING,
//! a result is written in the same transaction that moves its job from
//! `running` (under this worker's lease) to `succeeded`, and `results` has the
//! job id as primary key, so a result is written at most once.

use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
use sqlx::SqlitePool;
use std::borrow::Cow;
use std::str::FromStr;
use std::time::Duration;

mod calibrations;
mod idempotency;
mod jobs;
mod recordings;
mod studies;

pub use calibrations::{CalibrationRow, CalibrationRun};
pub use idempotency::IdemBegin;
pub use jobs::{Claimed, JobRow, NewJob};
pub use recordings::RecordingRow;
pub use studies::{ComparisonRunView, NewComparisonRun, NewRun, RunView, StudyRow};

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
    (
        3,
        "comparison",
        include_str!("../../migrations/0003_comparison.sql"),
    ),
    (
        4,
        "recordings",
        include_str!("../../migrations/0004_recordings.sql"),
    ),
    (
        5,
        "calibrations",
        include_str!("../../migrations/0005_calibrations.sql"),
    ),
    (
        6,
        "settled beds",
        include_str!("../../migrations/0006_settled_beds.sql"),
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

    /// Whether `adding` more jobs fit in the queue under `max_queued`.
    async fn queue_has_room(
        tx: &mut sqlx::SqliteConnection,
        adding: usize,
        max_queued: i64,
    ) -> Result<bool> {
        let queued: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE state = 'queued'")
            .fetch_one(tx)
            .await?;
        Ok(queued + adding as i64 <= max_queued)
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
}
