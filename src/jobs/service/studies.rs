//! Reading and controlling studies and jobs: a study's status and view, the
//! listings, cancel, purge, retry and recovery after a restart.

use super::{parse_json, Result, Service, ServiceError};
use crate::status::Status;
use crate::store::{self, JobRow, StudyRow};
use crate::study::StudySpec;
use serde::Serialize;
use serde_json::Value;
use std::collections::BTreeMap;

/// A design point as the API shows it.
#[derive(Debug, Clone, Serialize)]
pub struct RunOut {
    pub id: String,
    pub std_order: i64,
    pub run_order: i64,
    pub block: i64,
    pub factors: BTreeMap<String, f64>,
    pub status: Status,
    pub progress: f64,
    pub attempts: i64,
    pub error: Option<String>,
    pub job_id: String,
    /// The placement seed the run's scenario ran with (each run draws its
    /// own unless the study sets `design.replicate_seeds: false`).
    pub seed: Option<u64>,
    /// The scalars of the result (null until it succeeded).
    pub results: Option<BTreeMap<String, f64>>,
}

/// A study with its status.
#[derive(Debug, Clone, Serialize)]
pub struct StudyOut {
    pub id: String,
    pub name: String,
    pub status: Status,
    pub progress: f64,
    pub created_ms: i64,
    pub counts: BTreeMap<String, usize>,
    pub responses: Vec<String>,
    pub confirmation_job_id: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub runs: Option<Vec<RunOut>>,
}

/// Status of a study from its runs' states.
pub fn study_status(cancelled: bool, states: &[Status]) -> Status {
    let n = |s: Status| states.iter().filter(|&&x| x == s).count();
    let (q, r, ok, f, c) = (
        n(Status::Queued),
        n(Status::Running),
        n(Status::Succeeded),
        n(Status::Failed),
        n(Status::Cancelled),
    );
    // a study whose every run succeeded stays succeeded: cancelling it after
    // the fact must not lock its results away
    if states.is_empty() || ok == states.len() {
        Status::Succeeded
    } else if cancelled || (c > 0 && q + r == 0 && f == 0) {
        Status::Cancelled
    } else if q + r == 0 && f > 0 {
        Status::Failed
    } else if r == 0 && ok + f + c == 0 {
        Status::Queued
    } else {
        Status::Running
    }
}

impl Service {
    fn view(&self, row: &StudyRow, runs: &[store::RunView], with_runs: bool) -> Result<StudyOut> {
        let spec: StudySpec = parse_json(&row.spec)?;
        let states: Vec<Status> = runs.iter().map(|r| r.state).collect();
        let mut counts = BTreeMap::new();
        for s in Status::ALL {
            counts.insert(s.to_string(), states.iter().filter(|&&x| x == s).count());
        }
        let progress = if runs.is_empty() {
            1.0
        } else {
            runs.iter()
                .map(|r| {
                    if r.state == Status::Succeeded {
                        1.0
                    } else {
                        r.progress
                    }
                })
                .sum::<f64>()
                / runs.len() as f64
        };
        let runs_out = if with_runs {
            let mut v = Vec::with_capacity(runs.len());
            for r in runs {
                v.push(RunOut {
                    id: r.id.clone(),
                    std_order: r.std_order,
                    run_order: r.run_order,
                    block: r.block,
                    factors: parse_json(&r.factors)?,
                    status: r.state,
                    progress: if r.state == Status::Succeeded {
                        1.0
                    } else {
                        r.progress
                    },
                    attempts: r.attempts,
                    error: r.error.clone(),
                    job_id: r.job_id.clone(),
                    seed: r.seed.and_then(|v| u64::try_from(v).ok()),
                    results: match &r.scalars {
                        Some(s) => Some(parse_json(s)?),
                        None => None,
                    },
                });
            }
            Some(v)
        } else {
            None
        };
        Ok(StudyOut {
            id: row.id.clone(),
            name: row.name.clone(),
            status: study_status(row.cancelled, &states),
            progress,
            created_ms: row.created_ms,
            counts,
            responses: spec.responses,
            confirmation_job_id: row.confirmation_job_id.clone(),
            runs: runs_out,
        })
    }

    /// The study as it was posted (defaults filled in).
    pub async fn study_spec(&self, id: &str) -> Result<StudySpec> {
        parse_json(&self.study_row(id).await?.spec)
    }

