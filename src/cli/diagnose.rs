//! `remora diagnose`: the discrepancy engine on recordings of turn tests.
//! The base model's curves come from DEM runs of each distinct scenario
//! (with `--model`'s keys on top), and the base adhesion's sensitivity from
//! one run per JKR energy at a quarter of it; the diagnosis itself is
//! `calib::diagnose`. `remora bench diagnose` runs it over a generated suite.

use crate::calib::diagnose::inputs::{assemble, canonical, plan, saved_model, InputError, Plan};
use crate::calib::diagnose::{diagnose, refit, Diagnosis, Options, Theta, TraceInput};
use crate::calib::recordings::Recording;
use crate::dem::scenarios::{ScenarioSpec, SimResult};
use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Debug, Args)]
pub struct DiagnoseArgs {
    /// Recording files of drip or rib tests with a `residual_mass_g` series
    /// (`remora.recording/1` JSON, or CSV with its scenario beside it).
    /// Readings before t = 0 (the pre-turn baseline) anchor the level.
    #[arg(long, required = true, num_args = 1..)]
    pub recordings: Vec<PathBuf>,
    /// For CSV files: the JSON beside them (default FILE.json).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// The base model: a JSON object of scenario keys put on every
    /// recording's scenario (`material_set`, `materials`, `contact_model`,
    /// `fidelity`, ...). Default: the recordings' own (Table 1).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// DEM runs at most: one base run per distinct scenario, then one per
    /// base JKR energy at a quarter of it (its sensitivity) while the budget
    /// lasts.
    #[arg(long, default_value_t = 150)]
    pub budget_runs: usize,
    /// Bootstrap draws that calibrate the false-alarm rate.
    #[arg(long, default_value_t = 199)]
    pub bootstrap: usize,
    /// The family-wise false-alarm rate.
    #[arg(long, default_value_t = 0.05)]
    pub alpha: f64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Fit one slow noise (SD and correlation time) shared by the
    /// recordings, as of one instrument, unless a likelihood ratio over
    /// them rejects it (the white part stays each recording's own).
    #[arg(long)]
    pub share_noise: bool,
    /// DEM runs side by side (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// Print one JSON object: `verdict`, `mismatch` {located, p_value,
    /// where: [{observable, scenario_ids, window_s, factor,
    /// effect_sigma}]}, `missing_physics` [{name, parameters, interval90,
    /// evidence}], `confounded_with`, `calibrated_parameters`, `fit_before`
    /// and `fit_after` {rmse, heldout_rmse, nll}, `candidates`, `dem_runs`,
    /// `wall_s`, ...
    #[arg(long)]
    pub json: bool,
    /// Also write a report into DIR (created if missing): `report.md` with
    /// one SVG per recording (its residual against the base model, the
    /// recalibrated base and the model with what was found), and
    /// `report.html`, the same on one page with the plots inline.
    #[arg(long, value_name = "DIR")]
    pub report: Option<PathBuf>,
    /// Write the model the diagnosis leaves to FILE: a JSON object of
    /// scenario keys (the material set inline, with the recalibrated JKR
    /// energies the recordings move with; the contact model; `--model`'s own
    /// keys), the shape `--model` takes and a study's scenario carries
    /// (`remora study run STUDY --model FILE`). Of the found physics, only
    /// the paste's creep fitted by DEM runs (`dem_refit`) when it improves
    /// the fit, with its `creep_speedup`; the JSON's
    /// `augmented_model.not_written` says per name what is left out.
    #[arg(long, value_name = "FILE")]
    pub save_model: Option<PathBuf>,
}

/// The DEM side of a diagnosis: base curves per distinct scenario, cached
/// (a suite of cases on the same scenarios runs them once).
#[derive(Default)]
pub struct BaseRuns {
    runs: BTreeMap<String, SimResult>,
    pub dem_runs: usize,
}

