//! CLI commands of the engine: `simulate`, `scenario example`, `bench dem`.

use crate::dem::lammps_data;
use crate::dem::scenarios::{bed, ScenarioSpec, SimResult};
use crate::dem::world::{Flow, RunControl};
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use serde::Serialize;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Scenario spec (JSON; `remora scenario example KIND` prints one).
    pub spec: PathBuf,
    /// Print one JSON object (kind, scalars, series, manifest, performance).
    #[arg(long)]
    pub json: bool,
    /// Worker threads (default: all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
}

#[derive(Debug, Args)]
pub struct ScenarioArgs {
    #[command(subcommand)]
    pub command: ScenarioCommand,
}

#[derive(Debug, Subcommand)]
pub enum ScenarioCommand {
    /// Print the default spec of a scenario kind.
    Example {
        /// Scenario kind (e.g. `pulloff`).
        kind: String,
    },
    /// List the scenario kinds.
    List,
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub command: BenchCommand,
}

#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Time the engine on a dense resting JKR bed (the beds LAMMPS was timed on).
    Dem(BenchDemArgs),
}

#[derive(Debug, Args)]
pub struct BenchDemArgs {
    /// 556 (2 g on 30 x 30 mm) or 14000 (50 g on 60 x 60 mm); or any N with --data.
    #[arg(long, default_value_t = 14000)]
    pub particles: usize,
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Timed steps (after 200 warm-up steps).
    #[arg(long, default_value_t = 2000)]
    pub steps: u64,
    /// Time step as a fraction of the Rayleigh time (the LAMMPS figures used 0.05).
    #[arg(long, default_value_t = 0.05)]
    pub dt_fraction: f64,
    /// A LAMMPS data file (atom_style sphere) to use instead of the embedded beds.
    #[arg(long)]
    pub data: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

pub fn run_simulate(a: SimulateArgs) -> Result<()> {
    let text = std::fs::read_to_string(&a.spec)
        .with_context(|| format!("cannot read {}", a.spec.display()))?;
    let spec = ScenarioSpec::from_json(&text)?;
    let bar = if a.json {
        None
    } else {
        let b = indicatif::ProgressBar::new(1000);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} {msg} [{bar:40}] {percent}% ({elapsed} elapsed, eta {eta})",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b.set_message(format!("{} simulated", spec.kind()));
        Some(b)
    };
    let mut progress = |t: f64, planned: f64| {
        if let Some(b) = &bar {
            b.set_position(((t / planned.max(1e-300)) * 1000.0).clamp(0.0, 1000.0) as u64);
        }
    };
    let mut control = RunControl {
        cancel: None,
        progress: Some(&mut progress),
        progress_every: 2000,
    };
    let result = spec.run(a.threads, &mut control)?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    if a.json {
        println!("{}", serde_json::to_string(&result)?);
    } else {
        print_summary(&result);
    }
    Ok(())
}

fn print_summary(r: &SimResult) {
    println!("{} ({})", r.kind, r.manifest.outcome);
    for (k, v) in &r.scalars {
        println!("  {k:<28} {v:.7e}");
    }
    let p = &r.performance;
    println!(
        "  {} particles, {} steps of {:.4e} s ({:.3} x Rayleigh), {:.2} s wall, {:.3e} particle-steps/s",
        p.particles, p.steps, p.time_step_s, r.manifest.time_step_fraction, p.wall_s, p.particle_steps_per_s
    );
}

pub fn run_scenario(a: ScenarioArgs) -> Result<()> {
    match a.command {
        ScenarioCommand::Example { kind } => {
            let Some(s) = ScenarioSpec::example(&kind) else {
                let kinds: Vec<_> = ScenarioSpec::examples().iter().map(|s| s.kind()).collect();
                bail!(
                    "unknown scenario kind `{kind}` (known: {})",
                    kinds.join(", ")
                );
            };
            println!("{}", serde_json::to_string_pretty(&s)?);
        }
        ScenarioCommand::List => {
            for s in ScenarioSpec::examples() {
                println!("{}", s.kind());
            }
        }
    }
    Ok(())
}

#[derive(Debug, Serialize)]
struct BenchReport {
    particles: usize,
    threads: usize,
    steps: u64,
    time_step_s: f64,
    time_step_fraction: f64,
    contacts_per_particle: f64,
    neighbor_pairs_per_particle: f64,
    particle_steps_per_s: f64,
    wall_s: f64,
    neighbor_builds: u64,
    memory_bytes_per_particle: f64,
}

pub fn run_bench(a: BenchArgs) -> Result<()> {
    let BenchCommand::Dem(b) = a.command;
    if b.threads == 0 {
        bail!("--threads: must be at least 1");
    }
    if !(b.dt_fraction.is_finite() && b.dt_fraction > 0.0 && b.dt_fraction <= 1.0) {
        bail!("--dt-fraction: must lie in (0, 1]");
    }
    let text = match &b.data {
        Some(p) => std::fs::read_to_string(p)
            .with_context(|| format!("--data: cannot read {}", p.display()))?,
        None => match b.particles {
            556 => lammps_data::BED_556.to_string(),
            14000 => lammps_data::BED_14000.to_string(),
            n => bail!(
                "--particles: no embedded bed of {n} particles (556 or 14000; or give --data FILE)"
            ),
        },
    };
    let data = lammps_data::parse(&text).map_err(|e| anyhow::anyhow!("--data: {e}"))?;
    if b.data.is_some() && data.atoms.len() != b.particles {
        bail!(
            "--particles: the data file holds {} particles, not {}",
            data.atoms.len(),
            b.particles
        );
    }
    let spec = bed::BedSpec {
        time_step_fraction: b.dt_fraction,
        threads: b.threads,
        keep_velocities: true,
        damping_integration: Default::default(),
    };
    let (mut sim, ts) = bed::build(&data, &spec)?;
    let mut ctl = RunControl::default();
    sim.run(200, 1000, &mut ctl, |_| Flow::Continue);
    let (s0, w0, nb0) = (
        sim.counters.steps,
        sim.counters.wall_s,
        sim.neighbor_builds(),
    );
    sim.run(b.steps, u64::MAX, &mut ctl, |_| Flow::Continue);
    let steps = sim.counters.steps - s0;
    let wall = sim.counters.wall_s - w0;
    let stats = sim.contact_stats();
    let rep = BenchReport {
        particles: sim.particles.len(),
        threads: b.threads,
        steps,
        time_step_s: ts.dt_s,
        time_step_fraction: ts.fraction,
        contacts_per_particle: stats.coordination_number,
        neighbor_pairs_per_particle: stats.neighbor_pairs as f64 / sim.particles.len() as f64,
        particle_steps_per_s: sim.particles.len() as f64 * steps as f64 / wall,
        wall_s: wall,
        neighbor_builds: sim.neighbor_builds() - nb0,
        memory_bytes_per_particle: sim.bytes_per_particle(),
    };
    if b.json {
        println!("{}", serde_json::to_string(&rep)?);
    } else {
        println!(
            "{} particles, {} thread(s), {} steps of {:.3e} s: {:.3e} particle-steps/s ({:.2} contacts/particle, {:.0} B/particle)",
            rep.particles,
            rep.threads,
            rep.steps,
            rep.time_step_s,
            rep.particle_steps_per_s,
            rep.contacts_per_particle,
            rep.memory_bytes_per_particle
        );
    }
    Ok(())
}
