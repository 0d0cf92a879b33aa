//! Storage behind one seam: SQLite (the embedded default, a file) or
//! PostgreSQL (`postgres://…`: one queue shared by a server and workers on
//! many hosts), both through sqlx. The SQL is written once, in SQLite's
//! dialect with `?`/`?N` parameters; [`Backend::sql`] turns it into
//! PostgreSQL's (`$N`, `seq` for `rowid`, jsonb for `json_extract`) where it
//! differs. Each backend has its migrations (`migrations/` and
//! `migrations/postgres/`, kept in step), embedded in the binary and applied
//! at open.
//!
//! The queue's invariants live in the SQL here: a claim is one UPDATE …
//! RETURNING (with `FOR UPDATE SKIP LOCKED` on PostgreSQL, so workers on
//! several hosts never take the same job), a result is written in the same
//! transaction that moves its job from `running` (under this worker's lease)
//! to `succeeded`, and `results` has the job id as primary key, so a result
//! is written at most once. Write transactions are serialized as SQLite's
//! single writer is: on SQLite by a one-connection write pool, on PostgreSQL
//! by a transaction-scoped advisory lock, so a check-then-write (the queue
//! limit, a study's confirmation run) sees no other writer between the two.

use sqlx::any::AnyPoolOptions;
use sqlx::sqlite::SqliteConnectOptions;
use sqlx::{AnyConnection, AnyPool};
use sqlx::{Executor, Transaction};
use std::borrow::Cow;
use std::str::FromStr;
use std::time::Duration;

mod calibrations;
mod idempotency;
mod jobs;
mod recordings;
mod studies;

pub use calibrations::{CalibrationRow, CalibrationRun, Linked};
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

type Migrations = &'static [(i64, &'static str, &'static str)];

const MIGRATIONS: Migrations = &[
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
    (
        7,
        "job dependencies",
        include_str!("../../migrations/0007_job_deps.sql"),
    ),
];

/// The same schema in PostgreSQL's types (BIGINT for INTEGER, DOUBLE
/// PRECISION for REAL, BYTEA for BLOB, a `seq` column where SQLite orders by
/// `rowid`), version for version.
const MIGRATIONS_PG: Migrations = &[
    (
        1,
        "init",
        include_str!("../../migrations/postgres/0001_init.sql"),
    ),
    (
        2,
        "interruptions",
        include_str!("../../migrations/postgres/0002_interruptions.sql"),
    ),
    (
        3,
        "comparison",
        include_str!("../../migrations/postgres/0003_comparison.sql"),
    ),
    (
        4,
        "recordings",
        include_str!("../../migrations/postgres/0004_recordings.sql"),
    ),
    (
        5,
        "calibrations",
        include_str!("../../migrations/postgres/0005_calibrations.sql"),
    ),
    (
        6,
        "settled beds",
        include_str!("../../migrations/postgres/0006_settled_beds.sql"),
    ),
    (
        7,
        "job dependencies",
        include_str!("../../migrations/postgres/0007_job_deps.sql"),
    ),
];

fn migrator(set: Migrations) -> sqlx::migrate::Migrator {
    let migrations = set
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

/// The file behind a SQLite URL (`None` for an in-memory, unparsable or
/// PostgreSQL one).
pub fn database_file(url: &str) -> Option<std::path::PathBuf> {
    if Backend::of_url(url) != Backend::Sqlite {
        return None;
    }
    let opts = SqliteConnectOptions::from_str(url).ok()?;
    let f = opts.get_filename();
    (f.to_str() != Some(":memory:")).then(|| f.to_path_buf())
}

/// The columns of a job put back in the queue with fresh attempts (retry,
/// resume).
const REQUEUED_FRESH: &str = "state = 'queued', attempts = 0, interruptions = 0, error = NULL, \
     lease_worker = NULL, lease_expires_ms = NULL, progress = 0, finished_ms = NULL";

/// The database behind a store.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    Sqlite,
    Postgres,
}

/// The channel a PostgreSQL store announces new or re-queued work on
/// (`NOTIFY`); workers `LISTEN` to it instead of polling.
pub const JOBS_CHANNEL: &str = "remora_jobs";
/// The channel a PostgreSQL store announces a job's end on (payload: its
/// study id, or empty), so a server's event streams hear of runs that
/// workers elsewhere finished.
pub const ENDED_CHANNEL: &str = "remora_ended";
/// The advisory lock that serializes write transactions on PostgreSQL.
const WRITE_LOCK: i64 = 0x7265_6d6f_7261; // "remora"

