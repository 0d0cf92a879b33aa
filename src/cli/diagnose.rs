//! `remora diagnose`: the discrepancy engine on recordings of turn tests.
//! The base model's curves come from DEM runs of each distinct scenario
//! (with `--model`'s keys on top), and the base adhesion's sensitivity from
//! one run per JKR energy at a quarter of it; the diagnosis itself is
//! `calib::diagnose`. `remora bench diagnose` runs it over a generated suite.

use crate::calib::compare::{interpolate, simulated_channel};
use crate::calib::diagnose::library::Meta;
use crate::calib::diagnose::{diagnose, Diagnosis, Options, Theta, TraceInput};
use crate::calib::params;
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
}

/// The DEM side of a diagnosis: base curves per distinct scenario, cached
/// (a suite of cases on the same scenarios runs them once).
#[derive(Default)]
pub struct BaseRuns {
    runs: BTreeMap<String, SimResult>,
    pub dem_runs: usize,
}

fn canonical(spec: &ScenarioSpec) -> String {
    serde_json::to_string(spec).unwrap_or_default()
}

/// A recording's scenario with the model's keys on top.
fn with_model(rec: &Recording, model: Option<&(String, Value)>) -> Result<(Value, ScenarioSpec)> {
    let mut v = rec.scenario.clone();
    if let Some((name, Value::Object(m))) = model {
        let obj = v
            .as_object_mut()
            .ok_or_else(|| anyhow!("recording {}: scenario is not an object", rec.id))?;
        for (k, x) in m {
            obj.insert(k.clone(), x.clone());
        }
        let spec = ScenarioSpec::from_value(v.clone())
            .map_err(|e| anyhow!("{name}: on recording {}: {e}", rec.id))?;
        return Ok((v, spec));
    }
    let spec = rec.spec();
    Ok((v, spec))
}

/// The recording's test geometry without its substrate (the amplitude a
/// cohesive effect shares across substrates).
fn group_label(spec: &Value) -> String {
    let num = |k: &str| spec.get(k).and_then(|v| v.as_f64());
    let kind = spec.get("kind").and_then(|v| v.as_str()).unwrap_or("?");
    let mut s = kind.to_string();
    if let Some(m) = num("paste_mass_g") {
        s += &format!(" {m} g");
    }
    if let Some(t) = num("tilt_deg") {
        s += &format!(" {t}°");
    }
    if let Some(p) = spec.get("plate_mm").and_then(|v| v.as_array()) {
        let d: Vec<String> = p
            .iter()
            .filter_map(|x| x.as_f64())
            .map(|x| x.to_string())
            .collect();
        s += &format!(" {} mm", d.join("×"));
    }
    s
}

/// The JKR energies of the base model a scenario uses: paste–paste and
/// paste–its substrate (name, value).
fn adhesion_of(spec_value: &Value) -> Vec<(String, f64)> {
    use crate::dem::materials::PASTE;
    let mut out = Vec::new();
    let mut names = vec![format!("pair.{PASTE}/{PASTE}.jkr_surface_energy_j_m2")];
    if let Some(s) = spec_value.get("substrate").and_then(|v| v.as_str()) {
        names.push(format!("pair.{PASTE}/{s}.jkr_surface_energy_j_m2"));
    }
    for n in names {
        if let Some(v) = params::get_number(spec_value, &n) {
            out.push((n, v));
        }
    }
    out
}

impl BaseRuns {
    /// Runs, side by side, the specs not run yet.
    fn ensure(&mut self, specs: &[(ScenarioSpec, String)], jobs: usize) -> Result<()> {
        let mut todo: Vec<(
            &ScenarioSpec,
            String,
            Option<&crate::dem::checkpoint::Checkpoint>,
        )> = Vec::new();
        let mut keys: Vec<String> = Vec::new();
        for (spec, label) in specs {
            let key = canonical(spec);
            if !self.runs.contains_key(&key) && !keys.contains(&key) {
                keys.push(key);
                todo.push((spec, label.clone(), None));
            }
        }
        if todo.is_empty() {
            return Ok(());
        }
        eprintln!("{} DEM run(s) for the base model", todo.len());
        let done = super::calibrate::run_side_by_side(&todo, jobs, 1);
        for ((key, ask), res) in keys.into_iter().zip(&todo).zip(done) {
            let res = res.map_err(|e| anyhow!("{}: the DEM run failed: {e}", ask.1))?;
            self.dem_runs += 1;
            self.runs.insert(key, res);
        }
        Ok(())
    }

    fn get(&self, spec: &ScenarioSpec) -> &SimResult {
        &self.runs[&canonical(spec)]
    }
}

/// A scenario with one JKR energy at a quarter of its value.
fn quartered(v: &Value, name: &str, value: f64, id: &str) -> Result<ScenarioSpec> {
    let mut pv = v.clone();
    params::set_number(&mut pv, name, value / 4.0)
        .map_err(|e| anyhow!("recording {id}: {name}: {e}"))?;
    ScenarioSpec::from_value(pv).map_err(|e| anyhow!("recording {id}: {name} at a quarter: {e}"))
}

