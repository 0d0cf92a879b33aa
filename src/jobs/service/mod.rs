//! The service layer: what the API and `remora study run` call. Creating a
//! study validates it (`study::StudySpec::plan`), stores it with one job per
//! design point, and wakes the workers; reading one assembles its status; when
//! every design point has succeeded it fits the responses, finds the optimum
//! and queues one confirmation run there.

use super::{JobKind, Queue, QueueConfig, SimulatePayload};
use crate::dem::scenarios::ScenarioSpec;
use crate::store::{self, NewJob, NewRun, Store, StudyRow};
use crate::study::{self, FieldError, StudySpec};
use serde_json::Value;
use std::collections::HashMap;
use std::sync::{Arc, Weak};

mod analysis;
mod calibrations;
mod comparison;
mod diagnoses;
mod recordings;
mod studies;

pub use calibrations::{CalibrationFlow, CalibrationRequest};
pub use diagnoses::DiagnosisRequest;
pub use studies::{study_status, RunOut, StudyOut};

#[derive(Debug, thiserror::Error)]
pub enum ServiceError {
    #[error("{0} not found")]
    NotFound(String),
    #[error(transparent)]
    Invalid(#[from] FieldError),
    /// The request is fine but the resource is not in a state for it.
    #[error("{0}")]
    Conflict(String),
    /// Backpressure: the queue is full.
    #[error("{0}")]
    Busy(String),
    #[error("database: {0}")]
    Db(#[from] sqlx::Error),
    #[error("{0}")]
    Internal(String),
}

pub type Result<T> = std::result::Result<T, ServiceError>;

pub struct Service {
    pub store: Store,
    pub queue: Arc<Queue>,
    /// The optimum of each study for the results it was computed from (the
    /// fits and the search are the costly part of `/optimum`).
    optima: std::sync::Mutex<HashMap<String, (u64, Arc<study::OptimumOutcome>)>>,
    /// Whether this process looks at running calibrations (started once).
    calibration_ticker: std::sync::atomic::AtomicBool,
    /// The calibrations this process is stepping now.
    calibrations_stepping: std::sync::Mutex<std::collections::HashSet<String>>,
}

fn parse_json<T: serde::de::DeserializeOwned>(s: &str) -> Result<T> {
    serde_json::from_str(s).map_err(|e| ServiceError::Internal(format!("stored JSON: {e}")))
}

impl Service {
    pub fn new(store: Store, cfg: QueueConfig) -> Arc<Service> {
        let queue = Queue::new(store.clone(), cfg);
        let svc = Arc::new(Service {
            store,
            queue,
            optima: Default::default(),
            calibration_ticker: Default::default(),
            calibrations_stepping: Default::default(),
        });
        let weak: Weak<Service> = Arc::downgrade(&svc);
        *svc.queue.on_done.lock().unwrap_or_else(|e| e.into_inner()) =
            Some(Arc::new(move |study: String| {
                if let Some(s) = weak.upgrade() {
                    tokio::spawn(async move {
                        if let Err(e) = s.maybe_confirm(&study).await {
                            tracing::warn!(study, "confirmation run: {e}");
                        }
                    });
                }
            }));
        svc
    }

    /// The per-job limits on a scenario (an error names the field under
    /// `prefix`); the particle count to store with its job.
    fn check_limits(&self, prefix: &str, spec: &ScenarioSpec) -> Result<Option<i64>> {
        let work = self
            .queue
            .cfg
            .limits
            .check(spec)
            .map_err(|e| study::scenario_field_error(prefix, &e))?;
        Ok(Some(work.particles as i64))
    }

    fn new_job(&self, scenario: Value, study_id: Option<&str>, particles: Option<i64>) -> NewJob {
        let payload = SimulatePayload {
            scenario,
            settle_only: false,
            from_bed: None,
        };
        self.new_job_for(&payload, study_id, particles)
    }

    fn new_job_for(
        &self,
        payload: &SimulatePayload,
        study_id: Option<&str>,
        particles: Option<i64>,
    ) -> NewJob {
        NewJob {
            id: uuid::Uuid::new_v4().to_string(),
            kind: JobKind::Simulate.as_str().into(),
            payload: serde_json::to_string(payload).unwrap_or_default(),
            study_id: study_id.map(str::to_string),
            max_attempts: self.queue.cfg.max_attempts,
            particles,
        }
    }

    fn busy(&self, adding: usize) -> ServiceError {
        ServiceError::Busy(format!(
            "the queue holds its limit of {} queued jobs; {adding} more do not fit (retry later)",
            self.queue.cfg.max_queued
        ))
    }

    /// Validates and stores a study, one job per design point. Returns its id.
    pub async fn create_study(&self, spec: StudySpec) -> Result<String> {
        let plan = spec.plan_within(&self.queue.cfg.limits)?;
        let id = uuid::Uuid::new_v4().to_string();
        let mut runs = Vec::with_capacity(plan.points.len());
        for p in plan.points {
            // the plan parsed and checked every point against the limits
            let particles = p.particles.map(|n| n as i64);
            runs.push(NewRun {
                id: uuid::Uuid::new_v4().to_string(),
                std_order: p.std_order as i64,
                run_order: p.run_order as i64,
                block: p.block as i64,
                factors: serde_json::to_string(&p.factors).unwrap_or_default(),
                job: self.new_job(p.scenario, Some(&id), particles),
            });
        }
        let row = StudyRow {
            id: id.clone(),
            name: spec.name.clone(),
            spec: serde_json::to_string(&spec)
                .map_err(|e| ServiceError::Internal(e.to_string()))?,
            design: serde_json::to_string(&plan.design)
                .map_err(|e| ServiceError::Internal(e.to_string()))?,
            cancelled: false,
            confirmation_job_id: None,
            confirmation_point: None,
            created_ms: store::now_ms(),
        };
        if !self
            .store
            .insert_study(&row, &runs, self.queue.cfg.max_queued)
            .await?
        {
            return Err(self.busy(runs.len()));
        }
        self.queue.notify.notify_waiters();
        self.queue.changed(Some(&id));
        Ok(id)
    }

    /// Validates and queues one scenario. Returns the job id.
    pub async fn create_simulation(&self, scenario: Value) -> Result<String> {
        let spec = study::scenario_from_value(&scenario)
            .map_err(|e| study::scenario_field_error("scenario", &e))?;
        let particles = self.check_limits("scenario", &spec)?;
        let canonical =
            serde_json::to_value(&spec).map_err(|e| ServiceError::Internal(e.to_string()))?;
        let job = self.new_job(canonical, None, particles);
        self.queue_one(job).await
    }

    /// Stores one job of its own (no study) in the queue and wakes the
    /// workers; 429 when the queue is full. Returns its id.
    async fn queue_one(&self, job: NewJob) -> Result<String> {
        if !self
            .store
            .insert_job(&job, self.queue.cfg.max_queued)
            .await?
        {
            return Err(self.busy(1));
        }
        self.queue.notify.notify_waiters();
        self.queue.changed(None);
        Ok(job.id)
    }

    async fn study_row(&self, id: &str) -> Result<StudyRow> {
        self.store
            .get_study(id)
            .await?
            .ok_or_else(|| ServiceError::NotFound(format!("study {id}")))
    }
}
