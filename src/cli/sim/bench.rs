//! `remora bench`: the engine's timing on a bed of a given size, and each
//! scenario's timing at its preset fidelity.

use super::{BenchArgs, BenchCommand, BenchScenariosArgs};
use crate::dem::lammps_data;
use crate::dem::scenarios::{bed, ScenarioSpec};
use crate::dem::world::{with_threads, Flow, RunControl};
use anyhow::{bail, Context, Result};
use serde::Serialize;
use std::path::PathBuf;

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
    let b = match a.command {
        BenchCommand::Dem(b) => b,
        BenchCommand::Scenarios(b) => return run_bench_scenarios(b),
        BenchCommand::Diagnose(b) => return crate::cli::diagnose::run_bench(b),
    };
    if b.threads == 0 {
        bail!("--threads: must be at least 1");
    }
    if !(b.dt_fraction.is_finite() && b.dt_fraction > 0.0 && b.dt_fraction <= 1.0) {
        bail!("--dt-fraction: must lie in (0, 1]");
    }
    let text = match &b.data {
        Some(p) => std::fs::read_to_string(p)
            .with_context(|| format!("--data: cannot read {}", p.display()))?,
        None => bench_bed_text(b.particles)?,
    };
    let data = lammps_data::parse(&text).map_err(|e| anyhow::anyhow!("--data: {e}"))?;
    if b.data.is_some() && data.atoms.len() != b.particles {
        bail!(
            "--particles: the data file holds {} particles, not {}",
            data.atoms.len(),
            b.particles
        );
    }
    let rep = bench_bed(&data, b.threads, b.steps, b.dt_fraction)?;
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

/// The text of the LAMMPS bed of `particles` particles: embedded with the
/// `bench-beds` feature, else read from `$REMORA_BENCH_DATA` or the
/// checkout's `benches/data` (the Docker image sets the former).
fn bench_bed_text(particles: usize) -> Result<String> {
    let Some(&(_, name)) = lammps_data::BEDS.iter().find(|(n, _)| *n == particles) else {
        bail!("--particles: no LAMMPS bed of {particles} particles (556 or 14000; or give --data FILE)")
    };
    #[cfg(feature = "bench-beds")]
    {
        let _ = name;
        Ok(match particles {
            556 => include_str!("../../benches/data/bed556.data"),
            _ => include_str!("../../benches/data/bed14000_L60.data"),
        }
        .to_string())
    }
    #[cfg(not(feature = "bench-beds"))]
    {
        let dir = std::env::var_os("REMORA_BENCH_DATA")
            .map(PathBuf::from)
            .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/benches/data")));
        let path = dir.join(name);
        std::fs::read_to_string(&path).with_context(|| {
            format!(
                "--particles {particles}: cannot read the bed {} (set REMORA_BENCH_DATA to the folder holding {name}, build with --features bench-beds, or give --data FILE)",
                path.display()
            )
        })
    }
}

/// Times `steps` steps (after 200 warm-up steps) of a resting bed on a pool
/// of `threads` workers.
fn bench_bed(
    data: &lammps_data::DataFile,
    threads: usize,
    steps: u64,
    dt_fraction: f64,
) -> Result<BenchReport> {
    let spec = bed::BedSpec {
        time_step_fraction: dt_fraction,
        keep_velocities: true,
        damping_integration: Default::default(),
    };
    // the whole bench on a pool of `threads` workers
    let (sim, ts, s0, w0, nb0) = with_threads(threads, || -> Result<_> {
        let (mut sim, ts) = bed::build(data, &spec)?;
        let mut ctl = RunControl::default();
        sim.run(200, 1000, &mut ctl, |_| Flow::Continue);
        let (s0, w0, nb0) = (
            sim.state.counters.steps,
            sim.state.counters.wall_s,
            sim.neighbor_builds(),
        );
        sim.run(steps, u64::MAX, &mut ctl, |_| Flow::Continue);
        Ok((sim, ts, s0, w0, nb0))
    })??;
    let steps = sim.state.counters.steps - s0;
    let wall = sim.state.counters.wall_s - w0;
    let stats = sim.contact_stats();
    let rep = BenchReport {
        particles: sim.state.particles.len(),
        threads,
        steps,
        time_step_s: ts.dt_s,
        time_step_fraction: ts.fraction,
        contacts_per_particle: stats.coordination_number,
        neighbor_pairs_per_particle: stats.neighbor_pairs as f64 / sim.state.particles.len() as f64,
        particle_steps_per_s: sim.state.particles.len() as f64 * steps as f64 / wall,
        wall_s: wall,
        neighbor_builds: sim.neighbor_builds() - nb0,
        memory_bytes_per_particle: sim.bytes_per_particle(),
    };
    Ok(rep)
}

