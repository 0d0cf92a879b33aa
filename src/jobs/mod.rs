//! The durable job queue and the service layer over the store.
//!
//! Jobs live in the database (`store`); `N` async workers claim them atomically
//! under a lease, renew it with a heartbeat that also records progress, and run
//! the CPU-bound work on a blocking thread (each DEM run builds its own rayon
//! pool of `threads`), so the async runtime never blocks. A reaper re-queues
//! jobs whose lease expired (a crashed or killed process), up to `max_attempts`.
//! Cancellation flips the running job's `AtomicBool`, which the engine polls.
//!
//! Job kinds are an enum (`simulate` today; `calibrate` and others later): the
//! `kind` column selects how the payload is executed.

pub mod service;

use crate::dem::frame::Frame;
use crate::dem::scenarios::limits::JobLimits;
use crate::dem::scenarios::ScenarioSpec;
use crate::dem::world::RunControl;
use crate::store::Store;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::sync::{broadcast, Notify};

pub use service::{Service, ServiceError};

/// What a job does; stored in the `kind` column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JobKind {
    /// Run one DEM scenario; payload `{"scenario": ScenarioSpec}`.
    Simulate,
    /// Diagnose recordings (`POST /api/v1/diagnoses`): the base model's DEM
    /// runs, then the discrepancy engine; payload [`DiagnosePayload`].
    Diagnose,
}

impl JobKind {
    pub fn as_str(self) -> &'static str {
        match self {
            JobKind::Simulate => "simulate",
            JobKind::Diagnose => "diagnose",
        }
    }
    pub fn parse(s: &str) -> Option<JobKind> {
        match s {
            "simulate" => Some(JobKind::Simulate),
            "diagnose" => Some(JobKind::Diagnose),
            _ => None,
        }
    }
}

/// Payload of a `simulate` job.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SimulatePayload {
    pub scenario: serde_json::Value,
    /// Place and settle the paste only, and leave the settled bed (in
    /// `settled_beds`) for jobs that branch from it.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub settle_only: bool,
    /// The `settle_only` job whose bed this run continues.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from_bed: Option<String>,
}

/// Payload of a `diagnose` job: the request with its recordings read in
/// (stored ones by value), so the job needs nothing else.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DiagnosePayload {
    pub recordings: Vec<serde_json::Value>,
    /// Scenario keys put on every recording's scenario (the base model).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<serde_json::Value>,
    pub budget_runs: usize,
    pub bootstrap: usize,
    pub alpha: f64,
    pub seed: u64,
    /// One slow noise shared by the recordings unless a likelihood ratio
    /// rejects it (`Options::share_noise`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub share_noise: bool,
    /// The `simulate` jobs that run the diagnosis's DEM runs, in the order
    /// of its run plan (`calib::diagnose::inputs::plan`), on any worker; the
    /// diagnosis job waits for them (`job_deps`). Empty: it runs them itself,
    /// one after the other.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub run_jobs: Vec<String>,
    /// Their results (`SimResult` JSON), put in by the worker from the
    /// store just before it runs the diagnosis; never stored.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub run_results: Vec<serde_json::Value>,
}

/// Steps between progress reports (and cancel polls): often enough to stop
/// within a second on big systems.
fn poll_every(particles_hint: Option<i64>) -> u64 {
    (200_000 / particles_hint.unwrap_or(2).max(1) as u64).clamp(1, 2000)
}

