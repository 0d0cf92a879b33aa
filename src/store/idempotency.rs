//! Idempotency keys: a request's first sight, its stored response, and its abort.

use super::{now_ms, Result, Store};
use sqlx::Row;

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
    /// `legacy`: the same body's fingerprint as an older version stored it,
    /// accepted as a match for keys stored then.
    pub async fn idempotency_begin(
        &self,
        key: &str,
        route: &str,
        hash: &str,
        legacy: Option<&str>,
    ) -> Result<IdemBegin> {
        let ins = sqlx::query(&self.sql("INSERT INTO idempotency_keys (key, route, request_hash, created_ms) VALUES (?, ?, ?, ?) \
             ON CONFLICT(key, route) DO NOTHING",))
        .bind(key)
        .bind(route)
        .bind(hash)
        .bind(now_ms())
        .execute(&self.write)
        .await?;
        if ins.rows_affected() == 1 {
            return Ok(IdemBegin::New);
        }
        let r = sqlx::query(&self.sql("SELECT request_hash, status, location, body FROM idempotency_keys WHERE key = ? AND route = ?",))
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
                let took = sqlx::query(&self.sql(
                    "UPDATE idempotency_keys SET created_ms = ? \
                     WHERE key = ? AND route = ? AND status IS NULL AND created_ms < ?",
                ))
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
        sqlx::query(&self.sql("UPDATE idempotency_keys SET status = ?, location = ?, body = ? WHERE key = ? AND route = ?"))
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
        sqlx::query(
            &self
                .sql("DELETE FROM idempotency_keys WHERE key = ? AND route = ? AND status IS NULL"),
        )
        .bind(key)
        .bind(route)
        .execute(&self.write)
        .await
        .map(|_| ())
    }
}