/// One scenario's figures in `remora bench scenarios`.
#[derive(Debug, Serialize)]
struct ScenarioBench {
    kind: String,
    particles: usize,
    steps: u64,
    simulated_s: f64,
    wall_s: f64,
    particle_steps_per_s: f64,
    /// The scenario's rate over the 14,000 bed's, same threads, same run.
    share_of_bed_rate: f64,
    /// Per protocol phase: steps, particle-steps, wall time.
    phases: Vec<crate::dem::world::PhaseTime>,
    /// Wall time per part of the step (the run is profiled).
    step_parts_s: Option<crate::dem::world::StepParts>,
}

fn run_bench_scenarios(b: BenchScenariosArgs) -> Result<()> {
    if b.threads == 0 {
        bail!("--threads: must be at least 1");
    }
    let fidelity = match b.fidelity.as_str() {
        "quick" | "paper" => b.fidelity.clone(),
        other => bail!("--fidelity: `quick` or `paper` (got `{other}`)"),
    };
    let mut specs = Vec::new();
    for ex in ScenarioSpec::examples() {
        if !b.kinds.is_empty() && !b.kinds.iter().any(|k| k == ex.kind()) {
            continue;
        }
        let mut v = serde_json::to_value(&ex)?;
        v["fidelity"] = fidelity.clone().into();
        specs.push(serde_json::from_value::<ScenarioSpec>(v)?);
    }
    if let Some(k) = b.kinds.iter().find(|k| ScenarioSpec::example(k).is_none()) {
        bail!("--kinds: no scenario kind `{k}`");
    }
    let data = lammps_data::parse(&bench_bed_text(14000)?).map_err(|e| anyhow::anyhow!("{e}"))?;
    let bed = bench_bed(&data, b.threads, 1000, 0.05)?;
    let mut rows = Vec::new();
    for spec in &specs {
        if !b.json {
            eprintln!("{} ({fidelity}) ...", spec.kind());
        }
        let mut control = RunControl {
            profile_steps: true,
            ..RunControl::default()
        };
        let r = spec.run(b.threads, &mut control)?;
        let p = &r.performance;
        rows.push(ScenarioBench {
            kind: spec.kind().to_string(),
            particles: p.particles,
            steps: p.steps,
            simulated_s: r
                .scalars
                .get("simulated_s")
                .copied()
                .unwrap_or(p.steps as f64 * p.time_step_s),
            wall_s: p.wall_s,
            particle_steps_per_s: p.particle_steps_per_s,
            share_of_bed_rate: p.particle_steps_per_s / bed.particle_steps_per_s,
            phases: p.phases.clone(),
            step_parts_s: p.step_parts_s,
        });
    }
    if b.json {
        println!(
            "{}",
            serde_json::to_string(
                &serde_json::json!({"fidelity": fidelity, "threads": b.threads, "bed": bed, "scenarios": rows})
            )?
        );
        return Ok(());
    }
    println!(
        "{} thread(s), {fidelity} fidelity; the 14,000 bed: {:.3e} particle-steps/s",
        b.threads, bed.particle_steps_per_s
    );
    println!(
        "{:<13} {:>9} {:>10} {:>11} {:>9} {:>16} {:>8}",
        "scenario", "particles", "steps", "simulated s", "wall s", "particle-steps/s", "of bed"
    );
    for r in &rows {
        println!(
            "{:<13} {:>9} {:>10} {:>11.3} {:>9.2} {:>16.3e} {:>7.0}%",
            r.kind,
            r.particles,
            r.steps,
            r.simulated_s,
            r.wall_s,
            r.particle_steps_per_s,
            100.0 * r.share_of_bed_rate
        );
    }
    println!("\nper phase");
    println!(
        "{:<13} {:<9} {:>10} {:>9} {:>16} {:>8}",
        "scenario", "phase", "steps", "wall s", "particle-steps/s", "of bed"
    );
    for r in &rows {
        for ph in &r.phases {
            let rate = ph.particle_steps_per_s();
            println!(
                "{:<13} {:<9} {:>10} {:>9.2} {:>16.3e} {:>7.0}%",
                r.kind,
                ph.phase,
                ph.steps,
                ph.wall_s,
                rate,
                100.0 * rate / bed.particle_steps_per_s
            );
        }
    }
    println!("\nper part of the step (share of the run's wall time; other: observers, removals, the factory, snapshots)");
    println!(
        "{:<13} {:>10} {:>7} {:>7} {:>7} {:>10} {:>7}",
        "scenario", "neighbour", "pairs", "walls", "sum", "integrate", "other"
    );
    for r in &rows {
        let Some(s) = r.step_parts_s else { continue };
        let w = r.wall_s.max(1e-12);
        let pc = |x: f64| format!("{:.1}%", 100.0 * x / w);
        println!(
            "{:<13} {:>10} {:>7} {:>7} {:>7} {:>10} {:>7}",
            r.kind,
            pc(s.neighbor_s),
            pc(s.pairs_s),
            pc(s.walls_s),
            pc(s.sum_s),
            pc(s.integrate_s),
            pc((r.wall_s - s.total_s()).max(0.0))
        );
    }
    Ok(())
}
