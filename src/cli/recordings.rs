//! `remora recordings`: read and check lab recordings (`remora.recording/1`
//! JSON, or CSV series with their scenario beside them) before they are
//! stored (`POST /api/v1/recordings`) or calibrated against.

use crate::calib::recordings::{parse_csv, parse_json, Recording};
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use serde_json::Value;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct RecordingsArgs {
    #[command(subcommand)]
    pub command: RecordingsCommand,
}

#[derive(Debug, Subcommand)]
pub enum RecordingsCommand {
    /// Read and validate recordings files; print what each holds (or, with
    /// --json, the recordings in the JSON format: a CSV converter). A bad
    /// file exits 1 with its line, path and field.
    Check(CheckArgs),
    /// Simulate what was recorded: run each recording's scenario, put the
    /// simulated channels on the recorded axis (the time-origin offset found
    /// as a nuisance), fit the residuals' noise (white + AR(1), tare, drift)
    /// and set the recorded scalars beside the simulated ones.
    Simulate(SimulateArgs),
}

#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Recording files, as for `check`.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// For CSV files: the JSON beside them (default FILE.json).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Worker threads per run (0: all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Run physical inputs outside their documented plausible range.
    #[arg(long)]
    pub allow_extreme: bool,
    /// Print one JSON object: `{recordings: [{id, kind, channels: [{channel,
    /// axis, points, offset_s, rmse, nll, noise, whitened, simulated}],
    /// scalars: [{name, recorded, simulated, residual}]}], dem_runs, wall_s}`.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Recording files: `.json` (one recording or an array) or `.csv` (one
    /// series: `t_s,residual_mass_g`, `displacement_mm,force_n` or
    /// `t_s,fill_height_mm`) with its scenario beside it.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// For CSV files: the JSON beside them, a scenario (`{"kind": ...}`) or a
    /// recording without the CSV's channel (id, conditions, scalars).
    /// Default: FILE.json next to FILE.csv (`r1.csv` -> `r1.json`).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Print the recordings as one JSON array in the recording format.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: RecordingsArgs) -> Result<()> {
    match args.command {
        RecordingsCommand::Check(a) => check(a),
        RecordingsCommand::Simulate(a) => simulate(a),
    }
}

/// Reads every file (JSON or CSV with its scenario beside); ids must differ
/// across the files.
pub fn read_files(files: &[PathBuf], scenario: Option<&Path>) -> Result<Vec<Recording>> {
    let mut all: Vec<(Recording, String)> = Vec::new();
    for f in files {
        let name = f.display().to_string();
        let text = std::fs::read_to_string(f).with_context(|| format!("cannot read {name}"))?;
        let is_csv = f.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"));
        let got = if is_csv {
            let beside = match scenario {
                Some(p) => p.to_path_buf(),
                None => f.with_extension("json"),
            };
            let bname = beside.display().to_string();
            let btext = std::fs::read_to_string(&beside).with_context(|| {
                format!("{name}: a CSV needs its scenario beside it: cannot read {bname} (give --scenario FILE)")
            })?;
            let stem = f
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            vec![parse_csv(&name, &text, &bname, &btext, &stem)?]
        } else {
            parse_json(&name, &text)?
        };
        for r in got {
            if let Some((_, other)) = all.iter().find(|(o, _)| o.id == r.id) {
                bail!("{name}: id `{}` is also a recording of {other}", r.id);
            }
            all.push((r, name.clone()));
        }
    }
    Ok(all.into_iter().map(|(r, _)| r).collect())
}

fn check(a: CheckArgs) -> Result<()> {
    let recs = read_files(&a.files, a.scenario.as_deref())?;
    if a.json {
        let v = Value::Array(recs.iter().map(Recording::to_value).collect());
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!("{:<24} {:<13} {:<34} scalars", "id", "kind", "channels");
    for r in &recs {
        let ch: Vec<String> = r
            .channels
            .iter()
            .map(|(k, c)| format!("{k} ({} pts)", c.x.len()))
            .collect();
        let sc: Vec<String> = r.scalars.iter().map(|(k, v)| format!("{k}={v}")).collect();
        println!(
            "{:<24} {:<13} {:<34} {}",
            r.id,
            r.kind(),
            if ch.is_empty() {
                "-".into()
            } else {
                ch.join(", ")
            },
            if sc.is_empty() {
                "-".into()
            } else {
                sc.join(", ")
            }
        );
        let unknown = r.unknown_conditions();
        if !unknown.is_empty() {
            println!("  kept, not used: conditions {}", unknown.join(", "));
        }
        let uns = r.unsimulated();
        if !uns.is_empty() {
            println!("  kept, no scenario simulates: {}", uns.join(", "));
        }
    }
    println!("{} recording(s) read", recs.len());
    Ok(())
}

fn simulate(a: SimulateArgs) -> Result<()> {
    use crate::calib::compare::compare;
    use crate::dem::world::RunControl;
    let recs = read_files(&a.files, a.scenario.as_deref())?;
    // every scenario checked before anything runs
    let specs: Vec<_> = recs.iter().map(Recording::spec).collect();
    if !a.allow_extreme {
        for (r, s) in recs.iter().zip(&specs) {
            crate::dem::scenarios::limits::check_plausible(s)
                .map_err(|e| anyhow::anyhow!("{}: scenario.{e}", r.id))?;
        }
    }
    let start = std::time::Instant::now();
    let mut out = Vec::new();
    for (k, (r, spec)) in recs.iter().zip(&specs).enumerate() {
        if !a.json {
            eprintln!(
                "[{}/{}] {}: simulating {}",
                k + 1,
                recs.len(),
                r.id,
                spec.kind()
            );
        }
        let res = spec
            .run(a.threads, &mut RunControl::default())
            .with_context(|| format!("{}: the simulation failed", r.id))?;
        let c = compare(r, &res).map_err(|e| anyhow::anyhow!("{}: {e}", r.id))?;
        out.push(c);
    }
    let wall_s = start.elapsed().as_secs_f64();
    if a.json {
        let v = serde_json::json!({"recordings": out, "dem_runs": recs.len(), "wall_s": wall_s});
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    for c in &out {
        println!("{} ({})", c.id, c.kind);
        for ch in &c.channels {
            let wrms = (ch.whitened.iter().map(|v| v * v).sum::<f64>()
                / ch.whitened.len().max(1) as f64)
                .sqrt();
            println!(
                "  {:<16} {:>5} pts  rmse {:.4e}  offset {:+.3} s  whitened rms {:.2}",
                ch.channel, ch.points, ch.rmse, ch.offset_s, wrms
            );
            if let Some(n) = &ch.noise {
                println!(
                    "  {:<16} noise: white {:.3e}, AR(1) {:.3e} (rho {:.3}, tau {:.3} s), tare {:+.3e}, drift {:+.3e}/s, n_eff {:.1} of {}",
                    "",
                    n.model.sigma_white,
                    n.model.sigma_ar,
                    n.ar1_rho,
                    n.model.tau_s,
                    n.model.tare,
                    n.model.drift_per_s,
                    n.n_eff,
                    n.n
                );
            }
        }
        for s in &c.scalars {
            match (s.simulated, s.residual) {
                (Some(sim), Some(res)) => println!(
                    "  {:<24} recorded {:.6}  simulated {:.6}  residual {:+.6}",
                    s.name, s.recorded, sim, res
                ),
                _ => println!(
                    "  {:<24} recorded {:.6}  (no scenario simulates it)",
                    s.name, s.recorded
                ),
            }
        }
    }
    println!("{} DEM run(s), {:.1} s", recs.len(), wall_s);
    Ok(())
}
