//! `remora calibrate`: fit named parameters to recordings with 90 %
//! intervals (the loop is `calib::calibrate`'s ask/tell; the runs it asks for
//! run here side by side, a wave at a time).

use crate::calib::calibrate::{
    adhesion_free, default_budget, distinct_scenarios, free_params_from, BedRequest, Calibration,
    FreeParam, Report, RunRequest,
};
use crate::calib::recordings::Recording;
use crate::dem::checkpoint::Checkpoint;
use crate::dem::scenarios::{ScenarioSpec, SimResult};
use crate::dem::world::RunControl;
use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, ValueEnum};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// The paper's calibration flows: each sets its free parameters when none is named.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Flow {
    /// The JKR surface energies, paste–paste and paste–substrate (each
    /// substrate of the recordings), from pull-off recordings: each from a
    /// quarter to four times its Table 1 value.
    Adhesion,
    /// The particle radius from bulk-density recordings: the bulk density at
    /// each candidate radius (`--radii`, the paper's 0.6–1.5 mm by default),
    /// `--replicates` seeds each, its error against the measured with a 90 %
    /// interval; the largest radius shown within `--tolerance-pct` (its whole
    /// interval inside it) is chosen, the cheapest, or the smallest error
    /// when none is.
    Radius,
    /// The contact parameters checked by drip tests: the residual mass per
    /// substrate, measured against simulated (`--replicates` seeds, with
    /// `--set` values such as a calibrated γ), the difference with its 90 %
    /// interval and a verdict (`within_noise`, `outside`, `unknown`).
    Contacts,
}

#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// A flow of the paper (its free parameters by default).
    pub flow: Option<Flow>,
    /// Recording files (`remora.recording/1` JSON, or CSV with its scenario
    /// beside it, as for `remora recordings check`).
    #[arg(long, required = true, num_args = 1..)]
    pub recordings: Vec<PathBuf>,
    /// For CSV files: the JSON beside them (default FILE.json).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// A free parameter and its range: `NAME=LOW:HIGH` (`pair.A/B.FIELD`,
    /// `material.M.FIELD` or a dotted scenario key). Repeat for more.
    #[arg(long = "free")]
    pub free: Vec<String>,
    /// A prior: `NAME=lognormal:MEDIAN:CV` or `NAME=uniform` (the default:
    /// uniform on the range).
    #[arg(long = "prior")]
    pub prior: Vec<String>,
    /// DEM runs at most (default: (6 + 8 per free parameter) per distinct
    /// scenario; the last one confirms the estimate).
    #[arg(long)]
    pub budget_runs: Option<usize>,
    /// Settled beds per scenario the exploring runs branch from, each
    /// settled once with the priors' medians, so a run skips placing and
    /// settling the paste (default 0: every run settles its own). Only where
    /// the free parameters act after the settle (materials, not the radius).
    #[arg(long)]
    pub beds: Option<usize>,
    /// Seed of the space-filling design.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Runs side by side (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// Worker threads per run.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Save the loop's state to FILE after every run, and resume from it
    /// when it exists (a calibration stopped part way goes on).
    #[arg(long)]
    pub state: Option<PathBuf>,
    /// radius: the candidate radii (mm), comma-separated (default
    /// 0.6,0.8,1.0,1.2,1.5, the paper's).
    #[arg(long, value_delimiter = ',')]
    pub radii: Vec<f64>,
    /// radius, contacts: runs per scenario (and radius), each its own seed.
    #[arg(long, default_value_t = 3)]
    pub replicates: usize,
    /// radius: the largest acceptable |error| of the bulk density (%).
    #[arg(long, default_value_t = 5.0)]
    pub tolerance_pct: f64,
    /// contacts: a parameter set on every run, `NAME=VALUE` (a calibrated
    /// `pair.polymer/galvanized_steel.jkr_surface_energy_j_m2=3.2`, say).
    #[arg(long = "set")]
    pub set: Vec<String>,
    /// Run physical inputs outside their documented plausible range.
    #[arg(long)]
    pub allow_extreme: bool,
    /// Print one JSON object: `{parameters: [{name, estimate, interval90,
    /// prior, informed}], recordings: [{id, rmse, nll, noise: {white, ar1,
    /// ar1_rho, drift, tare, offset_s}}], observables, points, dem_runs, beds, bed_settles,
    /// wall_s, converged}`.
    #[arg(long)]
    pub json: bool,
    /// Write `report.md` with SVG plots (recorded against simulated at the
    /// estimate, the parameters' intervals, the error per recording) into DIR.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

