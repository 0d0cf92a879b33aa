//! Calibrations as service jobs (`POST /api/v1/calibrations`): the request
//! is checked whole before anything is stored; then a driver task steps the
//! `calib::session` loop, each wave's DEM runs queued as ordinary
//! `simulate` jobs on the worker pool (durable, retried, cancellable like a
//! study's), told back when the wave has ended. Every step is stored in one
//! transaction, conditional on the state it read, and any process may take
//! it (the server or a `remora worker` on another host, whichever looks
//! first once a wave has ended), so a calibration goes on without the
//! process that started it, and a restarted one resumes from the database:
//! the runs it had asked for are the same jobs.

use super::{Result, Service, ServiceError};
use crate::calib::calibrate::{
    adhesion_free, default_budget, distinct_scenarios, free_params_from, BedRequest, Calibration,
};
use crate::calib::flows::Flow;
use crate::calib::recordings::Recording;
use crate::calib::session::{Session, SessionRun};
use crate::calib::SetupError;
use crate::dem::scenarios::SimResult;
use crate::error::FieldError;
use crate::jobs::SimulatePayload;
use crate::status::Status;
use crate::store::{self, CalibrationRow};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::collections::HashMap;
use std::sync::Arc;
use std::time::Duration;

/// What a wave needs before its runs can be told.
enum Wave {
    /// Jobs to queue (under their keys, with their labels).
    Queue(Vec<(String, String, store::NewJob)>),
    /// Everything it waited for has ended: each shared bed's job id, or why
    /// it has none.
    Ended(HashMap<String, std::result::Result<String, String>>),
}

/// Which loop a calibration runs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CalibrationFlow {
    /// The free parameters the request names.
    #[default]
    General,
    /// The JKR energies paste–paste and paste–substrate, ¼–4× Table 1.
    Adhesion,
    /// The particle radius from bulk-density recordings.
    Radius,
    /// The drip-test verdict per substrate.
    Contacts,
}

impl CalibrationFlow {
    fn as_str(self) -> &'static str {
        match self {
            CalibrationFlow::General => "general",
            CalibrationFlow::Adhesion => "adhesion",
            CalibrationFlow::Radius => "radius",
            CalibrationFlow::Contacts => "contacts",
        }
    }
}

/// The body of `POST /api/v1/calibrations`: the CLI's options as JSON.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationRequest {
    #[serde(default)]
    pub flow: CalibrationFlow,
    /// Stored recordings by id, or recordings in their format, or both.
    pub recordings: Vec<Value>,
    /// `NAME=LOW:HIGH` (general, adhesion: default the flow's).
    #[serde(default)]
    pub free: Vec<String>,
    /// `NAME=lognormal:MEDIAN:CV` or `NAME=uniform`.
    #[serde(default)]
    pub priors: Vec<String>,
    #[serde(default)]
    pub budget_runs: Option<usize>,
    /// general, adhesion: shared settled beds per scenario the exploring
    /// runs branch from (default 0: every run settles its own).
    #[serde(default)]
    pub beds: Option<usize>,
    #[serde(default = "one")]
    pub seed: u64,
    /// radius: the candidate radii (mm; default the paper's).
    #[serde(default)]
    pub radii_mm: Vec<f64>,
    /// radius, contacts: runs per scenario (and radius).
    #[serde(default = "three")]
    pub replicates: usize,
    /// radius: the tolerance on |error| (%).
    #[serde(default = "five")]
    pub tolerance_pct: f64,
    /// contacts: parameters set on every run (`NAME`: value).
    #[serde(default)]
    pub set: std::collections::BTreeMap<String, f64>,
}

/// The most DEM runs one calibration may plan, replicates per run and
/// candidate radii (a request over them is refused, not queued).
const MAX_BUDGET_RUNS: usize = 2000;
const MAX_REPLICATES: usize = 100;
const MAX_RADII: usize = 50;

fn one() -> u64 {
    1
}
fn three() -> usize {
    3
}
fn five() -> f64 {
    5.0
}

fn invalid(path: impl Into<String>, reason: impl Into<String>) -> ServiceError {
    ServiceError::Invalid(FieldError::new(path, reason))
}