/// Runs a diagnosis: its DEM runs one after the other (each on `threads`),
/// then the discrepancy engine. Progress: the runs' share, the last share
/// the engine's.
fn execute_diagnosis(
    p: DiagnosePayload,
    threads: usize,
    cancel: &AtomicBool,
    progress: &AtomicU64,
    particles_hint: Option<i64>,
) -> Result<JobOutput, JobFailure> {
    use crate::calib::diagnose::inputs::{assemble, canonical, plan, saved_model};
    use crate::calib::diagnose::{diagnose_with, Control, DiagnoseError, Options};
    let bad = |m: String| JobFailure::Error {
        message: m,
        retry: false,
    };
    let t0 = Instant::now();
    let recs = p
        .recordings
        .iter()
        .map(crate::calib::recordings::Recording::from_value)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| bad(format!("recordings: {e}")))?;
    let model = p.model.map(|m| ("model".to_string(), m));
    let plan = plan(&recs, model.as_ref(), p.budget_runs).map_err(|e| bad(e.message))?;
    let n = plan.runs.len();
    let mut results: HashMap<String, crate::dem::scenarios::SimResult> = HashMap::new();
    let (mut steps, mut particle_steps, mut particles) = (0u64, 0.0f64, 0u64);
    if !p.run_results.is_empty() {
        // run elsewhere, as jobs of their own
        if p.run_results.len() != n {
            return Err(bad(format!(
                "{} run results for a plan of {n} runs",
                p.run_results.len()
            )));
        }
        for ((spec, label), v) in plan.runs.iter().zip(&p.run_results) {
            let r: crate::dem::scenarios::SimResult = serde_json::from_value(v.clone())
                .map_err(|e| bad(format!("{label}: its stored result: {e}")))?;
            steps += r.performance.steps;
            particle_steps += r.performance.steps as f64 * r.performance.particles as f64;
            particles = particles.max(r.performance.particles as u64);
            results.insert(canonical(spec), r);
        }
        progress.store((n as f64 / (n as f64 + 1.0)).to_bits(), Ordering::Relaxed);
    }
    for (k, (spec, label)) in plan.runs.iter().enumerate() {
        if !p.run_results.is_empty() {
            break;
        }
        let mut report = |t: f64, planned: f64| {
            let f = (k as f64 + (t / planned.max(1e-300)).clamp(0.0, 1.0)) / (n as f64 + 1.0);
            progress.store(f.to_bits(), Ordering::Relaxed);
        };
        let mut control = RunControl {
            cancel: Some(cancel),
            progress: Some(&mut report),
            progress_every: poll_every(particles_hint),
            ..Default::default()
        };
        let r = spec
            .run(threads, &mut control)
            .map_err(|e| bad(format!("{label}: {e}")))?;
        if r.manifest.outcome == "cancelled" {
            return Err(JobFailure::Cancelled);
        }
        steps += r.performance.steps;
        particle_steps += r.performance.steps as f64 * r.performance.particles as f64;
        particles = particles.max(r.performance.particles as u64);
        results.insert(canonical(spec), r);
    }
    if cancel.load(Ordering::Relaxed) {
        return Err(JobFailure::Cancelled);
    }
    let (inputs, theta) =
        assemble(&recs, &plan, |s| results.get(&canonical(s))).map_err(|e| bad(e.message))?;
    let opts = Options {
        bootstrap: p.bootstrap,
        alpha: p.alpha,
        seed: p.seed,
        theta,
        share_noise: p.share_noise,
        ..Options::default()
    };
    // the engine's share of the progress follows its bootstrap draws, and a
    // cancel stops it between two draws
    let report = |done: usize, total: usize| {
        let f = (n as f64 + done as f64 / total.max(1) as f64) / (n as f64 + 1.0);
        // draws end on several threads: never move the bar back (the bits
        // of non-negative floats order as the floats)
        progress.fetch_max(f.min(1.0).to_bits(), Ordering::Relaxed);
    };
    let ctl = Control {
        cancel: Some(cancel),
        progress: Some(&report),
    };
    let mut d = diagnose_with(&inputs, &opts, &ctl).map_err(|e| match e {
        DiagnoseError::Cancelled => JobFailure::Cancelled,
        DiagnoseError::Invalid(m) => bad(m),
    })?;
    // the found loss's DEM counterpart, fitted by DEM runs here (one after
    // the other, each on `threads`) while the budget lasts
    let dt = crate::calib::diagnose::refit::base_step(&plan, |s| results.get(&canonical(s)));
    let mut run = |todo: &[(crate::dem::scenarios::ScenarioSpec, String)]| {
        let mut out = Vec::new();
        for (spec, label) in todo {
            let mut control = RunControl {
                cancel: Some(cancel),
                progress_every: poll_every(particles_hint),
                ..Default::default()
            };
            let r = spec
                .run(threads, &mut control)
                .map_err(|e| format!("{label}: {e}"))?;
            if r.manifest.outcome == "cancelled" {
                return Err("cancelled".to_string());
            }
            steps += r.performance.steps;
            particle_steps += r.performance.steps as f64 * r.performance.particles as f64;
            out.push(r);
        }
        Ok(out)
    };
    let left = p.budget_runs.saturating_sub(n);
    d.dem_refit =
        crate::calib::diagnose::refit::refit_with(&recs, &plan, &inputs, &d, dt, left, &mut run)
            .map_err(|e| {
                if cancel.load(Ordering::Relaxed) {
                    JobFailure::Cancelled
                } else {
                    bad(e)
                }
            })?;
    d.dem_runs = n + d.dem_refit.as_ref().map_or(0, |r| r.dem_runs);
    // recordings of different models leave no one model to save
    d.augmented_model = saved_model(&recs, &plan, model.as_ref(), &d).ok();
    d.wall_s = t0.elapsed().as_secs_f64();
    progress.store(1.0f64.to_bits(), Ordering::Relaxed);
    let scalars = serde_json::json!({
        "p_value": d.mismatch.p_value,
        "dem_runs": d.dem_runs,
        "rmse_before_g": d.fit_before.rmse,
        "rmse_after_g": d.fit_after.rmse,
    });
    Ok(JobOutput {
        scalars: scalars.to_string(),
        result: serde_json::to_string(&d).map_err(|e| bad(e.to_string()))?,
        particles,
        steps,
        particle_steps_per_s: particle_steps / d.wall_s.max(1e-9),
        wall_s: d.wall_s,
        bed: None,
    })
}