impl Backend {
    /// `postgres://` or `postgresql://`: PostgreSQL; anything else: SQLite.
    pub fn of_url(url: &str) -> Backend {
        if url.starts_with("postgres://") || url.starts_with("postgresql://") {
            Backend::Postgres
        } else {
            Backend::Sqlite
        }
    }

    /// `sql` (SQLite's dialect) in this backend's dialect.
    pub fn sql<'a>(self, sql: &'a str) -> Cow<'a, str> {
        match self {
            Backend::Sqlite => Cow::Borrowed(sql),
            Backend::Postgres => Cow::Owned(to_postgres(sql)),
        }
    }
}

/// SQLite's dialect as the store writes it, in PostgreSQL's: `?N` → `$N`
/// and each bare `?` → the next `$k` (outside string literals), `rowid` →
/// `seq`, and the one JSON path the store reads (`json_extract(X,
/// '$.scenario.seed')`) through jsonb, as an integer when it is one.
fn to_postgres(sql: &str) -> String {
    const SEED: &str = "json_extract(j.payload, '$.scenario.seed')";
    const SEED_PG: &str =
        "(CASE WHEN (j.payload::jsonb #>> '{scenario,seed}') ~ '^-?[0-9]{1,18}$' \
         THEN CAST(j.payload::jsonb #>> '{scenario,seed}' AS BIGINT) END)";
    let sql = sql.replace(SEED, "\u{1}");
    let b = sql.as_bytes();
    let mut out = String::with_capacity(sql.len() + 16);
    let (mut i, mut next) = (0, 1);
    let mut in_str = false;
    while i < b.len() {
        let c = b[i] as char;
        if in_str {
            // multi-byte characters are copied whole
            let ch = sql[i..].chars().next().unwrap_or(' ');
            out.push(ch);
            in_str = ch != '\'';
            i += ch.len_utf8();
            continue;
        }
        match c {
            '\'' => {
                in_str = true;
                out.push(c);
                i += 1;
            }
            '?' => {
                let mut j = i + 1;
                while j < b.len() && b[j].is_ascii_digit() {
                    j += 1;
                }
                if j > i + 1 {
                    out.push('$');
                    out.push_str(&sql[i + 1..j]);
                } else {
                    out.push_str(&format!("${next}"));
                    next += 1;
                }
                i = j;
            }
            _ if sql[i..].starts_with("rowid")
                && (i == 0 || !(b[i - 1] as char).is_ascii_alphanumeric() && b[i - 1] != b'_')
                && b.get(i + 5)
                    .is_none_or(|&n| !(n as char).is_ascii_alphanumeric() && n != b'_') =>
            {
                out.push_str("seq");
                i += 5;
            }
            _ => {
                // multi-byte characters are copied whole
                let ch = sql[i..].chars().next().unwrap_or(' ');
                out.push(ch);
                i += ch.len_utf8();
            }
        }
    }
    out.replace('\u{1}', SEED_PG)
}

#[derive(Clone)]
pub struct Store {
    /// Reads. The pools are the store's own: everything else goes through
    /// its methods.
    read: AnyPool,
    /// Writes (one connection on SQLite).
    write: AnyPool,
    backend: Backend,
    url: String,
}

impl Store {
    /// Opens (creating a SQLite file and its folder if needed) and migrates.
    /// `url`: `sqlite://FILE` (or a path) or `postgres://USER@HOST/DB`.
    pub async fn open(url: &str) -> anyhow::Result<Store> {
        sqlx::any::install_default_drivers();
        match Backend::of_url(url) {
            Backend::Sqlite => Self::open_sqlite(url).await,
            Backend::Postgres => Self::open_postgres(url).await,
        }
    }