/// A loop's set-up error as a field error: it names the request key.
fn loop_error(e: SetupError) -> ServiceError {
    invalid(e.field, e.message)
}

impl Service {
    /// Reads the request's recordings: ids from the store, objects read and
    /// validated as an import would.
    pub(super) async fn request_recordings(&self, items: &[Value]) -> Result<Vec<Recording>> {
        if items.is_empty() {
            return Err(invalid(
                "recordings",
                "give at least one recording (an id of a stored recording, or a recording)",
            ));
        }
        let mut out = Vec::with_capacity(items.len());
        for (i, v) in items.iter().enumerate() {
            let path = format!("recordings[{i}]");
            let rec = match v {
                Value::String(id) => {
                    let row = self.store.get_recording(id).await?.ok_or_else(|| {
                        invalid(
                            &path,
                            format!("no stored recording `{id}` (POST /api/v1/recordings first)"),
                        )
                    })?;
                    let body: Value = serde_json::from_str(&row.body)
                        .map_err(|e| ServiceError::Internal(format!("stored recording: {e}")))?;
                    Recording::from_value(&body)
                        .map_err(|e| ServiceError::Internal(format!("stored recording: {e}")))?
                }
                Value::Object(_) => {
                    Recording::from_value(v).map_err(|e| ServiceError::Invalid(e.under(&path)))?
                }
                _ => {
                    return Err(invalid(
                        path,
                        "a recording's id (a string) or a recording (an object)",
                    ))
                }
            };
            if out.iter().any(|r: &Recording| r.id == rec.id) {
                return Err(invalid(
                    path,
                    format!("recording `{}` is given twice", rec.id),
                ));
            }
            out.push(rec);
        }
        Ok(out)
    }