fn free_params(a: &CalibrateArgs, recs: &[Recording]) -> Result<Vec<FreeParam>> {
    let names = if a.free.is_empty() {
        match a.flow {
            Some(Flow::Adhesion) => adhesion_free(recs),
            Some(Flow::Radius | Flow::Contacts) => unreachable!("run by cli::flows"),
            None => bail!("name the free parameters: --free NAME=LOW:HIGH (or a flow: adhesion, radius, contacts)"),
        }
    } else {
        a.free.clone()
    };
    free_params_from(&names, &a.prior).map_err(|e| anyhow!(e))
}

pub fn run(a: CalibrateArgs) -> Result<()> {
    let recs = super::recordings::read_files(&a.recordings, a.scenario.as_deref())?;
    if matches!(a.flow, Some(Flow::Radius | Flow::Contacts)) {
        return super::flows::run(&a, &recs);
    }
    for (given, flag) in [
        (!a.radii.is_empty(), "--radii"),
        (!a.set.is_empty(), "--set"),
    ] {
        if given {
            bail!("{flag} belongs to the radius and contacts flows (remora calibrate radius|contacts)");
        }
    }
    let free = free_params(&a, &recs)?;
    if !a.allow_extreme {
        plausible_ranges(&free, &recs)?;
    }
    let start = Instant::now();
    let mut cal = match a.state.as_deref().filter(|p| p.exists()) {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read --state {}", p.display()))?;
            let st: Calibration = serde_json::from_str(&text)
                .with_context(|| format!("--state {}: not a calibration state", p.display()))?;
            if st.free != free {
                bail!(
                    "--state {}: it calibrates other free parameters; remove it or name the same",
                    p.display()
                );
            }
            let c = Calibration::resume(st, recs.clone());
            eprintln!(
                "resuming {}: {} DEM run(s) already told",
                p.display(),
                c.dem_runs()
            );
            c
        }
        None => {
            let scenarios = distinct_scenarios(&recs);
            let budget = a
                .budget_runs
                .unwrap_or_else(|| default_budget(free.len(), scenarios));
            let mut c =
                Calibration::new(free, recs.clone(), budget, a.seed).map_err(|e| anyhow!(e))?;
            if let Some(n) = a.beds {
                c.set_beds(n).map_err(|e| anyhow!("--{e}"))?;
            }
            c
        }
    };
    if a.beds.is_some_and(|n| n != cal.beds) {
        bail!(
            "--beds {}: --state {} was set up with {}; remove it or give the same",
            a.beds.unwrap_or(0),
            a.state.as_deref().unwrap_or(Path::new("")).display(),
            cal.beds
        );
    }
    let mut beds: HashMap<String, Checkpoint> = HashMap::new();
    let jobs = jobs(a.jobs);
    let mut confirm: Vec<(usize, SimResult)> = Vec::new();
    loop {
        let asks = cal.ask();
        if asks.is_empty() {
            break;
        }
        if !a.allow_extreme {
            for r in &asks {
                crate::dem::scenarios::limits::check_plausible(&r.spec).map_err(|e| {
                    anyhow!("{}: scenario.{e} (give --allow-extreme to run it)", r.label)
                })?;
            }
        }
        let wave = asks[0].wave;
        let is_confirm = cal.points[asks[0].point].confirm;
        eprintln!(
            "wave {wave}{}: {} DEM run(s) ({} told so far)",
            if is_confirm {
                " (confirmation at the estimate)"
            } else {
                ""
            },
            asks.len(),
            cal.dem_runs()
        );
        settle_beds(&asks, &mut beds, jobs, a.threads)?;
        let runs: Vec<_> = asks
            .iter()
            .map(|r| {
                (
                    &r.spec,
                    format!("run {}.{}: {}", r.point, r.group, r.label),
                    r.bed.as_ref().and_then(|b| beds.get(&b.key)),
                )
            })
            .collect();
        let results = run_side_by_side(&runs, jobs, a.threads);
        for (r, res) in asks.iter().zip(results) {
            let told = match &res {
                Ok(s) => cal.tell(r.point, r.group, Ok(s)),
                Err(e) => cal.tell(r.point, r.group, Err(e.to_string())),
            };
            told.map_err(|e| anyhow!(e))?;
            if is_confirm {
                if let Ok(s) = res {
                    confirm.push((r.group, s));
                }
            }
            if let Some(p) = &a.state {
                save_state(p, &cal)?;
            }
        }
    }
    let report = cal.report().map_err(|e| anyhow!(e))?;
    let wall_s = start.elapsed().as_secs_f64();
    let comparisons = cal.comparisons(&confirm);
    if let Some(dir) = &a.report {
        let recorded = cal.recorded_channels();
        let files = crate::report::calibration::render(&report, &comparisons, &recorded, wall_s);
        write_report(dir, files)?;
    }
    if a.json {
        let mut v = serde_json::to_value(&report)?;
        v["wall_s"] = wall_s.into();
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    print_report(&report, wall_s);
    Ok(())
}

