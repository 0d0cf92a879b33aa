//! `remora study run FILE` and `remora study resume DB [ID]`: a study offline,
//! through the service's own code path (a SQLite database, in-process workers).
//!
//! Each run's line is printed as it finishes (with a progress bar on a
//! terminal), then the analysis of every response, the optimum and the
//! confirmation run. Whatever step fails, everything computed before it has
//! been printed (and with `--json` is in the one object printed), the study
//! stays in its database for `remora study resume`, and the exit code names the
//! step (see [`code`]).

use super::serve::{db_url, runtime, QueueArgs};
use super::Exit;
use crate::jobs::service::{study_status, RunOut, StudyOut};
use crate::jobs::{Service, ServiceError};
use crate::report::study::{
    render_comparison, render_confirmation, render_optimum, render_response, short,
};
use crate::status::Status;
use crate::store::Store;
use crate::study::StudySpec;
use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, Subcommand};
use serde_json::{json, Map, Value};
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

/// Exit codes of `remora study run` and `remora study resume`.
pub mod code {
    /// Bad input or set-up: the file, the spec, the database.
    pub const INPUT: i32 = 1;
    /// A run failed (out of attempts) or the study was cancelled.
    pub const RUNS: i32 = 3;
    /// The analysis of the responses failed.
    pub const ANALYSIS: i32 = 4;
    /// The optimum failed.
    pub const OPTIMUM: i32 = 5;
    /// The confirmation run failed.
    pub const CONFIRMATION: i32 = 6;
    /// A run of the comparison (optimum against baseline) failed.
    pub const COMPARISON: i32 = 7;
    /// Interrupted (Ctrl-C, SIGTERM): the running job was handed back uncounted.
    pub const INTERRUPTED: i32 = 130;
}

const EXIT_CODES: &str = "Exit codes: 0 done (a constant response or a goal left out of the \
optimum is a warning, not a failure); 1 bad input or set-up; 3 a run failed or the study was \
cancelled; 4 the analysis failed; 5 the optimum failed; 6 the confirmation run failed; \
7 a run of the comparison with the baseline failed; 130 interrupted. On 3 to 7 and 130 the study stays in its database (a temporary one is kept \
and named) and `remora study resume DB ID` continues it without redoing finished runs.";

#[derive(Debug, Args)]
pub struct StudyArgs {
    #[command(subcommand)]
    pub command: StudyCommand,
}

#[derive(Debug, Subcommand)]
pub enum StudyCommand {
    /// Run a study offline (no server): each run as it finishes, the analysis
    /// of every response, the optimum, the confirmation run and the
    /// comparison of the optimum with the baseline over replicate seeds.
    #[command(after_help = EXIT_CODES)]
    Run(StudyRunArgs),
    /// Continue an interrupted or failed study from its database, without
    /// redoing the runs that finished.
    #[command(after_help = EXIT_CODES)]
    Resume(StudyResumeArgs),
}