    /// Checks a calibration request whole, stores it and starts its driver.
    /// Returns its id.
    pub async fn create_calibration(self: &Arc<Self>, req: CalibrationRequest) -> Result<String> {
        // Bounds that keep a request from planning more than a queue holds.
        if let Some(b) = req.budget_runs.filter(|b| *b > MAX_BUDGET_RUNS) {
            return Err(invalid(
                "budget_runs",
                format!("{b} runs: at most {MAX_BUDGET_RUNS} in one calibration"),
            ));
        }
        if req.replicates > MAX_REPLICATES {
            return Err(invalid(
                "replicates",
                format!("{}: at most {MAX_REPLICATES}", req.replicates),
            ));
        }
        if req.radii_mm.len() > MAX_RADII {
            return Err(invalid(
                "radii_mm",
                format!("{} radii: at most {MAX_RADII}", req.radii_mm.len()),
            ));
        }
        let recs = self.request_recordings(&req.recordings).await?;
        let flow = req.flow;
        let inapplicable: &[(&str, bool)] = match flow {
            CalibrationFlow::General | CalibrationFlow::Adhesion => &[
                ("radii_mm", !req.radii_mm.is_empty()),
                ("set", !req.set.is_empty()),
            ],
            CalibrationFlow::Radius => &[
                ("free", !req.free.is_empty()),
                ("priors", !req.priors.is_empty()),
                ("budget_runs", req.budget_runs.is_some()),
                ("beds", req.beds.is_some()),
                ("set", !req.set.is_empty()),
            ],
            CalibrationFlow::Contacts => &[
                ("free", !req.free.is_empty()),
                ("priors", !req.priors.is_empty()),
                ("budget_runs", req.budget_runs.is_some()),
                ("beds", req.beds.is_some()),
                ("radii_mm", !req.radii_mm.is_empty()),
            ],
        };
        if let Some((k, _)) = inapplicable.iter().find(|(_, given)| *given) {
            return Err(invalid(
                *k,
                format!("does not apply to the {} flow", flow.as_str()),
            ));
        }
        let mut session = match flow {
            CalibrationFlow::General | CalibrationFlow::Adhesion => {
                let names = if req.free.is_empty() && flow == CalibrationFlow::Adhesion {
                    adhesion_free(&recs)
                } else {
                    req.free.clone()
                };
                if names.is_empty() {
                    return Err(invalid(
                        "free",
                        "name the free parameters (NAME=LOW:HIGH), or a flow: adhesion, radius, contacts",
                    ));
                }
                free_params_from(&names, &[]).map_err(|e| invalid("free", e))?;
                let free =
                    free_params_from(&names, &req.priors).map_err(|e| invalid("priors", e))?;
                let scenarios = distinct_scenarios(&recs);
                let budget = req
                    .budget_runs
                    .unwrap_or_else(|| default_budget(free.len(), scenarios));
                let mut c =
                    Calibration::new(free, recs.clone(), budget, req.seed).map_err(loop_error)?;
                if let Some(n) = req.beds {
                    c.set_beds(n).map_err(loop_error)?;
                }
                Session::Calibrate(Box::new(c))
            }
            CalibrationFlow::Radius => Session::Flow(Box::new(
                Flow::radius(
                    &recs,
                    &req.radii_mm,
                    req.replicates,
                    req.seed,
                    req.tolerance_pct / 100.0,
                )
                .map_err(loop_error)?,
            )),
            CalibrationFlow::Contacts => Session::Flow(Box::new(
                Flow::contacts(
                    &recs,
                    req.replicates,
                    req.seed,
                    req.set.iter().map(|(k, v)| (k.clone(), *v)).collect(),
                )
                .map_err(loop_error)?,
            )),
        };
        // The first wave's runs within the job limits, before anything is stored.
        for r in session.ask() {
            self.check_limits("recordings", &r.spec)
                .map_err(|e| match e {
                    ServiceError::Invalid(f) => invalid(
                        "recordings",
                        format!(
                            "{}: the run {} would be refused: {}",
                            f.path, r.label, f.reason
                        ),
                    ),
                    e => e,
                })?;
        }
        let now = store::now_ms();
        let id = uuid::Uuid::new_v4().to_string();
        let row = CalibrationRow {
            id: id.clone(),
            flow: flow.as_str().into(),
            request: serde_json::to_string(&req)
                .map_err(|e| ServiceError::Internal(e.to_string()))?,
            recordings: Value::Array(recs.iter().map(Recording::to_value).collect()).to_string(),
            state: serde_json::to_string(&session)
                .map_err(|e| ServiceError::Internal(e.to_string()))?,
            status: "running".into(),
            report: None,
            error: None,
            dem_runs: 0,
            planned_runs: session.planned_runs() as i64,
            created_ms: now,
            updated_ms: now,
        };
        self.store.insert_calibration(&row).await?;
        self.spawn_calibration(id.clone());
        Ok(id)
    }

    /// Steps every calibration still running, now and then every 250 ms
    /// for as long as this process runs (the server's and every `remora
    /// worker`'s): a calibration goes on wherever its wave's last run ended
    /// (or from the next process to look), and after a restart. A step that
    /// finds a linked run still queued or running costs one query. Returns
    /// how many were running. Started once per process.
    pub async fn resume_calibrations(self: &Arc<Self>) -> Result<usize> {
        self.calibration_ticker();
        let ids = self.store.running_calibrations().await?;
        for id in &ids {
            self.spawn_calibration(id.clone());
        }
        Ok(ids.len())
    }

    /// Starts this process's look at running calibrations every 250 ms,
    /// once.
    fn calibration_ticker(self: &Arc<Self>) {
        if self
            .calibration_ticker
            .swap(true, std::sync::atomic::Ordering::SeqCst)
        {
            return;
        }
        let weak = Arc::downgrade(self);
        tokio::spawn(async move {
            let mut tick = tokio::time::interval(Duration::from_millis(250));
            loop {
                tick.tick().await;
                let Some(svc) = weak.upgrade() else { return };
                match svc.store.running_calibrations().await {
                    Ok(ids) => ids.into_iter().for_each(|id| svc.spawn_calibration(id)),
                    Err(e) => tracing::warn!("calibrations: {e}"),
                }
            }
        });
    }