/// `--report DIR`: writes a report's files (name, text) into DIR, creating it.
pub(super) fn write_report(dir: &std::path::Path, files: Vec<(String, String)>) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create --report {}", dir.display()))?;
    for (name, text) in files {
        let p = dir.join(name);
        std::fs::write(&p, text).with_context(|| format!("cannot write {}", p.display()))?;
    }
    Ok(())
}

/// `--jobs`: 0 is one per core.
pub(super) fn jobs(j: usize) -> usize {
    if j == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        j
    }
}

/// Settles, side by side, the shared beds the asked runs branch from that
/// are not settled yet.
fn settle_beds(
    asks: &[RunRequest],
    beds: &mut HashMap<String, Checkpoint>,
    jobs: usize,
    threads: usize,
) -> Result<()> {
    let mut todo: Vec<&BedRequest> = Vec::new();
    for b in asks.iter().filter_map(|r| r.bed.as_ref()) {
        if !beds.contains_key(&b.key) && !todo.iter().any(|t| t.key == b.key) {
            todo.push(b);
        }
    }
    if todo.is_empty() {
        return Ok(());
    }
    eprintln!("settling {} shared bed(s)", todo.len());
    let settled = side_by_side(&todo, jobs, |b| {
        let t0 = Instant::now();
        let bed = b.spec.settle(threads, &AtomicBool::new(false), None, 0);
        eprintln!("  {} settled ({:.1} s)", b.key, t0.elapsed().as_secs_f64());
        bed
    });
    for (b, bed) in todo.iter().zip(settled) {
        let bed = bed
            .map_err(|e| anyhow!("{}: the shared bed did not settle: {e}", b.key))?
            .ok_or_else(|| anyhow!("{}: the shared bed's settle was stopped", b.key))?;
        beds.insert(b.key.clone(), bed);
    }
    Ok(())
}

/// `f` over `items`, `jobs` at a time: plain threads pulling from a shared
/// counter, so an item never waits behind another on a busy worker and no
/// more than `jobs` run at once.
fn side_by_side<T: Sync, R: Send>(items: &[T], jobs: usize, f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;
    let next = AtomicUsize::new(0);
    let out: Mutex<Vec<Option<R>>> = Mutex::new((0..items.len()).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..jobs.min(items.len()).max(1) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(item) = items.get(i) else { break };
                let r = f(item);
                out.lock().expect("no worker panics holding it")[i] = Some(r);
            });
        }
    });
    out.into_inner()
        .expect("no worker panics holding it")
        .into_iter()
        .map(|r| r.expect("every item ran"))
        .collect()
}