    pub async fn get_study(&self, id: &str) -> Result<StudyOut> {
        let row = self.study_row(id).await?;
        let runs = self.store.study_runs(id).await?;
        self.view(&row, &runs, true)
    }

    pub async fn list_studies(&self, limit: i64, offset: i64) -> Result<(Vec<StudyOut>, i64)> {
        let (rows, total) = self.store.list_studies(limit, offset).await?;
        let mut out = Vec::with_capacity(rows.len());
        for r in rows {
            let runs = self.store.study_runs(&r.id).await?;
            out.push(self.view(&r, &runs, false)?);
        }
        Ok((out, total))
    }

    /// Studies, newest first, filtered by status and by a case-insensitive
    /// part of the name; returns the page and the number that matched.
    pub async fn find_studies(
        &self,
        limit: i64,
        offset: i64,
        status: Option<Status>,
        name: Option<&str>,
    ) -> Result<(Vec<StudyOut>, i64)> {
        if status.is_none() && name.is_none() {
            return self.list_studies(limit, offset).await;
        }
        // the status comes from the runs' states: filter after assembling
        let (rows, _) = self.store.list_studies(i64::MAX, 0).await?;
        let needle = name.map(str::to_lowercase);
        let mut all = Vec::new();
        for r in rows {
            if needle
                .as_deref()
                .is_some_and(|n| !r.name.to_lowercase().contains(n))
            {
                continue;
            }
            let runs = self.store.study_runs(&r.id).await?;
            let v = self.view(&r, &runs, false)?;
            if status.is_none_or(|s| v.status == s) {
                all.push(v);
            }
        }
        let total = all.len() as i64;
        let page = all
            .into_iter()
            .skip(offset.max(0) as usize)
            .take(limit.max(0) as usize)
            .collect();
        Ok((page, total))
    }

    pub async fn get_job(&self, id: &str) -> Result<JobRow> {
        self.store
            .get_job(id)
            .await?
            .ok_or_else(|| ServiceError::NotFound(format!("job {id}")))
    }

    /// The scenario spec a `simulate` job runs (what `remora simulate` and
    /// `remora export lammps` take as SPEC.json).
    pub async fn job_spec(&self, id: &str) -> Result<Value> {
        let job = self.get_job(id).await?;
        Self::simulate_only(&job)?;
        let payload: crate::jobs::SimulatePayload = serde_json::from_str(&job.payload)
            .map_err(|e| ServiceError::Internal(format!("job {id}'s payload: {e}")))?;
        Ok(payload.scenario)
    }

    /// 409 for a job that runs no scenario of its own (a diagnosis).
    fn simulate_only(job: &JobRow) -> Result<()> {
        if job.kind == crate::jobs::JobKind::Simulate.as_str() {
            Ok(())
        } else {
            Err(ServiceError::Conflict(format!(
                "job {} is a `{}` job: it runs no one scenario (GET /api/v1/diagnoses/{})",
                job.id, job.kind, job.id
            )))
        }
    }

    pub async fn job_result(&self, id: &str) -> Result<Value> {
        let job = self.get_job(id).await?;
        match self.store.job_result(id).await? {
            Some(r) => parse_json(&r),
            None => Err(ServiceError::Conflict(format!(
                "job {id} has no result (status {})",
                job.state
            ))),
        }
    }

    pub async fn cancel_job(&self, id: &str) -> Result<JobRow> {
        if self.store.cancel_job(id).await?.is_none() {
            return Err(ServiceError::NotFound(format!("job {id}")));
        }
        self.queue.signal_cancel(&[id.to_string()]);
        let job = self.get_job(id).await?;
        self.queue.changed(job.study_id.as_deref());
        Ok(job)
    }

    /// Marks the study cancelled and stops its unfinished jobs.
    async fn stop_study(&self, id: &str) -> Result<()> {
        let ids = self
            .store
            .cancel_study(id)
            .await?
            .ok_or_else(|| ServiceError::NotFound(format!("study {id}")))?;
        self.queue.signal_cancel(&ids);
        self.queue.changed(Some(id));
        Ok(())
    }

    pub async fn cancel_study(&self, id: &str) -> Result<StudyOut> {
        self.stop_study(id).await?;
        let row = self.study_row(id).await?;
        let runs = self.store.study_runs(id).await?;
        self.view(&row, &runs, false)
    }