    /// Steps calibration `id` in a task of its own, unless this process is
    /// stepping it already; an error fails the calibration.
    fn spawn_calibration(self: &Arc<Self>, id: String) {
        self.calibration_ticker();
        {
            let mut busy = self
                .calibrations_stepping
                .lock()
                .unwrap_or_else(|e| e.into_inner());
            if !busy.insert(id.clone()) {
                return;
            }
        }
        let svc = Arc::clone(self);
        tokio::spawn(async move {
            let r = svc.step_calibration(&id).await;
            svc.calibrations_stepping
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .remove(&id);
            if let Err(e) = r {
                tracing::warn!(calibration = id, "calibration stopped: {e}");
                let _ = svc.store.save_calibration_error(&id, &e.to_string()).await;
                svc.queue.changed(None);
            }
        });
    }

    async fn load_session(&self, row: &CalibrationRow) -> Result<Session> {
        let recs: Vec<Value> = serde_json::from_str(&row.recordings)
            .map_err(|e| ServiceError::Internal(format!("stored recordings: {e}")))?;
        let recs = recs
            .iter()
            .map(Recording::from_value)
            .collect::<std::result::Result<Vec<_>, _>>()
            .map_err(|e| ServiceError::Internal(format!("stored recording: {e}")))?;
        let s: Session = serde_json::from_str(&row.state)
            .map_err(|e| ServiceError::Internal(format!("stored calibration state: {e}")))?;
        Ok(s.resume(recs))
    }

    /// Steps a calibration as far as it can go now, in any process: ask;
    /// queue what is not queued yet (the shared beds first, with the state
    /// that asked them); once the wave has ended, tell it and ask the next;
    /// at the end store the report. Returns when it waits for runs (the
    /// next look goes on) or has ended. Every write is conditional on the
    /// state this step read, so when two processes step one calibration at
    /// once, one of them writes and the other stops.
    async fn step_calibration(&self, id: &str) -> Result<()> {
        loop {
            if !self.store.calibration_runs_ended(id).await? {
                return Ok(()); // a wave's runs (or its beds) still to end
            }
            let row = self
                .store
                .get_calibration(id)
                .await?
                .ok_or_else(|| ServiceError::NotFound(format!("calibration {id}")))?;
            if row.status != "running" {
                return Ok(());
            }
            let mut session = self.load_session(&row).await?;
            let asks = session.ask();
            let state = serde_json::to_string(&session)
                .map_err(|e| ServiceError::Internal(e.to_string()))?;
            if asks.is_empty() {
                let report = session.report().map_err(ServiceError::Internal)?;
                self.store
                    .save_calibration(
                        id,
                        &row.state,
                        &state,
                        "succeeded",
                        session.dem_runs() as i64,
                        Some(&report.to_string()),
                        None,
                    )
                    .await?;
                self.queue.changed(None);
                return Ok(());
            }
            let linked = self.store.calibration_runs(id).await?;
            // The shared settled beds the runs branch from, settled first.
            let beds = match self.settle_beds(&asks, &linked)? {
                Wave::Ended(beds) => beds,
                Wave::Queue(new) => return self.link_runs(id, &row.state, &state, &new).await,
            };
            let mut new = Vec::new();
            let mut unsettled = Vec::new();
            for a in &asks {
                if linked.iter().any(|l| l.key == a.key) {
                    continue;
                }
                let from_bed = match &a.bed {
                    None => None,
                    Some(b) => match beds.get(&b.key) {
                        Some(Ok(job)) => Some(job.clone()),
                        Some(Err(e)) => {
                            unsettled.push((a.key.clone(), e.clone()));
                            continue;
                        }
                        None => return Err(ServiceError::Internal(format!("bed {} lost", b.key))),
                    },
                };
                let particles = self
                    .check_limits("scenario", &a.spec)
                    .map_err(|e| ServiceError::Internal(format!("run {} refused: {e}", a.label)))?;
                let scenario = serde_json::to_value(&a.spec)
                    .map_err(|e| ServiceError::Internal(e.to_string()))?;
                let payload = SimulatePayload {
                    scenario,
                    settle_only: false,
                    from_bed,
                };
                new.push((
                    a.key.clone(),
                    a.label.clone(),
                    self.new_job_for(&payload, None, particles),
                ));
            }
            if !new.is_empty() {
                return self.link_runs(id, &row.state, &state, &new).await;
            }
            // Every run of the wave (all but those without a bed) has ended: tell it.
            for r in linked
                .iter()
                .filter(|r| asks.iter().any(|a| a.key == r.key))
            {
                let told = match Status::stored(&r.state) {
                    Status::Succeeded => session.tell(&r.key, Ok(&self.stored_result(r).await?)),
                    s => session.tell(
                        &r.key,
                        Err(r.error.clone().unwrap_or_else(|| format!("the run {s}"))),
                    ),
                };
                told.map_err(ServiceError::Internal)?;
            }
            for (key, e) in unsettled {
                session.tell(&key, Err(e)).map_err(ServiceError::Internal)?;
            }
            let told = serde_json::to_string(&session)
                .map_err(|e| ServiceError::Internal(e.to_string()))?;
            let saved = self
                .store
                .save_calibration(
                    id,
                    &row.state,
                    &told,
                    "running",
                    session.dem_runs() as i64,
                    None,
                    None,
                )
                .await?;
            self.queue.changed(None);
            if !saved {
                return Ok(()); // another process told this wave
            }
        }
    }