/// Builds the diagnosis's inputs: each recording's readings, the base
/// model's curve on its times and the sensitivities.
pub fn inputs(
    recs: &[Recording],
    model: Option<&(String, Value)>,
    budget: usize,
    base: &mut BaseRuns,
    jobs: usize,
) -> Result<(Vec<TraceInput>, Vec<Theta>)> {
    let mut prepared = Vec::new();
    for r in recs {
        let kind = r.kind();
        if kind != "drip_droop" && kind != "rib_drop" {
            bail!(
                "recording {}: scenario.kind is `{kind}`; diagnose reads turn tests (drip_droop, rib_drop)",
                r.id
            );
        }
        let ch = r.channels.get("residual_mass_g").ok_or_else(|| {
            anyhow!(
                "recording {}: channels.residual_mass_g: missing (diagnose needs the mass series)",
                r.id
            )
        })?;
        if ch.x.len() < 20 {
            bail!(
                "recording {}: channels.residual_mass_g: {} readings are too few (20 or more)",
                r.id,
                ch.x.len()
            );
        }
        let (v, spec) = with_model(r, model)?;
        prepared.push((r, ch, v, spec));
    }
    // the distinct scenarios and the runs they need
    let mut distinct: Vec<String> = prepared.iter().map(|p| canonical(&p.3)).collect();
    distinct.sort();
    distinct.dedup();
    if budget < distinct.len() {
        bail!(
            "--budget-runs {budget}: the {} distinct scenarios need one base run each",
            distinct.len()
        );
    }
    let with_sens = budget >= distinct.len() * 3;
    if !with_sens {
        eprintln!(
            "note: --budget-runs {budget} leaves no runs for the adhesion's sensitivity; the base model is not recalibrated"
        );
    }
    // every run first, side by side
    let mut asks: Vec<(ScenarioSpec, String)> = Vec::new();
    for (r, _, v, spec) in &prepared {
        asks.push((spec.clone(), format!("base for {}", r.id)));
        if with_sens {
            for (name, value) in adhesion_of(v) {
                asks.push((
                    quartered(v, &name, value, &r.id)?,
                    format!("{name} / 4 for {}", r.id),
                ));
            }
        }
    }
    base.ensure(&asks, jobs)?;
    let mut theta: Vec<Theta> = Vec::new();
    let mut out = Vec::new();
    for (r, ch, v, spec) in &prepared {
        let res = base.get(spec);
        let sim = simulated_channel(res, "residual_mass_g")
            .map_err(|e| anyhow!("recording {}: {e}", r.id))?;
        let t = ch.x.clone();
        let base_curve: Vec<f64> = t.iter().map(|&x| interpolate(&sim, x)).collect();
        let mut sens_cols: Vec<(usize, Vec<f64>)> = Vec::new();
        if with_sens {
            for (name, value) in adhesion_of(v) {
                let k = match theta.iter().position(|th| th.name == name) {
                    Some(k) => k,
                    None => {
                        theta.push(Theta {
                            name: name.clone(),
                            value,
                            stepped_to: value / 4.0,
                        });
                        theta.len() - 1
                    }
                };
                let pspec = quartered(v, &name, value, &r.id)?;
                let psim = simulated_channel(base.get(&pspec), "residual_mass_g")
                    .map_err(|e| anyhow!("recording {}: {e}", r.id))?;
                let col: Vec<f64> = t
                    .iter()
                    .zip(&base_curve)
                    .map(|(&x, b)| interpolate(&psim, x) - b)
                    .collect();
                sens_cols.push((k, col));
            }
        }
        let num = |k: &str| v.get(k).and_then(|x| x.as_f64());
        let pre: Vec<f64> = t
            .iter()
            .zip(&ch.values)
            .filter(|(x, _)| **x <= 0.0)
            .map(|(_, y)| *y)
            .collect();
        let dosed = num("paste_mass_g")
            .or_else(|| {
                v.get("fill")
                    .and_then(|f| f.get("mass_g"))
                    .and_then(|x| x.as_f64())
            })
            .unwrap_or_else(|| pre.first().copied().unwrap_or(ch.values[0]));
        let cond = |k: &str| r.conditions.get(k).and_then(|x| x.as_f64());
        out.push((
            TraceInput {
                meta: Meta {
                    id: r.id.clone(),
                    group: group_label(v),
                    substrate: v
                        .get("substrate")
                        .and_then(|x| x.as_str())
                        .unwrap_or("?")
                        .to_string(),
                    relative_humidity: cond("relative_humidity"),
                    open_time_min: cond("open_time_min"),
                    turn_s: num("tilt_duration_s").unwrap_or(1.0),
                    dosed_g: dosed,
                },
                t,
                y: ch.values.clone(),
                base: base_curve,
                sensitivity: Vec::new(),
            },
            sens_cols,
        ));
    }
    // every recording gets a column per parameter (zeros where it does not act)
    let inputs = out
        .into_iter()
        .map(|(mut inp, cols)| {
            inp.sensitivity = (0..theta.len())
                .map(|k| {
                    cols.iter()
                        .find(|(j, _)| *j == k)
                        .map(|(_, c)| c.clone())
                        .unwrap_or_else(|| vec![0.0; inp.t.len()])
                })
                .collect();
            inp
        })
        .collect();
    Ok((inputs, theta))
}

fn read_model(p: Option<&Path>) -> Result<Option<(String, Value)>> {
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
    let (inputs, theta) = inputs(recs, model, budget, base, jobs)?;
    let mut d = diagnose(&inputs, &Options { theta, ..opts }).map_err(|e| anyhow!(e))?;
    d.dem_runs = base.dem_runs - runs_before;
    d.wall_s = t0.elapsed().as_secs_f64();
    Ok(d)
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
        ..Options::default()
    };
    let mut base = BaseRuns::default();
    let d = diagnose_recordings(&recs, model.as_ref(), a.budget_runs, opts, &mut base, jobs)?;
    if let Some(dir) = &a.report {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create --report {}", dir.display()))?;
        for (name, text) in crate::report::diagnosis::render(&d) {
            let p = dir.join(name);
            std::fs::write(&p, text).with_context(|| format!("cannot write {}", p.display()))?;
        }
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
