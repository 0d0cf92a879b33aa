//! Calibrations: the request, the loop's state after its last step, and the
//! runs linked to their jobs. Each step is one transaction: the state that
//! asked a wave is stored with the wave's jobs, the state that told it with
//! the new count, so a restart resumes from a consistent pair.

use super::{now_ms, NewJob, Result, Store};
use sqlx::Row;

/// A calibration as stored.
#[derive(Debug, Clone)]
pub struct CalibrationRow {
    pub id: String,
    pub flow: String,
    pub request: String,
    /// The recordings it was given, in their format (a JSON array).
    pub recordings: String,
    pub state: String,
    pub status: String,
    pub report: Option<String>,
    pub error: Option<String>,
    pub dem_runs: i64,
    pub planned_runs: i64,
    pub created_ms: i64,
    pub updated_ms: i64,
}

fn row(r: &sqlx::any::AnyRow) -> CalibrationRow {
    CalibrationRow {
        id: r.get("id"),
        flow: r.get("flow"),
        request: r.get("request"),
        recordings: r.get("recordings"),
        state: r.get("state"),
        status: r.get("status"),
        report: r.get("report"),
        error: r.get("error"),
        dem_runs: r.get("dem_runs"),
        planned_runs: r.get("planned_runs"),
        created_ms: r.get("created_ms"),
        updated_ms: r.get("updated_ms"),
    }
}

/// A run of a calibration and its job.
#[derive(Debug, Clone)]
pub struct CalibrationRun {
    pub key: String,
    pub job_id: String,
    pub label: String,
    pub state: String,
    pub error: Option<String>,
    pub progress: f64,
}

const COLS: &str = "id, flow, request, recordings, state, status, report, error, dem_runs, \
                    planned_runs, created_ms, updated_ms";

impl Store {
    pub async fn insert_calibration(&self, c: &CalibrationRow) -> Result<()> {
        sqlx::query(&self.sql(&format!(
            "INSERT INTO calibrations ({COLS}) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"
        )))
        .bind(&c.id)
        .bind(&c.flow)
        .bind(&c.request)
        .bind(&c.recordings)
        .bind(&c.state)
        .bind(&c.status)
        .bind(&c.report)
        .bind(&c.error)
        .bind(c.dem_runs)
        .bind(c.planned_runs)
        .bind(c.created_ms)
        .bind(c.updated_ms)
        .execute(&self.write)
        .await?;
        Ok(())
    }

    pub async fn get_calibration(&self, id: &str) -> Result<Option<CalibrationRow>> {
        let r = sqlx::query(&self.sql(&format!("SELECT {COLS} FROM calibrations WHERE id = ?")))
            .bind(id)
            .fetch_optional(&self.read)
            .await?;
        Ok(r.as_ref().map(row))
    }

    /// A page of calibrations, newest first, and the total.
    pub async fn list_calibrations(
        &self,
        limit: i64,
        offset: i64,
    ) -> Result<(Vec<CalibrationRow>, i64)> {
        let rows = sqlx::query(&self.sql(&format!(
            "SELECT {COLS} FROM calibrations ORDER BY created_ms DESC, id LIMIT ? OFFSET ?"
        )))
        .bind(limit)
        .bind(offset)
        .fetch_all(&self.read)
        .await?;
        let total: i64 = sqlx::query_scalar(&self.sql("SELECT COUNT(*) FROM calibrations"))
            .fetch_one(&self.read)
            .await?;
        Ok((rows.iter().map(row).collect(), total))
    }

    /// The ids of calibrations still running (to resume at start).
    pub async fn running_calibrations(&self) -> Result<Vec<String>> {
        sqlx::query_scalar(
            &self.sql("SELECT id FROM calibrations WHERE status = 'running' ORDER BY created_ms"),
        )
        .fetch_all(&self.read)
        .await
    }

    /// Whether every run linked to the calibration has ended (a step has
    /// nothing to do while one has not): one cheap query.
    pub async fn calibration_runs_ended(&self, id: &str) -> Result<bool> {
        let open: i64 = sqlx::query_scalar(&self.sql(
            "SELECT COUNT(*) FROM calibration_runs c JOIN jobs j ON j.id = c.job_id \
             WHERE c.calibration_id = ? AND j.state IN ('queued', 'running')",
        ))
        .bind(id)
        .fetch_one(&self.read)
        .await?;
        Ok(open == 0)
    }