    /// The shared beds the wave's runs branch from: the jobs to queue for
    /// those not linked yet (a `settle_only` job each, under the bed's key),
    /// or, once all are linked (and, as the step checked, ended), each bed's
    /// job id or why it has no bed.
    fn settle_beds(&self, asks: &[SessionRun], linked: &[store::CalibrationRun]) -> Result<Wave> {
        let mut wanted: Vec<&BedRequest> = Vec::new();
        for b in asks.iter().filter_map(|a| a.bed.as_ref()) {
            if !wanted.iter().any(|w| w.key == b.key) {
                wanted.push(b);
            }
        }
        let mut new = Vec::new();
        for b in &wanted {
            if linked.iter().any(|l| l.key == b.key) {
                continue;
            }
            let particles = self
                .check_limits("scenario", &b.spec)
                .map_err(|e| ServiceError::Internal(format!("bed {} refused: {e}", b.key)))?;
            let payload = SimulatePayload {
                scenario: serde_json::to_value(&b.spec)
                    .map_err(|e| ServiceError::Internal(e.to_string()))?,
                settle_only: true,
                from_bed: None,
            };
            new.push((
                b.key.clone(),
                format!(
                    "settled bed {} (every free parameter at its prior's median)",
                    b.key
                ),
                self.new_job_for(&payload, None, particles),
            ));
        }
        if !new.is_empty() {
            return Ok(Wave::Queue(new));
        }
        Ok(Wave::Ended(
            linked
                .iter()
                .filter(|r| wanted.iter().any(|b| b.key == r.key))
                .map(|r| {
                    let v = match Status::stored(&r.state) {
                        Status::Succeeded => Ok(r.job_id.clone()),
                        s => Err(format!(
                            "its shared bed {} did not settle: {}",
                            r.key,
                            r.error.clone().unwrap_or_else(|| format!("the settle {s}"))
                        )),
                    };
                    (r.key.clone(), v)
                })
                .collect(),
        ))
    }

    /// Links new runs (with their jobs) to the calibration in one
    /// transaction with the state that asked them, if no other process
    /// stepped it since `expect` was read; a full queue is tried again at
    /// the next look, not failed.
    async fn link_runs(
        &self,
        id: &str,
        expect: &str,
        state: &str,
        new: &[(String, String, store::NewJob)],
    ) -> Result<()> {
        let linked = self
            .store
            .add_calibration_runs(id, expect, state, new, self.queue.cfg.max_queued)
            .await?;
        if linked == store::Linked::Done {
            self.queue.notify.notify_waiters();
        }
        self.queue.changed(None);
        Ok(())
    }