/// Queue and worker settings.
#[derive(Debug, Clone)]
pub struct QueueConfig {
    /// Jobs run at once.
    pub workers: usize,
    /// Rayon threads per job.
    pub threads: usize,
    /// Lease length; a job whose holder stops renewing is re-queued after it.
    pub lease: Duration,
    /// Most queued jobs; over it a POST answers 429.
    pub max_queued: i64,
    /// Per-job limits (particles, planned particle-steps, plausible inputs);
    /// over them a POST answers 422 naming the field.
    pub limits: JobLimits,
    /// Attempts per job (first run plus retries); an interruption (the
    /// process running it stopped) is not an attempt.
    pub max_attempts: i64,
    /// Interruptions after which a job fails (one that keeps taking its
    /// process down with it).
    pub max_interruptions: i64,
    /// Wall-time limit of one attempt; past it the job is stopped and fails
    /// with that reason (`None`: no limit).
    pub job_timeout: Option<Duration>,
}

impl Default for QueueConfig {
    fn default() -> Self {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        QueueConfig {
            workers: 1,
            threads: cores,
            lease: Duration::from_secs(10),
            max_queued: 10_000,
            limits: JobLimits::default(),
            max_attempts: 3,
            max_interruptions: 20,
            job_timeout: Some(Duration::from_secs(6 * 3600)),
        }
    }
}

/// Counters the workers keep (read by `/metrics`).
#[derive(Debug, Default)]
pub struct WorkerMetrics {
    pub particle_steps: AtomicU64,
    /// DEM wall time, microseconds.
    pub dem_micros: AtomicU64,
    /// Particle-steps/s of the last finished run (f64 bits).
    pub last_particle_steps_per_s: AtomicU64,
    pub completed: AtomicU64,
    pub failed_attempts: AtomicU64,
    pub requeued: AtomicU64,
    pub busy_workers: AtomicU64,
}