impl BaseRuns {
    /// Runs, side by side, the specs not run yet.
    fn ensure(&mut self, specs: &[(ScenarioSpec, String)], jobs: usize) -> Result<()> {
        let todo: Vec<(
            &ScenarioSpec,
            String,
            Option<&crate::dem::checkpoint::Checkpoint>,
        )> = specs
            .iter()
            .filter(|(spec, _)| !self.runs.contains_key(&canonical(spec)))
            .map(|(spec, label)| (spec, label.clone(), None))
            .collect();
        if todo.is_empty() {
            return Ok(());
        }
        eprintln!("{} DEM run(s)", todo.len());
        let done = super::calibrate::run_side_by_side(&todo, jobs, 1);
        for (ask, res) in todo.iter().zip(done) {
            let res = res.map_err(|e| anyhow!("{}: the DEM run failed: {e}", ask.1))?;
            self.dem_runs += 1;
            self.runs.insert(canonical(ask.0), res);
        }
        Ok(())
    }
}

/// An input error as the CLI says it (the flag at fault named).
fn cli(e: InputError) -> anyhow::Error {
    match e.field {
        "budget_runs" => anyhow!("--budget-runs {}", e.message),
        _ => anyhow!(e.message),
    }
}

/// The diagnosis's inputs: its runs planned, run (those not run yet), and
/// each recording's curves built from them; the plan with them.
pub fn inputs(
    recs: &[Recording],
    model: Option<&(String, Value)>,
    budget: usize,
    base: &mut BaseRuns,
    jobs: usize,
) -> Result<(Vec<TraceInput>, Vec<Theta>, Plan)> {
    let plan = plan(recs, model, budget).map_err(cli)?;
    if let Some(n) = &plan.note {
        eprintln!("note: --budget-runs {n}");
    }
    base.ensure(&plan.runs, jobs)?;
    let (inputs, theta) = assemble(recs, &plan, |s| base.runs.get(&canonical(s))).map_err(cli)?;
    Ok((inputs, theta, plan))
}

/// A `--model` file: a JSON object of scenario keys (its name, its value).
pub(crate) fn read_model(p: Option<&Path>) -> Result<Option<(String, Value)>> {
    let Some(p) = p else { return Ok(None) };
    let name = p.display().to_string();
    let text = std::fs::read_to_string(p).with_context(|| format!("cannot read {name}"))?;
    let v: Value = serde_json::from_str(&text).map_err(|e| anyhow!("{name}: not JSON: {e}"))?;
    if !v.is_object() {
        bail!("{name}: must be a JSON object of scenario keys (material_set, materials, contact_model, ...)");
    }
    Ok(Some((name, v)))
}

/// One diagnosis of `recs`, the DEM runs from `base` (cached).
pub fn diagnose_recordings(
    recs: &[Recording],
    model: Option<&(String, Value)>,
    budget: usize,
    opts: Options,
    base: &mut BaseRuns,
    jobs: usize,
) -> Result<Diagnosis> {
    let t0 = Instant::now();
    let runs_before = base.dem_runs;
    let (inputs, theta, plan) = inputs(recs, model, budget, base, jobs)?;
    let mut d = diagnose(&inputs, &Options { theta, ..opts }).map_err(|e| anyhow!(e))?;
    let left = budget.saturating_sub(base.dem_runs - runs_before);
    d.dem_refit = refit_dem(recs, &plan, &inputs, &d, left, base, jobs)?;
    d.dem_runs = base.dem_runs - runs_before;
    // recordings of different models leave no one model to save
    d.augmented_model = saved_model(recs, &plan, model, &d).ok();
    d.wall_s = t0.elapsed().as_secs_f64();
    Ok(d)
}

/// The found loss's DEM counterpart fitted by DEM runs ([`refit`]), when
/// the diagnosis names physics it explains and `budget` has the runs: they
/// run side by side, cached with the base runs.
fn refit_dem(
    recs: &[Recording],
    plan: &Plan,
    inputs: &[TraceInput],
    d: &Diagnosis,
    budget: usize,
    base: &mut BaseRuns,
    jobs: usize,
) -> Result<Option<refit::DemRefit>> {
    let dt = refit::base_step(plan, |s| base.runs.get(&canonical(s)));
    let mut run = |todo: &[(ScenarioSpec, String)]| -> std::result::Result<Vec<SimResult>, String> {
        base.ensure(todo, jobs).map_err(|e| e.to_string())?;
        todo.iter()
            .map(|(s, l)| {
                base.runs
                    .get(&canonical(s))
                    .cloned()
                    .ok_or_else(|| format!("{l}: its DEM run is missing"))
            })
            .collect()
    };
    let out =
        refit::refit_with(recs, plan, inputs, d, dt, budget, &mut run).map_err(|e| anyhow!(e))?;
    let explains = refit::wanted(d);
    if out.is_none() && !explains.is_empty() {
        eprintln!(
            "note: the creep refit of {} needs {} DEM runs per scenario; --budget-runs leaves {budget}",
            explains.join(", "),
            refit::RUNS
        );
    }
    Ok(out)
}

