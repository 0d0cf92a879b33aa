//! Lab recordings: an import is one transaction (all of a batch or none of
//! it), an id is stored once.

use super::{now_ms, Result, Store};
use sqlx::Row;

/// A recording as stored: its id, kind and body (the recording format's JSON).
#[derive(Debug, Clone)]
pub struct RecordingRow {
    pub id: String,
    pub kind: String,
    pub body: String,
    pub created_ms: i64,
}

fn row(r: &sqlx::any::AnyRow) -> RecordingRow {
    RecordingRow {
        id: r.get("id"),
        kind: r.get("kind"),
        body: r.get("body"),
        created_ms: r.get("created_ms"),
    }
}

impl Store {
    /// Inserts every (id, kind, body) in one transaction. `Ok(Err(id))`: the
    /// id is stored already and nothing of the batch was written.
    pub async fn insert_recordings(
        &self,
        rows: &[(String, String, String)],
    ) -> Result<std::result::Result<(), String>> {
        let mut tx = self.begin().await?;
        let now = now_ms();
        for (id, kind, body) in rows {
            let taken: Option<i64> =
                sqlx::query_scalar(&self.sql("SELECT 1 FROM recordings WHERE id = ?"))
                    .bind(id)
                    .fetch_optional(&mut *tx)
                    .await?;
            if taken.is_some() {
                tx.rollback().await?;
                return Ok(Err(id.clone()));
            }
            sqlx::query(
                &self
                    .sql("INSERT INTO recordings (id, kind, body, created_ms) VALUES (?, ?, ?, ?)"),
            )
            .bind(id)
            .bind(kind)
            .bind(body)
            .bind(now)
            .execute(&mut *tx)
            .await?;
        }
        tx.commit().await?;
        Ok(Ok(()))
    }

    /// A page of recordings (oldest first), optionally of one kind, and the total.
    pub async fn list_recordings(
        &self,
        kind: Option<&str>,
        limit: i64,
        offset: i64,
    ) -> Result<(Vec<RecordingRow>, i64)> {
        let rows = sqlx::query(&self.sql(
            "SELECT id, kind, body, created_ms FROM recordings \
             WHERE (?1 IS NULL OR kind = ?1) ORDER BY created_ms, id LIMIT ?2 OFFSET ?3",
        ))
        .bind(kind)
        .bind(limit)
        .bind(offset)
        .fetch_all(&self.read)
        .await?;
        let total: i64 = sqlx::query_scalar(
            &self.sql("SELECT COUNT(*) FROM recordings WHERE (?1 IS NULL OR kind = ?1)"),
        )
        .bind(kind)
        .fetch_one(&self.read)
        .await?;
        Ok((rows.iter().map(row).collect(), total))
    }

    pub async fn get_recording(&self, id: &str) -> Result<Option<RecordingRow>> {
        Ok(
            sqlx::query(
                &self.sql("SELECT id, kind, body, created_ms FROM recordings WHERE id = ?"),
            )
            .bind(id)
            .fetch_optional(&self.read)
            .await?
            .as_ref()
            .map(row),
        )
    }

    /// Deletes a recording; false when there was none.
    pub async fn delete_recording(&self, id: &str) -> Result<bool> {
        let r = sqlx::query(&self.sql("DELETE FROM recordings WHERE id = ?"))
            .bind(id)
            .execute(&self.write)
            .await?;
        Ok(r.rows_affected() > 0)
    }
}