/// What a finished job leaves.
pub struct JobOutput {
    pub scalars: String,
    pub result: String,
    pub particles: u64,
    pub steps: u64,
    pub particle_steps_per_s: f64,
    pub wall_s: f64,
    /// The settled bed a `settle_only` job leaves.
    pub bed: Option<Vec<u8>>,
}

/// Why a job did not finish.
pub enum JobFailure {
    Cancelled,
    Error { message: String, retry: bool },
}

/// Runs a job's payload on the current (blocking) thread; `bed` is the
/// stored bed its `from_bed` names.
pub fn execute(
    kind: &str,
    payload: &str,
    threads: usize,
    cancel: &AtomicBool,
    progress: &AtomicU64,
    particles_hint: Option<i64>,
    bed: Option<&[u8]>,
) -> Result<JobOutput, JobFailure> {
    let bad = |m: String| JobFailure::Error {
        message: m,
        retry: false,
    };
    match JobKind::parse(kind) {
        Some(JobKind::Simulate) => {
            let p: SimulatePayload =
                serde_json::from_str(payload).map_err(|e| bad(format!("payload: {e}")))?;
            let spec =
                ScenarioSpec::from_json(&p.scenario.to_string()).map_err(|e| bad(e.to_string()))?;
            let mut report = |t: f64, planned: f64| {
                let f = (t / planned.max(1e-300)).clamp(0.0, 1.0);
                progress.store(f.to_bits(), Ordering::Relaxed);
            };
            let every = poll_every(particles_hint);
            if p.settle_only {
                let t0 = std::time::Instant::now();
                let settled = spec
                    .settle(threads, cancel, Some(&mut report), every)
                    .map_err(|e| bad(e.to_string()))?
                    .ok_or(JobFailure::Cancelled)?;
                let bytes = settled.to_bytes().map_err(|e| bad(e.to_string()))?;
                let result = serde_json::json!({
                    "kind": spec.kind(),
                    "settled_bed": {
                        "particles": settled.state.particles.len(),
                        "time_s": settled.state.time,
                        "bytes": bytes.len(),
                    },
                });
                return Ok(JobOutput {
                    scalars: "{}".into(),
                    result: result.to_string(),
                    particles: settled.state.particles.len() as u64,
                    steps: 0,
                    particle_steps_per_s: 0.0,
                    wall_s: t0.elapsed().as_secs_f64(),
                    bed: Some(bytes),
                });
            }
            let from = match (&p.from_bed, bed) {
                (None, _) => None,
                (Some(_), Some(b)) => Some(
                    crate::dem::checkpoint::Checkpoint::from_bytes(b)
                        .map_err(|e| bad(format!("the settled bed: {e}")))?,
                ),
                (Some(j), None) => {
                    return Err(bad(format!("the settled bed of job {j} is not stored")))
                }
            };
            // the last state the scenario hands over is kept for viewers
            let mut last: Option<Frame> = None;
            let mut r = {
                let mut keep = |s: &crate::dem::world::Simulation| last = Some(Frame::of(s));
                let mut control = RunControl {
                    cancel: Some(cancel),
                    progress: Some(&mut report),
                    progress_every: every,
                    from_state: from.as_ref(),
                    ..RunControl::final_state_only(&mut keep)
                };
                spec.run(threads, &mut control)
                    .map_err(|e| bad(e.to_string()))?
            };
            r.final_state = last;
            if r.manifest.outcome == "cancelled" {
                return Err(JobFailure::Cancelled);
            }
            Ok(JobOutput {
                scalars: serde_json::to_string(&r.scalars).map_err(|e| bad(e.to_string()))?,
                result: serde_json::to_string(&r).map_err(|e| bad(e.to_string()))?,
                particles: r.performance.particles as u64,
                steps: r.performance.steps,
                particle_steps_per_s: r.performance.particle_steps_per_s,
                wall_s: r.performance.wall_s,
                bed: None,
            })
        }
        Some(JobKind::Diagnose) => {
            let p: DiagnosePayload =
                serde_json::from_str(payload).map_err(|e| bad(format!("payload: {e}")))?;
            execute_diagnosis(p, threads, cancel, progress, particles_hint)
        }
        None => Err(bad(format!("unknown job kind `{kind}`"))),
    }
}