pub fn run(a: DiagnoseArgs) -> Result<()> {
    if !(a.alpha > 0.0 && a.alpha < 0.5) {
        bail!("--alpha {}: must be between 0 and 0.5", a.alpha);
    }
    if a.bootstrap < 19 {
        bail!(
            "--bootstrap {}: 19 draws or more (199 by default)",
            a.bootstrap
        );
    }
    let recs = super::recordings::read_files(&a.recordings, a.scenario.as_deref())?;
    let model = read_model(a.model.as_deref())?;
    let jobs = super::calibrate::jobs(a.jobs);
    let opts = Options {
        bootstrap: a.bootstrap,
        alpha: a.alpha,
        seed: a.seed,
        share_noise: a.share_noise,
        ..Options::default()
    };
    // refused before any run: recordings of different models, a folder that
    // is not there
    if let Some(f) = &a.save_model {
        plan(&recs, model.as_ref(), a.budget_runs)
            .map_err(cli)?
            .model_scenario(&recs)
            .map_err(|e| anyhow!("--save-model {}: {}", f.display(), e.message))?;
        let dir = f.parent().filter(|d| !d.as_os_str().is_empty());
        if let Some(dir) = dir.filter(|d| !d.is_dir()) {
            bail!("--save-model {}: no folder {}", f.display(), dir.display());
        }
    }
    let mut base = BaseRuns::default();
    let d = diagnose_recordings(&recs, model.as_ref(), a.budget_runs, opts, &mut base, jobs)?;
    if let Some(f) = &a.save_model {
        // the recordings were checked to share one model before the runs
        let m = d.augmented_model.as_ref().ok_or_else(|| {
            anyhow!(
                "--save-model {}: the recordings' scenario with the recalibrated model does not read",
                f.display()
            )
        })?;
        let text = serde_json::to_string_pretty(&m.model)? + "\n";
        std::fs::write(f, text).with_context(|| format!("cannot write {}", f.display()))?;
        let left: Vec<&str> = m.not_written.iter().map(|n| n.name.as_str()).collect();
        eprintln!(
            "model: {} ({} recalibrated parameter(s) written; not in it: {})",
            f.display(),
            m.written.len(),
            if left.is_empty() {
                "nothing".to_string()
            } else {
                left.join(", ")
            }
        );
    }
    if let Some(dir) = &a.report {
        super::calibrate::write_report(dir, crate::report::diagnosis::render(&d))?;
        eprintln!("report: {}", dir.join("report.html").display());
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&d)?);
    } else {
        print_summary(&d);
    }
    Ok(())
}