/// Runs the asked DEM runs, `jobs` at a time, each on its own pool of
/// `threads` (and from its shared settled bed where it names one).
pub(super) fn run_side_by_side(
    asks: &[(&ScenarioSpec, String, Option<&Checkpoint>)],
    jobs: usize,
    threads: usize,
) -> Vec<Result<SimResult, crate::dem::scenarios::ScenarioError>> {
    side_by_side(asks, jobs, |r| {
        let t0 = Instant::now();
        let res = r.0.run(
            threads,
            &mut RunControl {
                from_state: r.2,
                ..Default::default()
            },
        );
        eprintln!(
            "  {} ({:.1} s){}",
            r.1,
            t0.elapsed().as_secs_f64(),
            if res.is_err() { " failed" } else { "" }
        );
        res
    })
}

/// Both ends of every free range inside the scenarios' plausible ranges,
/// checked before anything runs.
fn plausible_ranges(free: &[FreeParam], recs: &[Recording]) -> Result<()> {
    for r in recs {
        for f in free {
            for v in [f.low, f.high] {
                let mut s = r.scenario.clone();
                if crate::calib::params::set_number(&mut s, &f.name, v).is_err() {
                    continue; // refused with its reason when the loop is set up
                }
                let Ok(spec) = crate::dem::scenarios::ScenarioSpec::from_value(s) else {
                    continue;
                };
                crate::dem::scenarios::limits::check_plausible(&spec).map_err(|e| {
                    anyhow!(
                        "--free {}={v}: {}: scenario.{e} (narrow the range or give --allow-extreme)",
                        f.name,
                        r.id
                    )
                })?;
            }
        }
    }
    Ok(())
}

pub(super) fn save_state<T: serde::Serialize>(p: &Path, state: &T) -> Result<()> {
    let tmp = p.with_extension("tmp");
    std::fs::write(&tmp, serde_json::to_string(state)?)
        .with_context(|| format!("cannot write --state {}", tmp.display()))?;
    std::fs::rename(&tmp, p).with_context(|| format!("cannot write --state {}", p.display()))?;
    Ok(())
}

fn print_report(r: &Report, wall_s: f64) {
    println!(
        "{:<52} {:>12} {:>27}  prior",
        "parameter", "estimate", "90 % interval"
    );
    for p in &r.parameters {
        println!(
            "{:<52} {:>12.5e} [{:>12.5e}, {:>12.5e}]  {}{}",
            p.name,
            p.estimate,
            p.interval90[0],
            p.interval90[1],
            p.prior["kind"].as_str().unwrap_or(""),
            p.note
                .as_deref()
                .map(|n| format!("  ({n})"))
                .unwrap_or_default()
        );
    }
    println!("at the estimate:");
    for f in &r.recordings {
        match &f.noise {
            Some(n) => println!(
                "  {:<24} rmse {:.4e}  nll {:.2}  noise: white {:.3e}, AR(1) {:.3e} (rho {:.3}), drift {:+.3e}, tare {:+.3e}, offset {:+.3} s",
                f.id, f.rmse, f.nll, n.white, n.ar1, n.ar1_rho, n.drift, n.tare, n.offset_s
            ),
            None => println!("  {:<24} rmse {:.4e}", f.id, f.rmse),
        }
    }
    for o in &r.observables {
        println!(
            "  {:<40} run-to-run scatter the emulator cannot follow (SD) {:.3e}, replicates {:.3e}",
            o.observable, o.simulation_sd, o.replicate_sd
        );
    }
    for n in &r.notes {
        println!("note: {n}");
    }
    println!(
        "{} DEM run(s), {:.1} s, {}",
        r.dem_runs,
        wall_s,
        if r.converged {
            "converged (the emulator's uncertainty is under one deviance unit where it matters)"
        } else {
            "not converged: the budget ended first (the intervals include the emulator's uncertainty)"
        }
    );
}
