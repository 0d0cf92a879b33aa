//! Studies and their design points: inserting a study with its runs' jobs, the
//! confirmation run, cancelling, requeueing and purging, and the study listings.

use super::{now_ms, NewJob, Result, Store, REQUEUED_FRESH};
use crate::status::Status;
use sqlx::Row;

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

fn study_row(r: &sqlx::any::AnyRow) -> StudyRow {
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

/// A replicate run of the comparison to insert (with its job).
#[derive(Debug, Clone)]
pub struct NewComparisonRun {
    /// `optimum` or `baseline`.
    pub arm: String,
    pub replicate: i64,
    pub job: NewJob,
}

/// A replicate run of the comparison with its job's state and result.
#[derive(Debug, Clone)]
pub struct ComparisonRunView {
    pub arm: String,
    pub replicate: i64,
    pub job_id: String,
    pub state: Status,
    pub progress: f64,
    pub attempts: i64,
    pub error: Option<String>,
    pub scalars: Option<String>,
    pub seed: Option<i64>,
}

impl Store {
    /// Records the comparison runs of a study and queues their jobs (once:
    /// `false` if the study has them already, or they would put more than
    /// `max_queued` jobs in the queue).
    pub async fn insert_comparison(
        &self,
        study_id: &str,
        point: &str,
        runs: &[NewComparisonRun],
        max_queued: i64,
    ) -> Result<bool> {
        let mut tx = self.begin().await?;
        let have: i64 = sqlx::query_scalar(
            &self.sql("SELECT COUNT(*) FROM comparison_runs WHERE study_id = ?"),
        )
        .bind(study_id)
        .fetch_one(&mut *tx)
        .await?;
        if have > 0 {
            return Ok(false);
        }
        if !self.queue_has_room(&mut tx, runs.len(), max_queued).await? {
            return Ok(false);
        }
        let now = now_ms();
        for r in runs {
            self.insert_job_tx(&mut tx, &r.job, now).await?;
            sqlx::query(&self.sql("INSERT INTO comparison_runs (study_id, arm, replicate, job_id) VALUES (?, ?, ?, ?)",))
            .bind(study_id)
            .bind(&r.arm)
            .bind(r.replicate)
            .bind(&r.job.id)
            .execute(&mut *tx)
            .await?;
        }
        sqlx::query(&self.sql("UPDATE studies SET comparison_point = ? WHERE id = ?"))
            .bind(point)
            .bind(study_id)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(true)
    }

    /// The comparison runs of a study (baseline first, by replicate), and the
    /// optimum's factor values they ran at.
    pub async fn comparison_runs(
        &self,
        study: &str,
    ) -> Result<(Vec<ComparisonRunView>, Option<String>)> {
        let rows = sqlx::query(&self.sql("SELECT c.arm, c.replicate, c.job_id, j.state, j.progress, j.attempts, j.error,                res.scalars, json_extract(j.payload, '$.scenario.seed') AS seed              FROM comparison_runs c JOIN jobs j ON j.id = c.job_id              LEFT JOIN results res ON res.job_id = c.job_id              WHERE c.study_id = ? ORDER BY c.arm, c.replicate",))
        .bind(study)
        .fetch_all(&self.read)
        .await?;
        let point: Option<Option<String>> =
            sqlx::query_scalar(&self.sql("SELECT comparison_point FROM studies WHERE id = ?"))
                .bind(study)
                .fetch_optional(&self.read)
                .await?;
        let runs = rows
            .iter()
            .map(|r| ComparisonRunView {
                arm: r.get("arm"),
                replicate: r.get("replicate"),
                job_id: r.get("job_id"),
                state: Status::stored(r.get("state")),
                progress: r.get("progress"),
                attempts: r.get("attempts"),
                error: r.get("error"),
                scalars: r.get("scalars"),
                seed: r.try_get::<Option<i64>, _>("seed").ok().flatten(),
            })
            .collect();
        Ok((runs, point.flatten()))
    }

    /// Inserts a study, its runs and their jobs in one transaction, unless that
    /// would put more than `max_queued` jobs in the queue (then `Ok(false)`).
    pub async fn insert_study(
        &self,
        study: &StudyRow,
        runs: &[NewRun],
        max_queued: i64,
    ) -> Result<bool> {
        let mut tx = self.begin().await?;
        if !self.queue_has_room(&mut tx, runs.len(), max_queued).await? {
            return Ok(false);
        }
        sqlx::query(&self.sql(
            "INSERT INTO studies (id, name, spec, design, created_ms) VALUES (?, ?, ?, ?, ?)",
        ))
        .bind(&study.id)
        .bind(&study.name)
        .bind(&study.spec)
        .bind(&study.design)
        .bind(study.created_ms)
        .execute(&mut *tx)
        .await?;
        for r in runs {
            self.insert_job_tx(&mut tx, &r.job, study.created_ms)
                .await?;
            sqlx::query(&self.sql(
                "INSERT INTO runs (id, study_id, std_order, run_order, block, factors, job_id) \
                 VALUES (?, ?, ?, ?, ?, ?, ?)",
            ))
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

    /// Records the confirmation job of a study (once: `false` if one was already set).
    pub async fn set_confirmation(
        &self,
        study_id: &str,
        job: &NewJob,
        point: &str,
        max_queued: i64,
    ) -> Result<bool> {
        let mut tx = self.begin().await?;
        let done: Option<Option<String>> =
            sqlx::query_scalar(&self.sql("SELECT confirmation_job_id FROM studies WHERE id = ?"))
                .bind(study_id)
                .fetch_optional(&mut *tx)
                .await?;
        if !matches!(done, Some(None)) {
            return Ok(false);
        }
        if !self.queue_has_room(&mut tx, 1, max_queued).await? {
            return Ok(false);
        }
        self.insert_job_tx(&mut tx, job, now_ms()).await?;
        sqlx::query(&self.sql(
            "UPDATE studies SET confirmation_job_id = ?, confirmation_point = ? WHERE id = ?",
        ))
        .bind(&job.id)
        .bind(point)
        .bind(study_id)
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(true)
    }

    /// Cancels a study and its unfinished jobs; returns the ids of the jobs cancelled.
    pub async fn cancel_study(&self, id: &str) -> Result<Option<Vec<String>>> {
        let mut tx = self.begin().await?;
        let r = sqlx::query(&self.sql("UPDATE studies SET cancelled = 1 WHERE id = ?"))
            .bind(id)
            .execute(&mut *tx)
            .await?;
        if r.rows_affected() == 0 {
            return Ok(None);
        }
        let ids: Vec<String> = sqlx::query_scalar(&self.sql(
            "UPDATE jobs SET state = 'cancelled', cancel_requested = 1, finished_ms = ?, \
               lease_worker = NULL, lease_expires_ms = NULL \
             WHERE study_id = ? AND state IN ('queued', 'running') RETURNING id",
        ))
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
        let mut tx = self.begin().await?;
        let exists: Option<String> =
            sqlx::query_scalar(&self.sql("SELECT id FROM studies WHERE id = ?"))
                .bind(id)
                .fetch_optional(&mut *tx)
                .await?;
        if exists.is_none() {
            return Ok(None);
        }
        if cancelled {
            sqlx::query(&self.sql("UPDATE studies SET cancelled = 0 WHERE id = ?"))
                .bind(id)
                .execute(&mut *tx)
                .await?;
        }
        let n = sqlx::query(&self.sql(&format!(
            "UPDATE jobs SET {REQUEUED_FRESH}, cancel_requested = 0 \
             WHERE study_id = ?1 AND (state = 'failed' OR (?2 AND state = 'cancelled'))"
        )))
        .bind(id)
        .bind(cancelled)
        .execute(&mut *tx)
        .await?
        .rows_affected();
        if n > 0 {
            self.announce_work(&mut tx).await?;
        }
        tx.commit().await?;
        Ok(Some(n))
    }

    /// Deletes a study outright: its results, runs and jobs (the
    /// confirmation run's too) and the study, in one transaction. Returns
    /// false when there is no such study.
    pub async fn purge_study(&self, id: &str) -> Result<bool> {
        let mut tx = self.begin().await?;
        sqlx::query(
            &self.sql(
                "DELETE FROM results WHERE job_id IN (SELECT id FROM jobs WHERE study_id = ?)",
            ),
        )
        .bind(id)
        .execute(&mut *tx)
        .await?;
        sqlx::query(&self.sql("DELETE FROM runs WHERE study_id = ?"))
            .bind(id)
            .execute(&mut *tx)
            .await?;
        sqlx::query(&self.sql("DELETE FROM comparison_runs WHERE study_id = ?"))
            .bind(id)
            .execute(&mut *tx)
            .await?;
        sqlx::query(&self.sql("DELETE FROM jobs WHERE study_id = ?"))
            .bind(id)
            .execute(&mut *tx)
            .await?;
        let n = sqlx::query(&self.sql("DELETE FROM studies WHERE id = ?"))
            .bind(id)
            .execute(&mut *tx)
            .await?
            .rows_affected();
        tx.commit().await?;
        Ok(n > 0)
    }

    pub async fn get_study(&self, id: &str) -> Result<Option<StudyRow>> {
        let r = sqlx::query(&self.sql("SELECT * FROM studies WHERE id = ?"))
            .bind(id)
            .fetch_optional(&self.read)
            .await?;
        Ok(r.as_ref().map(study_row))
    }

    pub async fn list_studies(&self, limit: i64, offset: i64) -> Result<(Vec<StudyRow>, i64)> {
        let rows = sqlx::query(
            &self
                .sql("SELECT * FROM studies ORDER BY created_ms DESC, rowid DESC LIMIT ? OFFSET ?"),
        )
        .bind(limit)
        .bind(offset)
        .fetch_all(&self.read)
        .await?;
        let total = sqlx::query_scalar(&self.sql("SELECT COUNT(*) FROM studies"))
            .fetch_one(&self.read)
            .await?;
        Ok((rows.iter().map(study_row).collect(), total))
    }

    pub async fn study_runs(&self, study: &str) -> Result<Vec<RunView>> {
        let rows = sqlx::query(&self.sql("SELECT r.id, r.std_order, r.run_order, r.block, r.factors, r.job_id, j.state, j.progress, \
               j.attempts, j.error, res.scalars, json_extract(j.payload, '$.scenario.seed') AS seed \
             FROM runs r JOIN jobs j ON j.id = r.job_id LEFT JOIN results res ON res.job_id = r.job_id \
             WHERE r.study_id = ? ORDER BY r.std_order",))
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
}