    /// Stores the state that asked a wave and the wave's jobs, linked, in
    /// one transaction, if the calibration is still running with the state
    /// `expect` (the step that asked read it; another process may have
    /// stepped it since) and the queue has room.
    pub async fn add_calibration_runs(
        &self,
        id: &str,
        expect: &str,
        state: &str,
        runs: &[(String, String, NewJob)],
        max_queued: i64,
    ) -> Result<Linked> {
        let mut tx = self.begin().await?;
        let now = now_ms();
        let updated = sqlx::query(&self.sql(
            "UPDATE calibrations SET state = ?, updated_ms = ? WHERE id = ? AND state = ? AND status = 'running'",
        ))
        .bind(state)
        .bind(now)
        .bind(id)
        .bind(expect)
        .execute(&mut *tx)
        .await?
        .rows_affected();
        if updated == 0 {
            return Ok(Linked::Stale);
        }
        if !self.queue_has_room(&mut tx, runs.len(), max_queued).await? {
            return Ok(Linked::NoRoom);
        }
        for (key, label, job) in runs {
            self.insert_job_tx(&mut tx, job, now).await?;
            sqlx::query(&self.sql("INSERT INTO calibration_runs (calibration_id, run_key, job_id, label) VALUES (?, ?, ?, ?)",))
            .bind(id)
            .bind(key)
            .bind(&job.id)
            .bind(label)
            .execute(&mut *tx)
            .await?;
        }
        tx.commit().await?;
        Ok(Linked::Done)
    }

    /// Stores a step's state: after a wave was told, or the end (with the
    /// report, or the error it failed with), if the calibration is still
    /// running with the state `expect`. `Ok(false)`: another process stepped
    /// it first, and nothing was written.
    #[allow(clippy::too_many_arguments)]
    pub async fn save_calibration(
        &self,
        id: &str,
        expect: &str,
        state: &str,
        status: &str,
        dem_runs: i64,
        report: Option<&str>,
        error: Option<&str>,
    ) -> Result<bool> {
        let n = sqlx::query(&self.sql(
            "UPDATE calibrations SET state = ?, status = ?, dem_runs = ?, report = ?, error = ?, \
             updated_ms = ? WHERE id = ? AND state = ? AND status = 'running'",
        ))
        .bind(state)
        .bind(status)
        .bind(dem_runs)
        .bind(report)
        .bind(error)
        .bind(now_ms())
        .bind(id)
        .bind(expect)
        .execute(&self.write)
        .await?
        .rows_affected();
        Ok(n > 0)
    }

    /// Ends a calibration as failed with `error` (its state kept).
    pub async fn save_calibration_error(&self, id: &str, error: &str) -> Result<()> {
        sqlx::query(&self.sql("UPDATE calibrations SET status = 'failed', error = ?, updated_ms = ? WHERE id = ? AND status = 'running'",))
        .bind(error)
        .bind(now_ms())
        .bind(id)
        .execute(&self.write)
        .await?;
        Ok(())
    }

    /// The runs of a calibration with their jobs' states, in the order asked.
    pub async fn calibration_runs(&self, id: &str) -> Result<Vec<CalibrationRun>> {
        let rows = sqlx::query(&self.sql(
            "SELECT c.run_key, c.job_id, c.label, j.state, j.error, j.progress \
             FROM calibration_runs c JOIN jobs j ON j.id = c.job_id \
             WHERE c.calibration_id = ? ORDER BY c.rowid",
        ))
        .bind(id)
        .fetch_all(&self.read)
        .await?;
        Ok(rows
            .iter()
            .map(|r| CalibrationRun {
                key: r.get("run_key"),
                job_id: r.get("job_id"),
                label: r.get("label"),
                state: r.get("state"),
                error: r.get("error"),
                progress: r.get("progress"),
            })
            .collect())
    }
}

/// What linking a wave's runs did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Linked {
    Done,
    /// The queue has no room: nothing written, try again later.
    NoRoom,
    /// Another process stepped the calibration first: nothing written.
    Stale,
}