    /// Deletes a study and everything it ran; its running jobs stop first.
    pub async fn purge_study(&self, id: &str) -> Result<()> {
        self.stop_study(id).await?;
        self.store.purge_study(id).await?;
        self.optima
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .remove(id);
        Ok(())
    }

    /// Re-queues a failed job with fresh attempts (409 unless it failed).
    pub async fn retry_job(&self, id: &str) -> Result<JobRow> {
        // a failed job that waits for others (a diagnosis): its failed
        // dependencies first, so that it waits for them again
        if self
            .store
            .get_job(id)
            .await?
            .is_some_and(|j| j.state == crate::status::Status::Failed)
        {
            for (dep, state, _, _) in self.store.dependencies(id).await? {
                if state == "failed" {
                    self.store.retry_job(&dep).await?;
                }
            }
        }
        match self.store.retry_job(id).await? {
            Some(row) => {
                self.queue.notify.notify_waiters();
                self.queue.changed(row.study_id.as_deref());
                Ok(row)
            }
            None => {
                let job = self.get_job(id).await?;
                Err(ServiceError::Conflict(format!(
                    "job {id} is {}: only a failed job can be retried",
                    job.state
                )))
            }
        }
    }

    /// Re-queues a study's failed runs and its failed confirmation run with
    /// fresh attempts (409 when none failed; cancelled runs stay cancelled).
    pub async fn retry_study(&self, id: &str) -> Result<StudyOut> {
        let n = self
            .store
            .requeue_study(id, false)
            .await?
            .ok_or_else(|| ServiceError::NotFound(format!("study {id}")))?;
        if n == 0 {
            return Err(ServiceError::Conflict(format!(
                "study {id} has no failed run to retry"
            )));
        }
        self.queue.notify.notify_waiters();
        self.queue.changed(Some(id));
        self.get_study(id).await
    }

    /// Start-up recovery: queues the confirmation run (and the comparison
    /// runs) of every study whose last design point ended while no process
    /// could queue them (a crash between the last result and the
    /// confirmation). Returns how many confirmation runs it queued.
    pub async fn recover(&self) -> Result<usize> {
        let (rows, _) = self.store.list_studies(i64::MAX, 0).await?;
        let mut n = 0;
        for r in rows.iter().filter(|r| !r.cancelled) {
            if r.confirmation_job_id.is_some() {
                self.maybe_compare(&r.id).await?;
                continue;
            }
            self.maybe_confirm(&r.id).await?;
            if self.study_row(&r.id).await?.confirmation_job_id.is_some() {
                n += 1;
            }
        }
        Ok(n)
    }
}

/// The first path (dotted) where `given` (a spec as a job holds it) is not
/// in `recorded` (a result's `manifest.spec`, defaults filled in); `kind` is
/// the tag the recorded spec leaves out. `None`: every given value is there.
fn spec_mismatch(given: &Value, recorded: &Value, path: &str) -> Option<String> {
    match (given, recorded) {
        (Value::Object(g), Value::Object(r)) => g.iter().find_map(|(k, v)| {
            if path.is_empty() && k == "kind" {
                return None;
            }
            let p = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            match r.get(k) {
                Some(rv) => spec_mismatch(v, rv, &p),
                None => Some(p),
            }
        }),
        (Value::Array(g), Value::Array(r)) if g.len() == r.len() => g
            .iter()
            .zip(r)
            .enumerate()
            .find_map(|(i, (a, b))| spec_mismatch(a, b, &format!("{path}.{i}"))),
        (Value::Number(a), Value::Number(b)) if a.as_f64() == b.as_f64() => None,
        (a, b) if a == b => None,
        _ => Some(if path.is_empty() {
            "spec".into()
        } else {
            path.into()
        }),
    }
}

