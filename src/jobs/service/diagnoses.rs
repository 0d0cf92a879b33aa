//! Diagnoses (`POST /api/v1/diagnoses`): the discrepancy engine on stored or
//! posted recordings: each of its DEM runs a `simulate` job of its own
//! (spread over the worker pool, and over hosts on PostgreSQL), then one
//! `diagnose` job that waits for them (`job_deps`) and runs the engine on
//! their results; progress, cancel, retry and the lease as for any job.
//! Its id is the job's; its result is the `Diagnosis` JSON that `remora
//! diagnose --json` prints.

use super::{Result, Service, ServiceError};
use crate::calib::diagnose::inputs::plan;
use crate::error::FieldError;
use crate::jobs::{DiagnosePayload, JobKind};
use crate::status::Status;
use crate::store::{JobRow, NewJob};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::sync::Arc;

/// The body of `POST /api/v1/diagnoses`: the CLI's options as JSON.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DiagnosisRequest {
    /// Stored recordings by id, or recordings in their format, or both.
    pub recordings: Vec<Value>,
    /// The base model: scenario keys put on every recording's scenario.
    #[serde(default)]
    pub model: Option<Value>,
    #[serde(default = "budget")]
    pub budget_runs: usize,
    #[serde(default = "bootstrap")]
    pub bootstrap: usize,
    #[serde(default = "alpha")]
    pub alpha: f64,
    #[serde(default = "one")]
    pub seed: u64,
    /// One slow noise shared by the recordings (as of one load cell)
    /// unless a likelihood ratio rejects it (`remora diagnose --share-noise`).
    #[serde(default)]
    pub share_noise: bool,
}

fn budget() -> usize {
    150
}
fn bootstrap() -> usize {
    199
}
fn alpha() -> f64 {
    0.05
}
fn one() -> u64 {
    1
}

/// The most DEM runs and bootstrap draws one diagnosis may ask for.
const MAX_BUDGET_RUNS: usize = 2000;
const MAX_BOOTSTRAP: usize = 5000;

fn invalid(path: &str, reason: impl Into<String>) -> ServiceError {
    FieldError::new(path, reason).into()
}

impl Service {
    /// Checks a diagnosis request whole (its recordings read, its runs
    /// planned and within the job limits) and queues its job. Returns its id.
    pub async fn create_diagnosis(self: &Arc<Self>, req: DiagnosisRequest) -> Result<String> {
        if !(req.alpha > 0.0 && req.alpha < 0.5) {
            return Err(invalid(
                "alpha",
                format!("{}: must be between 0 and 0.5", req.alpha),
            ));
        }
        if !(19..=MAX_BOOTSTRAP).contains(&req.bootstrap) {
            return Err(invalid(
                "bootstrap",
                format!(
                    "{}: 19 draws or more, at most {MAX_BOOTSTRAP}",
                    req.bootstrap
                ),
            ));
        }
        if !(1..=MAX_BUDGET_RUNS).contains(&req.budget_runs) {
            return Err(invalid(
                "budget_runs",
                format!("{}: between 1 and {MAX_BUDGET_RUNS}", req.budget_runs),
            ));
        }
        if req.model.as_ref().is_some_and(|m| !m.is_object()) {
            return Err(invalid(
                "model",
                "a JSON object of scenario keys (material_set, materials, contact_model, ...)",
            ));
        }
        let recs = self.request_recordings(&req.recordings).await?;
        let model = req.model.clone().map(|m| ("model".to_string(), m));
        let planned = plan(&recs, model.as_ref(), req.budget_runs)
            .map_err(|e| invalid(e.field, e.message))?;
        // each DEM run a `simulate` job of its own, on any worker of any host
        let mut runs = Vec::with_capacity(planned.runs.len());
        for (spec, label) in &planned.runs {
            let p = self.check_limits("recordings", spec).map_err(|e| match e {
                ServiceError::Invalid(f) => invalid(
                    "recordings",
                    format!("{}: the run {label} would be refused: {}", f.path, f.reason),
                ),
                e => e,
            })?;
            let scenario =
                serde_json::to_value(spec).map_err(|e| ServiceError::Internal(e.to_string()))?;
            runs.push(self.new_job(scenario, None, p));
        }
        let payload = DiagnosePayload {
            recordings: recs.iter().map(|r| r.to_value()).collect(),
            model: req.model,
            budget_runs: req.budget_runs,
            bootstrap: req.bootstrap,
            alpha: req.alpha,
            seed: req.seed,
            share_noise: req.share_noise,
            run_jobs: runs.iter().map(|j| j.id.clone()).collect(),
            run_results: Vec::new(),
        };
        let job = NewJob {
            id: uuid::Uuid::new_v4().to_string(),
            kind: JobKind::Diagnose.as_str().into(),
            payload: serde_json::to_string(&payload)
                .map_err(|e| ServiceError::Internal(e.to_string()))?,
            study_id: None,
            max_attempts: self.queue.cfg.max_attempts,
            particles: None,
        };
        let deps: Vec<(String, String)> = runs
            .iter()
            .map(|r| (job.id.clone(), r.id.clone()))
            .collect();
        let id = job.id.clone();
        runs.push(job);
        if !self
            .store
            .insert_job_group(&runs, &deps, self.queue.cfg.max_queued)
            .await?
        {
            return Err(self.busy(runs.len()));
        }
        self.queue.notify.notify_waiters();
        self.queue.changed(None);
        Ok(id)
    }