#[derive(Debug, Args)]
pub struct StudyRunArgs {
    /// The study JSON (as posted to /api/v1/studies).
    pub file: PathBuf,
    /// Keep the study in this database (a file path or a sqlite:// URL; created
    /// if missing) instead of a temporary one.
    #[arg(long)]
    pub db: Option<String>,
    /// A model file (what `remora diagnose --save-model` writes, or any JSON
    /// object of scenario keys: `material_set`, `contact_model`, ...): its
    /// keys are put on the study's scenario, over the template's own.
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    #[command(flatten)]
    pub queue: QueueArgs,
    /// Print one JSON object {study, status, analysis: {response: ...}, optimum,
    /// runs_csv, db, error} at the end (run lines go to stderr).
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct StudyResumeArgs {
    /// The study's database: the one given to `study run --db`, or the
    /// temporary one a failed `study run` named.
    pub db: String,
    /// The study (default: the database's only study, or its only unfinished one).
    pub id: Option<String>,
    #[command(flatten)]
    pub queue: QueueArgs,
    /// Print one JSON object at the end, as `study run --json` does.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: StudyArgs) -> Result<()> {
    match a.command {
        StudyCommand::Run(a) => run_new(a),
        StudyCommand::Resume(a) => resume(a),
    }
}

/// The study `text` with the model's keys on its scenario (`name`: the
/// model file, named when the scenario with them does not read).
fn with_model(text: &[u8], file: &Path, name: &str, model: &Value) -> Result<Vec<u8>> {
    let mut v: Value =
        serde_json::from_slice(text).map_err(|e| anyhow!("{}: not JSON: {e}", file.display()))?;
    let Some(scenario) = v.get_mut("scenario").and_then(Value::as_object_mut) else {
        bail!(
            "{}: scenario: an object is needed to put --model on",
            file.display()
        );
    };
    let reads = |s: &Map<String, Value>| {
        crate::dem::scenarios::ScenarioSpec::from_value(Value::Object(s.clone()))
    };
    // a template's own fault is said by the study's checks, not blamed on the model
    let read_before = reads(scenario).is_ok();
    for (k, x) in model.as_object().into_iter().flatten() {
        scenario.insert(k.clone(), x.clone());
    }
    if read_before {
        reads(scenario)
            .map_err(|e| anyhow!("{name}: on the scenario of {}: {e}", file.display()))?;
    }
    Ok(serde_json::to_vec(&v)?)
}

fn run_new(a: StudyRunArgs) -> Result<()> {
    let text =
        std::fs::read(&a.file).with_context(|| format!("cannot read {}", a.file.display()))?;
    // an STL surface of the scenario named by path is read in beside the study file
    let text = match std::str::from_utf8(&text) {
        Ok(t) => super::sim::inline_files(t, &a.file)?.into_bytes(),
        Err(_) => text,
    };
    let text = match super::diagnose::read_model(a.model.as_deref())? {
        Some((name, model)) => with_model(&text, &a.file, &name, &model)?,
        None => text,
    };
    let spec: StudySpec =
        crate::study::parse_json(&text).map_err(|e| anyhow!("{}: {e}", a.file.display()))?;
    // everything that can be checked is checked before a database exists
    let qcfg = a.queue.config(study_workers(), false)?;
    spec.plan_within(&qcfg.limits)
        .map_err(|e| anyhow!("{}: {e}", a.file.display()))?;
    let tmp = match &a.db {
        Some(_) => None,
        None => Some(tempdir()?),
    };
    let db = match (&a.db, &tmp) {
        (Some(d), _) => db_url(d),
        (None, Some(t)) => format!("sqlite://{}", t.join("study.db").display()),
        (None, None) => unreachable!("a temporary folder exists without --db"),
    };
    let file = a.file.display().to_string();
    let json = a.json;
    let rt = runtime()?;
    let res = rt.block_on(async move {
        let store = Store::open(&db).await?;
        let svc = Service::new(store, qcfg);
        svc.queue.start();
        let id = svc
            .create_study(spec)
            .await
            .map_err(|e| anyhow!("{file}: {e}"))?;
        let r = report(&svc, &id, &db, json).await;
        svc.queue.release().await;
        r
    });
    // a run that ignores its cancel flag must not hold the exit
    rt.shutdown_timeout(Duration::from_secs(2));
    match (res, tmp) {
        (Ok(()), Some(t)) => {
            let _ = std::fs::remove_dir_all(t);
            Ok(())
        }
        (Err(e), Some(t)) if e.downcast_ref::<Exit>().is_none() => {
            // nothing ran: no database worth keeping
            let _ = std::fs::remove_dir_all(t);
            Err(e)
        }
        (r, _) => r,
    }
}

fn resume(a: StudyResumeArgs) -> Result<()> {
    let qcfg = a.queue.config(study_workers(), false)?;
    let db = db_url(&a.db);
    match crate::store::database_file(&db) {
        Some(f) if !f.exists() => bail!("{}: no such database", a.db),
        _ => {}
    }
    let json = a.json;
    let rt = runtime()?;
    let res = rt.block_on(async move {
        let store = Store::open(&db).await?;
        let id = pick_study(&store, a.id.as_deref(), &a.db).await?;
        let n = store
            .requeue_study(&id, true)
            .await?
            .ok_or_else(|| anyhow!("study {id}: not in {}", a.db))?;
        eprintln!(
            "resuming study {id}: {n} failed or cancelled job(s) queued again; finished runs are kept"
        );
        let svc = Service::new(store, qcfg);
        svc.queue.start();
        // the process that ran the last design point may have died before it
        // queued the confirmation run
        svc.maybe_confirm(&id)
            .await
            .map_err(|e| anyhow!("study {id}: {e}"))?;
        let r = report(&svc, &id, &db, json).await;
        svc.queue.release().await;
        r
    });
    rt.shutdown_timeout(Duration::from_secs(2));
    res
}

/// The study to resume: the one named, else the database's only study, else
/// its only unfinished one.
async fn pick_study(store: &Store, id: Option<&str>, db: &str) -> Result<String> {
    if let Some(id) = id {
        return Ok(id.to_string());
    }
    let (rows, _) = store.list_studies(100_000, 0).await?;
    let mut unfinished = Vec::new();
    for r in &rows {
        let runs = store.study_runs(&r.id).await?;
        let states: Vec<Status> = runs.iter().map(|r| r.state).collect();
        let status = study_status(r.cancelled, &states);
        let confirmed = match &r.confirmation_job_id {
            Some(j) => store
                .get_job(j)
                .await?
                .is_some_and(|j| j.state == Status::Succeeded),
            None => false,
        };
        let compared = store
            .comparison_runs(&r.id)
            .await?
            .0
            .iter()
            .all(|c| c.state == Status::Succeeded);
        if status != Status::Succeeded || !confirmed || !compared {
            unfinished.push((r.id.clone(), r.name.clone(), status));
        }
    }
    match (rows.len(), unfinished.len()) {
        (0, _) => bail!("{db}: holds no study"),
        (1, _) => Ok(rows[0].id.clone()),
        (_, 1) => Ok(unfinished[0].0.clone()),
        _ => bail!(
            "{db} holds {} studies, {} unfinished: name one ({})",
            rows.len(),
            unfinished.len(),
            unfinished
                .iter()
                .map(|(i, n, s)| format!("{i} '{n}' {s}"))
                .collect::<Vec<_>>()
                .join("; ")
        ),
    }
}

/// What `report` prints: text as it goes, or one JSON object at the end.
struct Out {
    json: bool,
    doc: Map<String, Value>,
}

impl Out {
    fn text(&self, s: &str) {
        if !self.json {
            print!("{s}");
        }
    }
    fn set(&mut self, k: &str, v: Value) {
        self.doc.insert(k.to_string(), v);
    }
    /// Ends the report: the JSON object (with `error` when a step failed).
    fn end(mut self, r: Result<(), Exit>) -> Result<()> {
        if let Err(e) = &r {
            self.set(
                "error",
                json!({"step": e.step, "code": e.code, "message": e.message}),
            );
        }
        if self.json {
            println!("{}", Value::Object(self.doc));
        }
        r.map_err(anyhow::Error::from)
    }
}

fn exit(code: i32, step: &'static str, message: String) -> Exit {
    Exit {
        code,
        step,
        message,
    }
}

/// Follows the study to its end and prints everything it gives, step by step.
async fn report(svc: &Arc<Service>, id: &str, db: &str, json: bool) -> Result<()> {
    let mut out = Out {
        json,
        doc: Map::new(),
    };
    out.set("study", json!(id));
    out.set("db", json!(db));
    let r = steps(svc, id, db, &mut out).await;
    out.end(r)
}

async fn steps(svc: &Arc<Service>, id: &str, db: &str, out: &mut Out) -> Result<(), Exit> {
    let file = crate::store::database_file(db).map_or(db.to_string(), |f| f.display().to_string());
    let hint =
        format!("the study is kept in {file}: continue it with `remora study resume {file} {id}`");
    let internal = |step: &'static str, c: i32| move |e: ServiceError| exit(c, step, e.to_string());

    // 1. the runs
    let (status, interrupted) = follow(svc, id, out.json)
        .await
        .map_err(internal("runs", code::RUNS))?;
    out.set("status", json!(status.status));
    let csv = svc
        .runs_csv(id)
        .await
        .map_err(internal("runs", code::RUNS))?;
    out.text(&format!("Runs\n{csv}"));
    out.set("runs_csv", json!(csv));
    let runs = status.runs.as_deref().unwrap_or_default();
    let done = runs
        .iter()
        .filter(|r| r.status == Status::Succeeded)
        .count();
    if interrupted {
        svc.queue.release().await;
        return Err(exit(
            code::INTERRUPTED,
            "runs",
            format!(
                "interrupted with {done} of {} runs done; {hint}",
                runs.len()
            ),
        ));
    }
    if status.status != Status::Succeeded {
        let errs: Vec<String> = runs
            .iter()
            .filter_map(|r| {
                r.error
                    .as_ref()
                    .filter(|_| r.status != Status::Succeeded)
                    .map(|e| format!("run std {}: {e}", r.std_order))
            })
            .collect();
        return Err(exit(
            code::RUNS,
            "runs",
            format!(
                "study {} with {done} of {} runs done ({}); {hint}",
                status.status,
                runs.len(),
                if errs.is_empty() {
                    "no run error recorded".to_string()
                } else {
                    errs.join("; ")
                }
            ),
        ));
    }

    // 2. the analysis of every response
    let mut analysis = Map::new();
    let mut failed = None;
    for r in &status.responses {
        match svc.analyze(id, Some(r), None, None, false).await {
            Ok(an) => {
                out.text(&render_response(&an));
                analysis.insert(r.clone(), an.to_json());
            }
            Err(e) => {
                failed.get_or_insert(format!("`{r}`: {e}"));
            }
        }
    }
    out.set("analysis", Value::Object(analysis));
    if let Some(m) = failed {
        return Err(exit(code::ANALYSIS, "analysis", format!("{m}; {hint}")));
    }

    // 3. the optimum and 4. its confirmation run
    let no_goals = svc
        .study_spec(id)
        .await
        .map_err(internal("optimum", code::OPTIMUM))?
        .goals
        .is_empty();
    if no_goals {
        out.text("== Optimum ==\nthe study has no goals: nothing to optimise\n");
        out.set("optimum", Value::Null);
        return Ok(());
    }
    let optimum = svc
        .optimum(id)
        .await
        .map_err(|e| exit(code::OPTIMUM, "optimum", format!("{e}; {hint}")))?;
    out.text(&render_optimum(&optimum));
    out.set("optimum", optimum.clone());
    let Some(jid) = optimum["confirmation"]["job_id"].as_str() else {
        return Ok(());
    };
    let interrupted = wait_job(svc, jid, out.json)
        .await
        .map_err(internal("confirmation", code::CONFIRMATION))?;
    let optimum = svc
        .optimum(id)
        .await
        .map_err(|e| exit(code::OPTIMUM, "optimum", format!("{e}; {hint}")))?;
    let c = &optimum["confirmation"];
    out.text(&render_confirmation(c));
    out.set("optimum", optimum.clone());
    if interrupted {
        svc.queue.release().await;
        return Err(exit(
            code::INTERRUPTED,
            "confirmation",
            format!("interrupted during the confirmation run; {hint}"),
        ));
    }
    if c["status"] != "succeeded" {
        return Err(exit(
            code::CONFIRMATION,
            "confirmation",
            format!(
                "the confirmation run {}: {}; {hint}",
                c["status"].as_str().unwrap_or("?"),
                c["error"].as_str().unwrap_or("no error recorded")
            ),
        ));
    }

    // 5. the optimum against the baseline over replicate seeds
    let (c, interrupted) = follow_comparison(svc, id, out.json)
        .await
        .map_err(internal("comparison", code::COMPARISON))?;
    out.text(&render_comparison(&c));
    out.set("comparison", c.clone());
    if interrupted {
        svc.queue.release().await;
        return Err(exit(
            code::INTERRUPTED,
            "comparison",
            format!("interrupted during the comparison runs; {hint}"),
        ));
    }
    match c["status"].as_str() {
        Some("succeeded" | "not_configured") => Ok(()),
        st => {
            let errs: Vec<String> = c["runs"]
                .as_array()
                .into_iter()
                .flatten()
                .filter_map(|r| {
                    r["error"].as_str().map(|e| {
                        format!(
                            "{} replicate {}: {e}",
                            r["arm"].as_str().unwrap_or("?"),
                            r["replicate"]
                        )
                    })
                })
                .collect();
            Err(exit(
                code::COMPARISON,
                "comparison",
                format!(
                    "the comparison {} ({}); {hint}",
                    st.unwrap_or("?"),
                    if errs.is_empty() {
                        c["reason"]
                            .as_str()
                            .unwrap_or("no run error recorded")
                            .to_string()
                    } else {
                        errs.join("; ")
                    }
                ),
            ))
        }
    }
}

/// Prints each comparison run's line as it finishes until all have ended or
/// the user interrupts; returns the last comparison and whether it was
/// interrupted.
async fn follow_comparison(
    svc: &Arc<Service>,
    id: &str,
    json: bool,
) -> Result<(Value, bool), ServiceError> {
    let bar = progress_bar();
    let mut printed: HashSet<String> = HashSet::new();
    let responses = svc.study_spec(id).await?.responses;
    let stop = interrupted();
    tokio::pin!(stop);
    loop {
        let c = svc.comparison(id).await?;
        let runs = c["runs"].as_array().cloned().unwrap_or_default();
        for r in &runs {
            let st = r["status"].as_str().unwrap_or("?");
            let jid = r["job_id"].as_str().unwrap_or_default().to_string();
            if matches!(st, "succeeded" | "failed") && printed.insert(jid) {
                let vals = match r["results"].as_object() {
                    Some(res) if st == "succeeded" => responses
                        .iter()
                        .map(|n| {
                            let v = res
                                .get(n)
                                .and_then(Value::as_f64)
                                .map_or("(missing)".into(), short);
                            format!("{n} = {v}")
                        })
                        .collect::<Vec<_>>()
                        .join(", "),
                    _ => format!(
                        "FAILED: {}",
                        r["error"].as_str().unwrap_or("no error recorded")
                    ),
                };
                let line = format!(
                    "comparison {:>2}/{} ({} replicate {}, seed {}) -> {vals}",
                    printed.len(),
                    runs.len(),
                    r["arm"].as_str().unwrap_or("?"),
                    r["replicate"].as_i64().map_or(0, |k| k + 1),
                    r["seed"]
                );
                bar.suspend(|| {
                    if json {
                        eprintln!("{line}");
                    } else {
                        println!("{line}");
                    }
                });
            }
        }
        let status = c["status"].as_str().unwrap_or("?");
        if !matches!(status, "queued" | "running") {
            bar.finish_and_clear();
            return Ok((c, false));
        }
        bar.set_position((c["progress"].as_f64().unwrap_or(0.0) * 1000.0) as u64);
        bar.set_message(format!(
            "comparison: {} of {} runs done",
            printed.len(),
            runs.len()
        ));
        tokio::select! {
            _ = tokio::time::sleep(Duration::from_millis(200)) => {}
            _ = &mut stop => {
                bar.finish_and_clear();
                return Ok((c, true));
            }
        }
    }
}

fn progress_bar() -> indicatif::ProgressBar {
    // drawn on stderr, and only when it is a terminal
    let b = indicatif::ProgressBar::new(1000);
    b.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} {msg} [{bar:40}] {percent}% ({elapsed} elapsed, eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    b
}

/// Resolves when the user interrupts (Ctrl-C or SIGTERM).
async fn interrupted() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {},
        _ = term => {},
    }
}

