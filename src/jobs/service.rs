//! The service layer: what the API and `remora study run` call. Creating a
//! study validates it (`study::StudySpec::plan`), stores it with one job per
//! design point, and wakes the workers; reading one assembles its status; when
//! every design point has succeeded it fits the responses, finds the optimum
//! and queues one confirmation run there.

use super::{JobKind, Queue, QueueConfig, SimulatePayload};
use crate::dem::scenarios::ScenarioSpec;
use crate::status::Status;
use crate::store::{self, JobRow, NewJob, NewRun, Store, StudyRow};
use crate::study::{self, FieldError, SolutionView, StudySpec};
use serde::Serialize;
use serde_json::Value;
use std::collections::{BTreeMap, HashMap};
use std::sync::{Arc, Weak};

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
}

/// Most studies whose optimum is kept.
const OPTIMA_KEPT: usize = 1024;

/// A hash of a study's results: the version its optimum was computed for.
fn results_version(results: &BTreeMap<usize, BTreeMap<String, f64>>) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    for (k, m) in results {
        k.hash(&mut h);
        for (name, v) in m {
            name.hash(&mut h);
            v.to_bits().hash(&mut h);
        }
    }
    h.finish()
}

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
        NewJob {
            id: uuid::Uuid::new_v4().to_string(),
            kind: JobKind::Simulate.as_str().into(),
            payload: serde_json::to_string(&SimulatePayload { scenario }).unwrap_or_default(),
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

    /// Start-up recovery: queues the confirmation run of every study whose
    /// last design point ended while no process could queue it (a crash
    /// between the last result and the confirmation). Returns how many.
    pub async fn recover(&self) -> Result<usize> {
        let (rows, _) = self.store.list_studies(i64::MAX, 0).await?;
        let mut n = 0;
        for r in rows
            .iter()
            .filter(|r| r.confirmation_job_id.is_none() && !r.cancelled)
        {
            self.maybe_confirm(&r.id).await?;
            if self.study_row(&r.id).await?.confirmation_job_id.is_some() {
                n += 1;
            }
        }
        Ok(n)
    }

    /// The study, its design and the results by standard order; refuses (409)
    /// unless every design point succeeded.
    async fn finished(
        &self,
        id: &str,
    ) -> Result<(
        StudyRow,
        StudySpec,
        crate::doe::Design,
        BTreeMap<usize, BTreeMap<String, f64>>,
    )> {
        let row = self.study_row(id).await?;
        let runs = self.store.study_runs(id).await?;
        let states: Vec<Status> = runs.iter().map(|r| r.state).collect();
        let status = study_status(row.cancelled, &states);
        if status != Status::Succeeded {
            let done = states.iter().filter(|&&s| s == Status::Succeeded).count();
            return Err(ServiceError::Conflict(format!(
                "study {id} is {status} ({done} of {} runs succeeded); the analysis needs every run",
                runs.len()
            )));
        }
        let spec: StudySpec = parse_json(&row.spec)?;
        let design: crate::doe::Design = parse_json(&row.design)?;
        let mut results = BTreeMap::new();
        for r in &runs {
            let s: BTreeMap<String, f64> = parse_json(r.scalars.as_deref().unwrap_or("{}"))?;
            results.insert(r.std_order as usize, s);
        }
        Ok((row, spec, design, results))
    }

    /// ANOVA and statistics of one response (the study's model unless `model`).
    /// A constant response, or one the study's own model cannot be fitted to,
    /// is an outcome ([`study::ResponseAnalysis`]); a `model` or `reduce` the
    /// caller asked for that the runs cannot support is an invalid `model`.
    ///
    /// `partial`: analyse the runs that succeeded so far, whatever the study's
    /// state (the runs left out are listed by [`Service::partial_design`]).
    pub async fn analyze(
        &self,
        id: &str,
        response: Option<&str>,
        model: Option<crate::doe::ModelSpec>,
        reduce: Option<f64>,
        partial: bool,
    ) -> Result<study::ResponseAnalysis> {
        let (spec, design, results) = if partial {
            let (spec, design, results, _) = self.partial_design(id).await?;
            (spec, design, results)
        } else {
            let (_, spec, design, results) = self.finished(id).await?;
            (spec, design, results)
        };
        let response = match response {
            Some(r) => {
                if !spec.responses.iter().any(|x| x == r) {
                    return Err(FieldError::new(
                        "response",
                        format!(
                            "`{r}` is not a response of the study ({})",
                            spec.responses.join(", ")
                        ),
                    )
                    .into());
                }
                r.to_string()
            }
            None => spec.responses[0].clone(),
        };
        let asked = model.is_some() || reduce.is_some();
        let opts = study::analysis_options(model.unwrap_or(spec.design.model.clone()), reduce);
        let an = tokio::task::spawn_blocking(move || {
            study::analyze_response(&design, &results, &response, &opts)
        })
        .await
        .map_err(|e| ServiceError::Internal(e.to_string()))?;
        match an {
            study::ResponseAnalysis::NotEstimable { reason, .. } if asked => {
                Err(FieldError::new("model", reason).into())
            }
            an => Ok(an),
        }
    }

    /// The study's text report, as `remora study run` prints it: each
    /// response's ANOVA and fit (or why there is none), the optimum and its
    /// confirmation run (`crate::report`). The study must have finished.
    pub async fn report(&self, id: &str) -> Result<String> {
        use crate::report::study::{render_confirmation, render_optimum, render_response};
        let spec = self.study_spec(id).await?;
        let mut s = String::new();
        for r in &spec.responses {
            s += &render_response(&self.analyze(id, Some(r), None, None, false).await?);
        }
        if spec.goals.is_empty() {
            s += "== Optimum ==\nthe study has no goals: nothing to optimise\n";
            return Ok(s);
        }
        let o = self.optimum(id).await?;
        s += &render_optimum(&o);
        if o["confirmation"].is_object() {
            s += &render_confirmation(&o["confirmation"]);
        }
        Ok(s)
    }

    /// [`Service::analyze`] as JSON (`remora fit --json`'s shape, or the
    /// constant / not-estimable outcome).
    pub async fn analysis(
        &self,
        id: &str,
        response: Option<&str>,
        model: Option<crate::doe::ModelSpec>,
        reduce: Option<f64>,
        partial: bool,
    ) -> Result<String> {
        let an = self.analyze(id, response, model, reduce, partial).await?;
        let mut v = an.to_json();
        if partial {
            let (_, design, _, left_out) = self.partial_design(id).await?;
            v["partial"] = Value::Bool(true);
            v["runs_used"] = design.runs.len().into();
            v["runs_left_out"] = serde_json::to_value(left_out).unwrap_or_default();
        }
        Ok(v.to_string())
    }

    /// The study's design cut to the runs that succeeded so far, their
    /// results, and the standard orders of the runs left out.
    pub async fn partial_design(
        &self,
        id: &str,
    ) -> Result<(
        StudySpec,
        crate::doe::Design,
        BTreeMap<usize, BTreeMap<String, f64>>,
        Vec<usize>,
    )> {
        let row = self.study_row(id).await?;
        let runs = self.store.study_runs(id).await?;
        let spec: StudySpec = parse_json(&row.spec)?;
        let mut design: crate::doe::Design = parse_json(&row.design)?;
        let mut results = BTreeMap::new();
        for r in runs.iter().filter(|r| r.state == Status::Succeeded) {
            let s: BTreeMap<String, f64> = parse_json(r.scalars.as_deref().unwrap_or("{}"))?;
            results.insert(r.std_order as usize, s);
        }
        let left_out: Vec<usize> = design
            .runs
            .iter()
            .map(|r| r.std_order)
            .filter(|o| !results.contains_key(o))
            .collect();
        design.runs.retain(|r| results.contains_key(&r.std_order));
        if design.runs.is_empty() {
            return Err(ServiceError::Conflict(format!(
                "study {id} has no succeeded run yet: nothing to analyse"
            )));
        }
        Ok((spec, design, results, left_out))
    }

    /// Ranked solutions over the goals that can take part, the goals left out
    /// (`skipped_goals`, `warnings`), `reason` when there is no solution, and the
    /// confirmation run (queued on first need). Answers for every study that
    /// succeeded, whatever its responses did.
    pub async fn optimum(&self, id: &str) -> Result<Value> {
        let (row, spec, design, results) = self.finished(id).await?;
        let version = results_version(&results);
        let cached = self
            .optima
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get(id)
            .filter(|(v, _)| *v == version)
            .map(|(_, o)| o.clone());
        let out = match cached {
            Some(o) => o,
            None => {
                let spec2 = spec.clone();
                let o = Arc::new(
                    tokio::task::spawn_blocking(move || study::optimum(&spec2, &design, &results))
                        .await
                        .map_err(|e| ServiceError::Internal(e.to_string()))?,
                );
                let mut m = self.optima.lock().unwrap_or_else(|e| e.into_inner());
                if m.len() >= OPTIMA_KEPT {
                    m.clear();
                }
                m.insert(id.to_string(), (version, o.clone()));
                o
            }
        };
        let names: Vec<String> = spec.doe_factors().into_iter().map(|f| f.name).collect();
        let (goals, solutions): (Value, Vec<SolutionView>) = match &out.optimization {
            Some(opt) => (
                serde_json::to_value(&opt.goals).unwrap_or_default(),
                opt.solutions
                    .iter()
                    .map(|s| SolutionView::from_solution(&names, s))
                    .collect(),
            ),
            None => (Value::Array(vec![]), vec![]),
        };
        let mut confirmation = serde_json::json!({"status": "not_queued"});
        let job_id = match row.confirmation_job_id {
            Some(j) => Some(j),
            None if out.optimization.is_some() => {
                self.maybe_confirm(id).await?;
                self.study_row(id).await?.confirmation_job_id
            }
            None => None,
        };
        if let Some(jid) = job_id {
            confirmation = self.confirmation(id, &jid, &names, &out.fits).await?;
        }
        Ok(serde_json::json!({
            "factors": names,
            "goals": goals,
            "solutions": solutions,
            "skipped_goals": out.skipped,
            "indistinct_levels": out.indistinct_levels,
            "warnings": out.warnings,
            "reason": out.reason,
            "confirmation": confirmation,
        }))
    }

    /// The confirmation run's state; once it succeeded, its observed scalars
    /// checked against the prediction intervals of the fits.
    async fn confirmation(
        &self,
        id: &str,
        jid: &str,
        names: &[String],
        fits: &[crate::doe::FitResult],
    ) -> Result<Value> {
        let job = self.get_job(jid).await?;
        let row = self.study_row(id).await?;
        let point: Vec<f64> = parse_json(row.confirmation_point.as_deref().unwrap_or("[]"))?;
        let mut c = serde_json::json!({
            "job_id": jid,
            "status": job.state,
            "factors": names.iter().cloned().zip(point.iter().copied()).collect::<BTreeMap<_, _>>(),
        });
        if job.state == Status::Failed {
            c["error"] = serde_json::to_value(&job.error).unwrap_or_default();
        }
        if job.state == Status::Succeeded {
            let scalars: BTreeMap<String, f64> = match self.store.job_result(jid).await? {
                Some(r) => parse_json::<Value>(&r)?
                    .get("scalars")
                    .cloned()
                    .and_then(|v| serde_json::from_value(v).ok())
                    .unwrap_or_default(),
                None => BTreeMap::new(),
            };
            let mut checks = Vec::new();
            for fit in fits {
                if let Some(&y) = scalars.get(&fit.response) {
                    let coded = fit.to_coded(&point);
                    let v = crate::doe::optimize::confirm(fit, &coded, &[y], 0.95)
                        .map_err(|e| ServiceError::Internal(e.to_string()))?;
                    checks.push(v);
                }
            }
            c["observed"] = serde_json::to_value(&scalars).unwrap_or_default();
            c["inside_prediction_interval"] = Value::Bool(checks.iter().all(|v| v.inside));
            c["checks"] = serde_json::to_value(&checks).unwrap_or_default();
        }
        Ok(c)
    }

    /// When every design point has succeeded and the study has goals, queues one
    /// confirmation run at the best solution (once).
    pub async fn maybe_confirm(&self, id: &str) -> Result<()> {
        let row = self.study_row(id).await?;
        if row.confirmation_job_id.is_some() || row.cancelled {
            return Ok(());
        }
        let (_, spec, design, results) = match self.finished(id).await {
            Ok(v) => v,
            Err(ServiceError::Conflict(_)) => return Ok(()),
            Err(e) => return Err(e),
        };
        if spec.goals.is_empty() {
            return Ok(());
        }
        let spec2 = spec.clone();
        let best = tokio::task::spawn_blocking(move || {
            study::optimum(&spec2, &design, &results)
                .optimization
                .and_then(|o| o.solutions.first().map(|s| s.actual.clone()))
        })
        .await
        .map_err(|e| ServiceError::Internal(e.to_string()))?;
        let Some(point) = best else { return Ok(()) };
        let (scenario, parsed) = study::scenario_at(&spec, &point)?;
        let particles = self.check_limits("scenario", &parsed)?;
        let job = self.new_job(scenario, Some(id), particles);
        let point_json = serde_json::to_string(&point).unwrap_or_default();
        if self
            .store
            .set_confirmation(id, &job, &point_json, self.queue.cfg.max_queued)
            .await?
        {
            self.queue.notify.notify_waiters();
            self.queue.changed(Some(id));
        }
        Ok(())
    }

    /// The runs as CSV: `Std,Run,Block`, the factors, the responses (the input
    /// `remora fit` reads).
    pub async fn runs_csv(&self, id: &str) -> Result<String> {
        let row = self.study_row(id).await?;
        let spec: StudySpec = parse_json(&row.spec)?;
        let runs = self.store.study_runs(id).await?;
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut head: Vec<String> = vec!["Std".into(), "Run".into(), "Block".into()];
        head.extend(spec.factors.iter().map(|f| f.name.trim().to_string()));
        head.extend(spec.responses.iter().cloned());
        let csv_err = |e: csv::Error| ServiceError::Internal(e.to_string());
        w.write_record(&head).map_err(csv_err)?;
        for r in &runs {
            let factors: BTreeMap<String, f64> = parse_json(&r.factors)?;
            let scalars: BTreeMap<String, f64> = parse_json(r.scalars.as_deref().unwrap_or("{}"))?;
            let mut rec = vec![
                r.std_order.to_string(),
                r.run_order.to_string(),
                r.block.to_string(),
            ];
            for f in &spec.factors {
                rec.push(
                    factors
                        .get(f.name.trim())
                        .map(|v| crate::doe::fmt_level(*v))
                        .unwrap_or_default(),
                );
            }
            for resp in &spec.responses {
                rec.push(scalars.get(resp).map(|v| v.to_string()).unwrap_or_default());
            }
            w.write_record(&rec).map_err(csv_err)?;
        }
        let bytes = w
            .into_inner()
            .map_err(|e| ServiceError::Internal(e.to_string()))?;
        String::from_utf8(bytes).map_err(|e| ServiceError::Internal(e.to_string()))
    }
}