    /// The stored result of a run that succeeded.
    async fn stored_result(&self, run: &store::CalibrationRun) -> Result<SimResult> {
        let text =
            self.store.job_result(&run.job_id).await?.ok_or_else(|| {
                ServiceError::Internal(format!("job {} has no result", run.job_id))
            })?;
        serde_json::from_str(&text)
            .map_err(|e| ServiceError::Internal(format!("stored result: {e}")))
    }

    /// The files of a finished calibration's report, as `remora calibrate
    /// --report DIR` writes them: `report.md` and its SVG plots, by name.
    pub async fn calibration_report_files(&self, id: &str) -> Result<Vec<(String, String)>> {
        use crate::calib::flows::FlowKind;
        use crate::report::calibration as view;
        let row = self
            .store
            .get_calibration(id)
            .await?
            .ok_or_else(|| ServiceError::NotFound(format!("calibration {id}")))?;
        if row.status != "succeeded" {
            return Err(ServiceError::Conflict(format!(
                "calibration {id} is {}: its report is drawn once it has succeeded",
                row.status
            )));
        }
        let session = self.load_session(&row).await?;
        let wall_s = (row.updated_ms - row.created_ms).max(0) as f64 / 1e3;
        let files = match &session {
            Session::Calibrate(c) => {
                let report = c.report().map_err(ServiceError::Internal)?;
                // the confirmation's runs, one per scenario, from their jobs
                let mut confirm = Vec::new();
                if let Some(p) = c.confirm_point() {
                    let runs = self.store.calibration_runs(id).await?;
                    for g in 0..c.groups.len() {
                        let key = format!("{p}.{g}");
                        if let Some(r) = runs
                            .iter()
                            .find(|r| r.key == key && Status::stored(&r.state) == Status::Succeeded)
                        {
                            confirm.push((g, self.stored_result(r).await?));
                        }
                    }
                }
                view::render(
                    &report,
                    &c.comparisons(&confirm),
                    &c.recorded_channels(),
                    wall_s,
                )
            }
            Session::Flow(f) => match f.kind {
                FlowKind::Radius => {
                    view::render_radius(&f.radius_report().map_err(ServiceError::Internal)?, wall_s)
                }
                FlowKind::Contacts => view::render_contacts(
                    &f.contacts_report().map_err(ServiceError::Internal)?,
                    wall_s,
                ),
            },
        };
        Ok(files)
    }

    /// A calibration's status, progress, runs and (when it has ended) report.
    pub async fn get_calibration(&self, id: &str) -> Result<Value> {
        let row = self
            .store
            .get_calibration(id)
            .await?
            .ok_or_else(|| ServiceError::NotFound(format!("calibration {id}")))?;
        let runs = self.store.calibration_runs(id).await?;
        Ok(calibration_json(&row, Some(&runs)))
    }

    pub async fn list_calibrations(&self, limit: i64, offset: i64) -> Result<(Vec<Value>, i64)> {
        let (rows, total) = self.store.list_calibrations(limit, offset).await?;
        Ok((
            rows.iter().map(|r| calibration_json(r, None)).collect(),
            total,
        ))
    }
}

fn calibration_json(row: &CalibrationRow, runs: Option<&[store::CalibrationRun]>) -> Value {
    let request: Value = serde_json::from_str(&row.request).unwrap_or(Value::Null);
    let report: Value = row
        .report
        .as_deref()
        .and_then(|r| serde_json::from_str(r).ok())
        .unwrap_or(Value::Null);
    let mut v = json!({
        "id": row.id,
        "flow": row.flow,
        "status": row.status,
        "progress": {
            "dem_runs": row.dem_runs,
            "planned_runs": row.planned_runs,
            "fraction": if row.planned_runs > 0 {
                (row.dem_runs as f64 / row.planned_runs as f64).min(1.0)
            } else { 0.0 },
        },
        "request": request,
        "report": report,
        "error": row.error,
        "created_ms": row.created_ms,
        "updated_ms": row.updated_ms,
    });
    if let Some(runs) = runs {
        v["runs"] = runs
            .iter()
            .map(|r| {
                json!({"key": r.key, "label": r.label, "job_id": r.job_id,
                       "status": r.state, "progress": r.progress, "error": r.error})
            })
            .collect();
    }
    v
}