/// Called with a study id after one of its jobs ended.
pub type DoneHook = Arc<dyn Fn(String) + Send + Sync>;

/// The running part of the queue: workers, reaper, cancel flags.
pub struct Queue {
    pub store: Store,
    pub cfg: QueueConfig,
    pub metrics: WorkerMetrics,
    /// Wakes idle workers when jobs are added.
    pub notify: Notify,
    /// Cancel flags of the jobs this process runs.
    running: Mutex<HashMap<String, Arc<AtomicBool>>>,
    /// This process's worker-id prefix.
    pub instance: String,
    /// Called (with the job's study) after each job ends, to finish studies.
    pub on_done: Mutex<Option<DoneHook>>,
    /// Set on shutdown: workers claim nothing more.
    stopping: AtomicBool,
    /// Told whenever a job or study this process touches changes (claimed,
    /// progressed, ended, created, cancelled, retried): the server-sent
    /// event streams wait on it instead of polling the database.
    pub changes: broadcast::Sender<Change>,
}

/// What changed: a job, and the study it belongs to (none: a simulation).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Change {
    pub study_id: Option<String>,
}

impl Queue {
    pub fn new(store: Store, cfg: QueueConfig) -> Arc<Queue> {
        Arc::new(Queue {
            store,
            cfg,
            metrics: WorkerMetrics::default(),
            notify: Notify::new(),
            running: Mutex::new(HashMap::new()),
            instance: format!(
                "{}-{}",
                std::process::id(),
                &uuid::Uuid::new_v4().simple().to_string()[..8]
            ),
            on_done: Mutex::new(None),
            stopping: AtomicBool::new(false),
            changes: broadcast::channel(1024).0,
        })
    }

    /// Tells the event streams that something of `study_id` (or of a
    /// simulation: `None`) changed. Nobody listening is fine.
    pub fn changed(&self, study_id: Option<&str>) {
        let _ = self.changes.send(Change {
            study_id: study_id.map(str::to_string),
        });
    }

    /// Flips the cancel flags of jobs this process is running.
    pub fn signal_cancel(&self, ids: &[String]) {
        let map = self.running.lock().unwrap_or_else(|e| e.into_inner());
        for id in ids {
            if let Some(f) = map.get(id) {
                f.store(true, Ordering::Relaxed);
            }
        }
    }

    /// On shutdown: stops this process's running jobs and puts them back in the queue.
    pub async fn release(&self) {
        self.stopping.store(true, Ordering::SeqCst);
        // twice: a claim that was in flight when `stopping` was set lands in between
        for round in 0..2 {
            if round == 1 {
                tokio::time::sleep(Duration::from_millis(200)).await;
            }
            match self.store.release_leases(&self.instance).await {
                Ok(n) if n > 0 => tracing::info!(n, "handed running jobs back to the queue"),
                Ok(_) => {}
                Err(e) => tracing::warn!("releasing leases: {e}"),
            }
            let ids: Vec<String> = self
                .running
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .keys()
                .cloned()
                .collect();
            self.signal_cancel(&ids);
        }
    }