/// Prints each run's line as it finishes until the study ends or the user
/// interrupts; returns the last status and whether it was interrupted.
async fn follow(
    svc: &Arc<Service>,
    id: &str,
    json: bool,
) -> Result<(StudyOut, bool), ServiceError> {
    let bar = progress_bar();
    let mut printed: HashSet<String> = HashSet::new();
    let stop = interrupted();
    tokio::pin!(stop);
    loop {
        let s = svc.get_study(id).await?;
        let runs = s.runs.as_deref().unwrap_or_default();
        let finished = |r: &&RunOut| matches!(r.status, Status::Succeeded | Status::Failed);
        for r in runs.iter().filter(finished) {
            if printed.insert(r.id.clone()) {
                let line = run_line(r, printed.len(), runs.len(), &s.responses);
                bar.suspend(|| {
                    if json {
                        eprintln!("{line}");
                    } else {
                        println!("{line}");
                    }
                });
            }
        }
        bar.set_position((s.progress * 1000.0) as u64);
        bar.set_message(format!(
            "{} of {} runs done",
            s.counts.get("succeeded").copied().unwrap_or(0),
            runs.len()
        ));
        if s.status.is_terminal() {
            bar.finish_and_clear();
            return Ok((s, false));
        }
        tokio::select! {
            _ = tokio::time::sleep(Duration::from_millis(200)) => {}
            _ = &mut stop => {
                bar.finish_and_clear();
                return Ok((s, true));
            }
        }
    }
}