    async fn open_sqlite(url: &str) -> anyhow::Result<Store> {
        use anyhow::Context;
        let opts = SqliteConnectOptions::from_str(url)
            .with_context(|| format!("--db: not a SQLite or PostgreSQL URL: {url}"))?
            .create_if_missing(true)
            .foreign_keys(true)
            .busy_timeout(Duration::from_secs(10));
        let file = opts.get_filename().to_path_buf();
        if let Some(dir) = file.parent() {
            if !dir.as_os_str().is_empty() && file.to_str() != Some(":memory:") {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("cannot create {}", dir.display()))?;
            }
        }
        // create and migrate through the native driver (the file, WAL)
        {
            let native = sqlx::sqlite::SqlitePoolOptions::new()
                .max_connections(1)
                .connect_with(
                    opts.clone()
                        .journal_mode(sqlx::sqlite::SqliteJournalMode::Wal),
                )
                .await
                .with_context(|| format!("cannot open {url}"))?;
            migrator(MIGRATIONS)
                .run(&native)
                .await
                .context("applying migrations")?;
            native.close().await;
        }
        // the same file through the seam: the URL names it, every
        // connection sets what a URL cannot say
        let any_url = format!("sqlite://{}", file.display());
        let pool = |n: u32| {
            AnyPoolOptions::new()
                .max_connections(n)
                .after_connect(|conn, _| {
                    Box::pin(async move {
                        conn.execute(
                            "PRAGMA journal_mode = WAL; PRAGMA synchronous = NORMAL; \
                             PRAGMA foreign_keys = ON; PRAGMA busy_timeout = 10000;",
                        )
                        .await
                        .map(|_| ())
                    })
                })
        };
        let write = pool(1)
            .connect(&any_url)
            .await
            .with_context(|| format!("cannot open {url}"))?;
        let read = pool(4)
            .connect(&any_url)
            .await
            .with_context(|| format!("cannot open {url}"))?;
        Ok(Store {
            read,
            write,
            backend: Backend::Sqlite,
            url: url.to_string(),
        })
    }

    async fn open_postgres(url: &str) -> anyhow::Result<Store> {
        use anyhow::Context;
        {
            use sqlx::Connection;
            // one connection (not a pool) so that a refusal names its cause
            let mut native = tokio::time::timeout(
                Duration::from_secs(30),
                sqlx::postgres::PgConnection::connect(url),
            )
            .await
            .map_err(|_| anyhow::anyhow!("no answer in 30 s"))
            .and_then(|r| r.map_err(anyhow::Error::from))
            .with_context(|| format!("--db: cannot connect to {}", redact(url)))?;
            // sqlx's migrator holds an advisory lock: processes starting
            // together migrate once
            migrator(MIGRATIONS_PG)
                .run(&mut native)
                .await
                .context("applying migrations")?;
            native.close().await?;
        }
        let pool = |n: u32| {
            AnyPoolOptions::new()
                .max_connections(n)
                .acquire_timeout(Duration::from_secs(30))
        };
        let write = pool(4)
            .connect(url)
            .await
            .with_context(|| format!("--db: cannot connect to {}", redact(url)))?;
        let read = pool(4)
            .connect(url)
            .await
            .with_context(|| format!("--db: cannot connect to {}", redact(url)))?;
        Ok(Store {
            read,
            write,
            backend: Backend::Postgres,
            url: url.to_string(),
        })
    }

    pub fn backend(&self) -> Backend {
        self.backend
    }

    /// The URL the store was opened with (a PostgreSQL one is what a
    /// `LISTEN` connection needs).
    pub fn url(&self) -> &str {
        &self.url
    }

    /// `sql` in this store's dialect.
    fn sql<'a>(&self, sql: &'a str) -> Cow<'a, str> {
        self.backend.sql(sql)
    }

    /// A write transaction: on PostgreSQL it first takes the store's write
    /// lock (released at commit or rollback), as SQLite's one writer does.
    async fn begin(&self) -> Result<Transaction<'static, sqlx::Any>> {
        let mut tx = self.write.begin().await?;
        if self.backend == Backend::Postgres {
            sqlx::query("SELECT pg_advisory_xact_lock($1)")
                .bind(WRITE_LOCK)
                .execute(&mut *tx)
                .await?;
        }
        Ok(tx)
    }

    /// On PostgreSQL, tells the workers listening that there is work (sent
    /// at `tx`'s commit); nothing on SQLite (one process, told in memory).
    async fn announce_work(&self, tx: &mut AnyConnection) -> Result<()> {
        if self.backend == Backend::Postgres {
            sqlx::query("SELECT pg_notify($1, '')")
                .bind(JOBS_CHANNEL)
                .execute(tx)
                .await?;
        }
        Ok(())
    }

    /// On PostgreSQL, tells every listening worker that there is work now
    /// (jobs handed back or re-queued outside a transaction).
    pub async fn announce_work_now(&self) -> Result<()> {
        if self.backend == Backend::Postgres {
            sqlx::query("SELECT pg_notify($1, '')")
                .bind(JOBS_CHANNEL)
                .execute(&self.write)
                .await?;
        }
        Ok(())
    }

    /// On PostgreSQL, tells every listening process that a job of `study`
    /// (none: a job of its own) ended, so a server whose runs finish on
    /// other hosts updates its event streams and its studies' next steps.
    pub async fn announce_ended(&self, study: Option<&str>) -> Result<()> {
        if self.backend == Backend::Postgres {
            sqlx::query("SELECT pg_notify($1, $2)")
                .bind(ENDED_CHANNEL)
                .bind(study.unwrap_or(""))
                .execute(&self.write)
                .await?;
        }
        Ok(())
    }

    pub async fn ping(&self) -> Result<()> {
        sqlx::query(&self.sql("SELECT 1"))
            .execute(&self.read)
            .await
            .map(|_| ())
    }

    /// SQLite's `PRAGMA integrity_check` ("ok" when sound); PostgreSQL
    /// keeps its own consistency and answers "ok" when it answers.
    pub async fn integrity_check(&self) -> Result<String> {
        match self.backend {
            Backend::Sqlite => {
                sqlx::query_scalar("PRAGMA integrity_check")
                    .fetch_one(&self.write)
                    .await
            }
            Backend::Postgres => self.ping().await.map(|_| "ok".to_string()),
        }
    }

    /// Whether `adding` more jobs fit in the queue under `max_queued`.
    async fn queue_has_room(
        &self,
        tx: &mut AnyConnection,
        adding: usize,
        max_queued: i64,
    ) -> Result<bool> {
        let queued: i64 =
            sqlx::query_scalar(&self.sql("SELECT COUNT(*) FROM jobs WHERE state = 'queued'"))
                .fetch_one(tx)
                .await?;
        Ok(queued + adding as i64 <= max_queued)
    }

    async fn insert_job_tx(&self, tx: &mut AnyConnection, j: &NewJob, now: i64) -> Result<()> {
        sqlx::query(&self.sql("INSERT INTO jobs (id, kind, payload, study_id, state, max_attempts, particles, created_ms) \
             VALUES (?, ?, ?, ?, 'queued', ?, ?, ?)",))
        .bind(&j.id)
        .bind(&j.kind)
        .bind(&j.payload)
        .bind(&j.study_id)
        .bind(j.max_attempts)
        .bind(j.particles)
        .bind(now)
        .execute(&mut *tx)
        .await?;
        self.announce_work(tx).await
    }
}