    /// On PostgreSQL: listens for work queued and jobs ended by any process
    /// (`LISTEN`), waking this process's workers and telling its event
    /// streams and its studies' next steps (their confirmation run). On
    /// SQLite nothing: one process, told in memory.
    fn listen(self: &Arc<Self>) {
        use crate::store::{Backend, ENDED_CHANNEL, JOBS_CHANNEL};
        if self.store.backend() != Backend::Postgres {
            return;
        }
        let q = self.clone();
        tokio::spawn(async move {
            loop {
                let mut l = match sqlx::postgres::PgListener::connect(q.store.url()).await {
                    Ok(l) => l,
                    Err(e) => {
                        tracing::warn!("LISTEN: cannot connect: {e}");
                        tokio::time::sleep(Duration::from_secs(2)).await;
                        continue;
                    }
                };
                if let Err(e) = l.listen_all([JOBS_CHANNEL, ENDED_CHANNEL]).await {
                    tracing::warn!("LISTEN: {e}");
                    tokio::time::sleep(Duration::from_secs(2)).await;
                    continue;
                }
                // missed while not listening: look once
                q.notify.notify_waiters();
                loop {
                    match l.recv().await {
                        Ok(n) if n.channel() == JOBS_CHANNEL => q.notify.notify_waiters(),
                        Ok(n) => {
                            let study = (!n.payload().is_empty()).then(|| n.payload().to_string());
                            q.changed(study.as_deref());
                            q.ended(study);
                        }
                        Err(e) => {
                            tracing::warn!("LISTEN: {e}; reconnecting");
                            break;
                        }
                    }
                }
            }
        });
    }

    /// How long an idle worker waits for a wake-up before it looks at the
    /// queue anyway: PostgreSQL wakes it by `NOTIFY`, so that is only a
    /// fallback there.
    fn idle_wait(&self) -> Duration {
        match self.store.backend() {
            crate::store::Backend::Sqlite => Duration::from_millis(500),
            crate::store::Backend::Postgres => Duration::from_secs(5),
        }
    }

    /// Starts the workers and the reaper on the current tokio runtime.
    pub fn start(self: &Arc<Self>) {
        self.listen();
        // `workers == 0`: a queue-only server (results are posted from elsewhere)
        for i in 0..self.cfg.workers {
            let q = self.clone();
            tokio::spawn(async move { q.worker_loop(i).await });
        }
        let q = self.clone();
        tokio::spawn(async move {
            let mut tick = tokio::time::interval(Duration::from_millis(500));
            loop {
                tick.tick().await;
                match q.store.requeue_expired(q.cfg.max_interruptions).await {
                    Ok(0) => {}
                    Ok(n) => {
                        tracing::warn!(n, "re-queued jobs whose lease expired");
                        q.metrics.requeued.fetch_add(n, Ordering::Relaxed);
                        q.notify.notify_waiters();
                    }
                    Err(e) => tracing::error!("reaper: {e}"),
                }
            }
        });
    }

    /// After a job of `study` ended (here or elsewhere): what the study does
    /// next (its analysis, its confirmation run) runs through the done hook.
    pub fn ended(&self, study: Option<String>) {
        if let Some(study) = study {
            let hook = self
                .on_done
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .clone();
            if let Some(h) = hook {
                h(study);
            }
        }
    }

    async fn worker_loop(self: Arc<Self>, index: usize) {
        let worker = format!("{}-w{index}", self.instance);
        let lease_ms = self.cfg.lease.as_millis() as i64;
        loop {
            if self.stopping.load(Ordering::SeqCst) {
                return;
            }
            let notified = self.notify.notified();
            match self.store.claim(&worker, lease_ms).await {
                Ok(Some(job)) => {
                    self.metrics.busy_workers.fetch_add(1, Ordering::Relaxed);
                    self.run_claimed(&worker, job).await;
                    self.metrics.busy_workers.fetch_sub(1, Ordering::Relaxed);
                }
                Ok(None) => {
                    let _ = tokio::time::timeout(self.idle_wait(), notified).await;
                }
                Err(e) => {
                    tracing::error!(worker, "claim: {e}");
                    tokio::time::sleep(Duration::from_secs(1)).await;
                }
            }
        }
    }