/// Waits for a job to end (with a progress bar); true when interrupted.
async fn wait_job(svc: &Arc<Service>, jid: &str, json: bool) -> Result<bool, ServiceError> {
    let bar = progress_bar();
    bar.set_message("confirmation run");
    let stop = interrupted();
    tokio::pin!(stop);
    loop {
        let j = svc.get_job(jid).await?;
        if j.state.is_terminal() {
            bar.finish_and_clear();
            return Ok(false);
        }
        bar.set_position((j.progress * 1000.0) as u64);
        tokio::select! {
            _ = tokio::time::sleep(Duration::from_millis(200)) => {}
            _ = &mut stop => {
                bar.finish_and_clear();
                if json {
                    eprintln!("interrupted");
                }
                return Ok(true);
            }
        }
    }
}

/// A number in at most six significant digits.
fn run_line(r: &RunOut, k: usize, n: usize, responses: &[String]) -> String {
    let factors = r
        .factors
        .iter()
        .map(|(name, v)| format!("{name} = {}", short(*v)))
        .collect::<Vec<_>>()
        .join(", ");
    let seed = r.seed.map_or(String::new(), |s| format!(", seed {s}"));
    let head = format!("run {k:>2}/{n} (std {}{seed}): {factors}", r.std_order);
    match (&r.results, r.status) {
        (Some(res), Status::Succeeded) => {
            let vals = responses
                .iter()
                .map(|name| {
                    let v = res.get(name).map_or("(missing)".to_string(), |v| short(*v));
                    format!("{name} = {v}")
                })
                .collect::<Vec<_>>()
                .join(", ");
            format!("{head} -> {vals}")
        }
        _ => format!(
            "{head} -> FAILED after {} attempt(s): {}",
            r.attempts,
            r.error.as_deref().unwrap_or("no error recorded")
        ),
    }
}

/// Offline, a study runs one design point per core, each on one thread: on
/// small scenarios two single-thread runs finish about 1.6x sooner than one
/// run on two threads (the quick rib_drop: 27.4 s on one thread, 22.4 s on
/// two, identical results), and a run's result then does not depend on how
/// many cores the machine has.
fn study_workers() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

fn tempdir() -> Result<PathBuf> {
    let p = std::env::temp_dir().join(format!("remora-study-{}", uuid::Uuid::new_v4().simple()));
    std::fs::create_dir_all(&p).with_context(|| format!("cannot create {}", p.display()))?;
    Ok(p)
}