    async fn diagnosis_job(&self, id: &str) -> Result<JobRow> {
        match self.store.get_job(id).await? {
            Some(j) if j.kind == JobKind::Diagnose.as_str() => Ok(j),
            _ => Err(ServiceError::NotFound(format!("diagnosis {id}"))),
        }
    }

    /// A diagnosis: its job's status and progress, and once it succeeded
    /// the diagnosis (`verdict`, `mismatch`, `missing_physics`, ...).
    pub async fn get_diagnosis(&self, id: &str) -> Result<Value> {
        let job = self.diagnosis_job(id).await?;
        // its DEM runs, when they run as jobs of their own
        let deps = self.store.dependencies(id).await?;
        let count = |st: &str| deps.iter().filter(|d| d.1 == st).count();
        let (done, n) = (deps.iter().map(|d| d.2).sum::<f64>(), deps.len() as f64);
        let (status, progress) = match job.state {
            // waiting for its runs: running once one of them started
            Status::Queued if !deps.is_empty() && deps.iter().any(|d| d.1 != "queued") => {
                (Status::Running, done / (n + 1.0))
            }
            Status::Queued if !deps.is_empty() => (Status::Queued, done / (n + 1.0)),
            s => (s, job.progress),
        };
        let runs = (!deps.is_empty()).then(|| {
            json!({
                "total": deps.len(),
                "queued": count("queued"),
                "running": count("running"),
                "succeeded": count("succeeded"),
                "failed": count("failed"),
                "cancelled": count("cancelled"),
                "job_ids": deps.iter().map(|d| d.0.clone()).collect::<Vec<_>>(),
            })
        });
        let diagnosis = if job.state == Status::Succeeded {
            let text = self.store.job_result(id).await?.ok_or_else(|| {
                ServiceError::Internal(format!("diagnosis {id} succeeded without a result"))
            })?;
            serde_json::from_str::<Value>(&text)
                .map_err(|e| ServiceError::Internal(format!("stored diagnosis: {e}")))?
        } else {
            Value::Null
        };
        Ok(json!({
            "id": job.id,
            "status": status,
            "progress": progress,
            "runs": runs,
            "attempts": job.attempts,
            "error": job.error,
            "created_ms": job.created_ms,
            "started_ms": job.started_ms,
            "finished_ms": job.finished_ms,
            "diagnosis": diagnosis,
        }))
    }

    /// Cancels a diagnosis (its job and its unfinished DEM runs); a
    /// finished one is left as it is.
    pub async fn cancel_diagnosis(&self, id: &str) -> Result<Value> {
        self.diagnosis_job(id).await?;
        let runs = self.store.cancel_dependencies(id).await?;
        self.queue.signal_cancel(&runs);
        self.cancel_job(id).await?;
        self.get_diagnosis(id).await
    }
}