    /// A diagnosis payload with the results of its `run_jobs` put in
    /// (unchanged when it has none). `Err`: a run did not succeed (named).
    async fn with_run_results(&self, payload: &str) -> Result<String, String> {
        let mut p: DiagnosePayload =
            serde_json::from_str(payload).map_err(|e| format!("payload: {e}"))?;
        if p.run_jobs.is_empty() {
            return Ok(payload.to_string());
        }
        let mut out = Vec::with_capacity(p.run_jobs.len());
        for (k, id) in p.run_jobs.iter().enumerate() {
            let row = self
                .store
                .get_job(id)
                .await
                .map_err(|e| format!("reading run {id}: {e}"))?
                .ok_or_else(|| format!("its DEM run {} (job {id}) is gone", k + 1))?;
            if row.state != crate::status::Status::Succeeded {
                return Err(format!(
                    "its DEM run {} of {} (job {id}) {}{}",
                    k + 1,
                    p.run_jobs.len(),
                    row.state.as_str(),
                    row.error.map(|e| format!(": {e}")).unwrap_or_default()
                ));
            }
            let text = self
                .store
                .job_result(id)
                .await
                .map_err(|e| format!("reading run {id}: {e}"))?
                .ok_or_else(|| format!("its DEM run {id} succeeded without a result"))?;
            out.push(serde_json::from_str(&text).map_err(|e| format!("run {id}: {e}"))?);
        }
        p.run_results = out;
        serde_json::to_string(&p).map_err(|e| e.to_string())
    }

    async fn run_claimed(self: &Arc<Self>, worker: &str, job: crate::store::Claimed) {
        use tracing::Instrument;
        let span =
            tracing::info_span!("job", id = %job.id, kind = %job.kind, attempt = job.attempts);
        self.run_job(worker, job).instrument(span).await
    }