fn print_summary(d: &Diagnosis) {
    println!("Verdict: {}", d.verdict);
    let m = &d.mismatch;
    println!(
        "Mismatch: {} (max |z| {:.2}, family-wise critical value {:.2}, p = {:.3}, {} bootstrap draws)",
        if m.located { "located" } else { "none located" },
        m.statistic,
        m.critical_value,
        m.p_value,
        d.bootstrap
    );
    for w in m.where_.iter().take(6) {
        println!(
            "  {} {:.0}–{:.0} s {}: {:+.1} σ ({})",
            w.observable,
            w.window_s[0],
            w.window_s[1],
            w.factor.as_deref().unwrap_or(""),
            w.effect_sigma,
            w.scenario_ids.join(", ")
        );
    }
    for p in &d.missing_physics {
        println!("Missing physics: {}", p.name);
        for (k, v) in &p.parameters {
            let iv = p
                .interval90
                .get(k)
                .map(|i| format!(" (90 %: {:.4}–{:.4})", i[0], i[1]))
                .unwrap_or_default();
            println!("  {k} = {v:.4}{iv}");
        }
        for g in &p.evidence.passed {
            println!("  passed: {g}");
        }
    }
    if !d.confounded_with.is_empty() {
        println!("Confounded: {}", d.confounded_with.join(", "));
        if let Some(e) = &d.separating_experiment {
            println!("  to tell them apart: {e}");
        }
    }
    if d.verdict == "unexplained" {
        println!("No candidate passes every gate; the best:");
        for c in d.candidates.iter().take(3) {
            println!("  {}: failed {}", c.name, c.evidence.failed.join("; "));
        }
    }
    println!(
        "Fit: rmse {:.4} → {:.4} g, held-out rmse {:.4} → {:.4} g, nll {:.1} → {:.1}",
        d.fit_before.rmse,
        d.fit_after.rmse,
        d.fit_before.heldout_rmse,
        d.fit_after.heldout_rmse,
        d.fit_before.nll,
        d.fit_after.nll
    );
    if let Some(r) = &d.dem_refit {
        let [lo, hi] = r.interval90["relaxation_time_s"];
        println!(
            "In the DEM ({}): the paste's creep, tau = {:.4} s (90 %: {:.4}-{:.4} s), RMSE {:.4} g vs the base's {:.4} g: {}",
            r.explains.join(", "),
            r.parameters["relaxation_time_s"],
            lo,
            hi,
            r.fit.rmse,
            r.fit_base.rmse,
            if r.improves { "improves the fit" } else { "does not improve the fit" }
        );
    }
    println!("DEM runs: {}, wall time {:.1} s", d.dem_runs, d.wall_s);
}

/// `remora bench diagnose`: every case of a suite (a folder per case under
/// `SUITE/cases`, its recordings in it), one result each in OUT.
#[derive(Debug, Args)]
pub struct BenchDiagnoseArgs {
    /// The suite folder (as `remora-synth suite` writes it).
    #[arg(long)]
    pub suite: PathBuf,
    /// Where each case's diagnosis goes (OUT/CASE.json).
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, default_value_t = 199)]
    pub bootstrap: usize,
    #[arg(long, default_value_t = 150)]
    pub budget_runs: usize,
    /// Only the first N cases.
    #[arg(long)]
    pub limit: Option<usize>,
    /// As `remora diagnose --share-noise`.
    #[arg(long)]
    pub share_noise: bool,
}

pub fn run_bench(b: BenchDiagnoseArgs) -> Result<()> {
    let cases_dir = b.suite.join("cases");
    let mut cases: Vec<PathBuf> = std::fs::read_dir(&cases_dir)
        .with_context(|| format!("cannot read {}", cases_dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    cases.sort();
    if let Some(n) = b.limit {
        cases.truncate(n);
    }
    if cases.is_empty() {
        bail!("{}: no case folders", cases_dir.display());
    }
    std::fs::create_dir_all(&b.out)
        .with_context(|| format!("cannot create {}", b.out.display()))?;
    let mut base = BaseRuns::default();
    let t0 = Instant::now();
    let mut verdicts: BTreeMap<&'static str, usize> = BTreeMap::new();
    for (k, c) in cases.iter().enumerate() {
        let mut files: Vec<PathBuf> = std::fs::read_dir(c)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "json"))
            .collect();
        files.sort();
        let recs = super::recordings::read_files(&files, None)?;
        let opts = Options {
            bootstrap: b.bootstrap,
            seed: 1,
            share_noise: b.share_noise,
            ..Options::default()
        };
        let d = diagnose_recordings(
            &recs,
            None,
            b.budget_runs,
            opts,
            &mut base,
            super::calibrate::jobs(0),
        )?;
        let name = c
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        std::fs::write(
            b.out.join(format!("{name}.json")),
            serde_json::to_string_pretty(&d)?,
        )?;
        *verdicts.entry(d.verdict).or_default() += 1;
        eprintln!(
            "[{}/{}] {name}: {} ({:.1} s, {} DEM runs)",
            k + 1,
            cases.len(),
            d.verdict,
            d.wall_s,
            d.dem_runs
        );
    }
    println!(
        "{} cases in {:.0} s ({} DEM runs in all, shared across cases): {:?}",
        cases.len(),
        t0.elapsed().as_secs_f64(),
        base.dem_runs,
        verdicts
    );
    Ok(())
}