impl Service {
    /// Stores a run computed elsewhere (another engine: `remora export
    /// lammps`, LAMMPS, `remora import lammps --json`) as the result of a
    /// queued `simulate` job, exactly as a worker's would be stored, and lets
    /// its study go on (its analysis, its confirmation run). The body is a
    /// result (`SimResult` JSON) of the job's own scenario: its `kind` and
    /// its `manifest.spec` must be the job's. 409 unless the job is queued
    /// (one result per job: a stored one is never replaced); 422 naming the
    /// field for a result that is not the job's.
    pub async fn submit_result(&self, id: &str, body: &[u8]) -> Result<JobRow> {
        use crate::error::FieldError;
        let job = self.get_job(id).await?;
        Self::simulate_only(&job)?;
        if job.state != Status::Queued {
            return Err(ServiceError::Conflict(match job.state {
                Status::Succeeded => format!("job {id} already has a result"),
                Status::Running => format!(
                    "job {id} is running on a worker ({}); cancel it first to compute it elsewhere",
                    job.lease_worker.as_deref().unwrap_or("?")
                ),
                s => format!("job {id} is {s}: retry it first (POST /api/v1/jobs/{id}/retry)"),
            }));
        }
        let payload: crate::jobs::SimulatePayload = serde_json::from_str(&job.payload)
            .map_err(|e| ServiceError::Internal(format!("job {id}'s payload: {e}")))?;
        if payload.settle_only {
            return Err(ServiceError::Conflict(format!(
                "job {id} settles a bed for other runs to branch from; it leaves no result to submit"
            )));
        }
        let result: crate::dem::scenarios::SimResult = serde_json::from_slice(body)
            .map_err(|e| FieldError::new("body", format!("not a run result: {e}")))?;
        let spec_kind = payload.scenario.get("kind").and_then(Value::as_str);
        if spec_kind != Some(result.kind.as_str()) {
            return Err(FieldError::new(
                "kind",
                format!(
                    "the result is of a `{}` run, the job runs `{}`",
                    result.kind,
                    spec_kind.unwrap_or("?")
                ),
            )
            .into());
        }
        if let Some(path) = spec_mismatch(&payload.scenario, &result.manifest.spec, "") {
            return Err(FieldError::new(
                format!("manifest.spec.{path}"),
                format!(
                    "the result was computed for another spec (the job's {path} is {})",
                    path.split('.')
                        .try_fold(&payload.scenario, |v, k| v.get(k))
                        .map_or("absent".into(), |v| v.to_string())
                ),
            )
            .into());
        }
        if let Some((k, _)) = result.scalars.iter().find(|(_, v)| !v.is_finite()) {
            return Err(FieldError::new(format!("scalars.{k}"), "must be a finite number").into());
        }
        let scalars = serde_json::to_string(&result.scalars)
            .map_err(|e| ServiceError::Internal(e.to_string()))?;
        let text =
            serde_json::to_string(&result).map_err(|e| ServiceError::Internal(e.to_string()))?;
        let stored = self
            .store
            .complete_external(
                id,
                &scalars,
                &text,
                result.performance.particle_steps_per_s,
                result.performance.wall_s,
            )
            .await?;
        let job = self.get_job(id).await?;
        if !stored {
            return Err(ServiceError::Conflict(format!(
                "job {id} is {} now (a worker claimed it meanwhile); nothing was stored",
                job.state
            )));
        }
        tracing::info!(job = id, kind = %result.kind, computed_by = %result.manifest.integrator, "result submitted from outside");
        self.queue.changed(job.study_id.as_deref());
        self.queue.ended(job.study_id.clone());
        Ok(job)
    }
}

#[cfg(test)]
mod submit_tests {
    use super::spec_mismatch;
    use serde_json::json;

    #[test]
    fn a_result_must_be_of_the_jobs_spec() {
        let given = json!({"kind": "drip_droop", "seed": 3, "fill": {"type": "lattice"}, "plate_mm": [30, 30]});
        let recorded = json!({"seed": 3, "fill": {"type": "lattice"}, "plate_mm": [30.0, 30.0], "hold_s": 5.0});
        assert_eq!(spec_mismatch(&given, &recorded, ""), None);
        let other = json!({"seed": 4, "fill": {"type": "lattice"}, "plate_mm": [30.0, 30.0]});
        assert_eq!(spec_mismatch(&given, &other, "").as_deref(), Some("seed"));
        let other = json!({"seed": 3, "fill": {"type": "factory"}, "plate_mm": [30.0, 30.0]});
        assert_eq!(
            spec_mismatch(&given, &other, "").as_deref(),
            Some("fill.type")
        );
        let other = json!({"seed": 3, "fill": {"type": "lattice"}, "plate_mm": [30.0, 40.0]});
        assert_eq!(
            spec_mismatch(&given, &other, "").as_deref(),
            Some("plate_mm.1")
        );
        let other = json!({"seed": 3, "plate_mm": [30.0, 30.0]});
        assert_eq!(spec_mismatch(&given, &other, "").as_deref(), Some("fill"));
    }
}