    async fn run_job(self: &Arc<Self>, worker: &str, job: crate::store::Claimed) {
        tracing::info!("started");
        self.changed(job.study_id.as_deref());
        let cancel = Arc::new(AtomicBool::new(false));
        let progress = Arc::new(AtomicU64::new(0f64.to_bits()));
        self.running
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(job.id.clone(), cancel.clone());
        let (c, p, kind, payload, threads, hint) = (
            cancel.clone(),
            progress.clone(),
            job.kind.clone(),
            job.payload.clone(),
            self.cfg.threads,
            job.particles,
        );
        let t0 = Instant::now();
        // a run that branches from a settled bed reads it first
        let bed = match serde_json::from_str::<SimulatePayload>(&job.payload)
            .ok()
            .and_then(|p| p.from_bed)
        {
            Some(j) => match self.store.settled_bed(&j).await {
                Ok(b) => b,
                Err(e) => {
                    tracing::warn!("reading the settled bed: {e}");
                    None
                }
            },
            None => None,
        };
        // a diagnosis whose runs ran as jobs of their own reads their results
        let payload = if kind == JobKind::Diagnose.as_str() {
            match self.with_run_results(&payload).await {
                Ok(p) => p,
                Err(message) => {
                    tracing::warn!(error = %message, "failed");
                    if let Err(e) = self
                        .store
                        .fail_attempt(&job.id, worker, &message, false)
                        .await
                    {
                        tracing::error!("recording the failure: {e}");
                    }
                    self.running
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .remove(&job.id);
                    self.changed(None);
                    return;
                }
            }
        } else {
            payload
        };
        let mut handle = tokio::task::spawn_blocking(move || {
            execute(&kind, &payload, threads, &c, &p, hint, bed.as_deref())
        });
        let lease_ms = self.cfg.lease.as_millis() as i64;
        let beat = Duration::from_millis((lease_ms as u64 / 4).clamp(100, 1000));
        let mut tick = tokio::time::interval(beat);
        tick.tick().await;
        let timeout = self.cfg.job_timeout;
        let deadline = tokio::time::sleep(timeout.unwrap_or(Duration::MAX / 4));
        tokio::pin!(deadline);
        let mut timed_out = false;
        let outcome = loop {
            tokio::select! {
                r = &mut handle => break r,
                _ = &mut deadline, if timeout.is_some() && !timed_out => {
                    // the run polls this flag and stops within a second
                    timed_out = true;
                    cancel.store(true, Ordering::Relaxed);
                }
                _ = tick.tick() => {
                    let f = f64::from_bits(progress.load(Ordering::Relaxed));
                    match self.store.heartbeat(&job.id, worker, f, lease_ms).await {
                        Ok(true) => self.changed(job.study_id.as_deref()),
                        Ok(false) => cancel.store(true, Ordering::Relaxed),
                        Err(e) => tracing::warn!("heartbeat: {e}"),
                    }
                }
            }
        };
        self.running
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .remove(&job.id);
        match outcome {
            Ok(Ok(out)) => {
                let m = &self.metrics;
                m.particle_steps
                    .fetch_add(out.particles * out.steps, Ordering::Relaxed);
                m.dem_micros
                    .fetch_add((out.wall_s * 1e6) as u64, Ordering::Relaxed);
                m.last_particle_steps_per_s
                    .store(out.particle_steps_per_s.to_bits(), Ordering::Relaxed);
                match self
                    .store
                    .complete(
                        &job.id,
                        worker,
                        &out.scalars,
                        &out.result,
                        out.particle_steps_per_s,
                        out.wall_s,
                        out.bed.as_deref(),
                    )
                    .await
                {
                    Ok(true) => {
                        m.completed.fetch_add(1, Ordering::Relaxed);
                        tracing::info!(wall_s = t0.elapsed().as_secs_f64(), "succeeded");
                    }
                    Ok(false) => tracing::warn!(
                        "finished, but the job was cancelled or taken over; result dropped"
                    ),
                    Err(e) => tracing::error!("storing the result: {e}"),
                }
            }
            Ok(Err(JobFailure::Cancelled)) if timed_out => {
                self.metrics.failed_attempts.fetch_add(1, Ordering::Relaxed);
                let message = format!(
                    "timed out: the run took longer than the job time limit of {} s (--job-timeout-s)",
                    timeout.unwrap_or_default().as_secs_f64()
                );
                tracing::warn!("{message}");
                // the same spec would time out again: no retry
                if let Err(e) = self
                    .store
                    .fail_attempt(&job.id, worker, &message, false)
                    .await
                {
                    tracing::error!("recording the failure: {e}");
                }
            }
            Ok(Err(JobFailure::Cancelled)) => tracing::info!("cancelled"),
            Ok(Err(JobFailure::Error { message, retry })) => {
                self.metrics.failed_attempts.fetch_add(1, Ordering::Relaxed);
                tracing::warn!(error = %message, "failed");
                if let Err(e) = self
                    .store
                    .fail_attempt(&job.id, worker, &message, retry)
                    .await
                {
                    tracing::error!("recording the failure: {e}");
                }
            }
            Err(join) => {
                self.metrics.failed_attempts.fetch_add(1, Ordering::Relaxed);
                let message = format!("the job panicked: {join}");
                tracing::error!("{message}");
                let _ = self
                    .store
                    .fail_attempt(&job.id, worker, &message, true)
                    .await;
            }
        }
        self.changed(job.study_id.as_deref());
        if let Err(e) = self.store.announce_ended(job.study_id.as_deref()).await {
            tracing::warn!("announcing the job's end: {e}");
        }
        if let Ok(Some(row)) = self.store.get_job(&job.id).await {
            self.ended(row.study_id);
        }
        if self.cfg.workers > 1 {
            self.notify.notify_one();
        }
    }
}