/// `url` without its password (for messages).
pub fn redact(url: &str) -> String {
    match (url.find("://"), url.rfind('@')) {
        (Some(s), Some(at)) if at > s => {
            let cred = &url[s + 3..at];
            match cred.find(':') {
                Some(c) => format!("{}{}:***{}", &url[..s + 3], &cred[..c], &url[at..]),
                None => url.to_string(),
            }
        }
        _ => url.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn postgres_dialect_numbers_parameters_outside_literals() {
        assert_eq!(
            to_postgres("UPDATE t SET a = ?, b = '?' || ? WHERE c = ?"),
            "UPDATE t SET a = $1, b = '?' || $2 WHERE c = $3"
        );
        assert_eq!(
            to_postgres("SELECT ?1 IS NULL OR k = ?1 LIMIT ?2"),
            "SELECT $1 IS NULL OR k = $1 LIMIT $2"
        );
        assert_eq!(
            to_postgres("ORDER BY created_ms, rowid DESC, rowid_x, my_rowid"),
            "ORDER BY created_ms, seq DESC, rowid_x, my_rowid"
        );
        assert!(
            to_postgres("SELECT json_extract(j.payload, '$.scenario.seed') AS seed")
                .contains("#>> '{scenario,seed}'")
        );
        assert_eq!(to_postgres("SELECT 'é?' , ?"), "SELECT 'é?' , $1");
        assert_eq!(Backend::Sqlite.sql("a = ?"), "a = ?");
    }

    #[test]
    fn urls_pick_the_backend_and_hide_passwords() {
        assert_eq!(Backend::of_url("postgres://u@h/db"), Backend::Postgres);
        assert_eq!(Backend::of_url("postgresql://u@h/db"), Backend::Postgres);
        assert_eq!(Backend::of_url("sqlite://remora.db"), Backend::Sqlite);
        assert_eq!(database_file("postgres://u@h/db"), None);
        assert_eq!(
            redact("postgres://u:secret@h:5/db"),
            "postgres://u:***@h:5/db"
        );
        assert_eq!(redact("postgres://u@h/db"), "postgres://u@h/db");
    }
}
