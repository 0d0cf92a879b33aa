//! CLI commands of the engine: `simulate`, `scenario example`, `bench dem`.

use crate::dem::checkpoint::Checkpoint;
use crate::dem::lammps_data;
use crate::dem::scenarios::{bed, ScenarioSpec, SimResult};
use crate::dem::world::{with_threads, Flow, RunControl};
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
    /// Also write ParaView output into DIR: particle and wall frames
    /// (`particles_NNNNN.vtp`, `walls_NNNNN.vtp`), the collection `remora.pvd`
    /// (open it in ParaView) and `result.json`.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Simulated seconds between frames with --out (plus the first and last state).
    #[arg(long, default_value_t = 0.05, value_name = "S")]
    pub snapshot_every: f64,
    /// Run the spec once per value of one key (a dotted path into the spec,
    /// e.g. `particle_radius_mm=0.6,0.8,1.0,1.2,1.5` or `ribs.strip_depth_mm=10,14,18`);
    /// prints a table (or, with --json, `{"key", "values", "results"}`); with
    /// --out each run writes into DIR/KEY=VALUE.
    #[arg(long, value_name = "KEY=V1,V2,...")]
    pub sweep: Option<String>,
    /// Save the settled bed (the paste placed and settled, before the press,
    /// turn, pull or measurement) to FILE, a binary state that --from-state
    /// continues bit for bit.
    #[arg(long, value_name = "FILE")]
    pub save_state: Option<PathBuf>,
    /// Start from a bed saved with --save-state instead of placing and
    /// settling the paste: the spec may change what acts after the settle
    /// (the turn, the hold, the press, the pull, the materials) but not the
    /// bed itself. With --sweep every run branches from the one bed.
    #[arg(long, value_name = "FILE")]
    pub from_state: Option<PathBuf>,
    /// Run physical inputs outside their documented plausible range
    /// (docs/service.md, "Limits on a job"); without it they are refused with the range.
    #[arg(long)]
    pub allow_extreme: bool,
}

/// Reads a state saved with --save-state.
fn read_state(path: &std::path::Path) -> Result<Checkpoint> {
    let bytes = std::fs::read(path)
        .with_context(|| format!("--from-state: cannot read {}", path.display()))?;
    Checkpoint::from_bytes(&bytes)
        .map_err(|e| anyhow::anyhow!("--from-state: {}: {e}", path.display()))
}

/// Writes a settled bed to `path` (through a temporary file, so a failed
/// write leaves no half state behind).
fn write_state(path: &std::path::Path, cp: &Checkpoint) -> Result<()> {
    let bytes = cp
        .to_bytes()
        .map_err(|e| anyhow::anyhow!("--save-state: {e}"))?;
    let tmp = path.with_extension("partial");
    std::fs::write(&tmp, &bytes)
        .and_then(|_| std::fs::rename(&tmp, path))
        .with_context(|| format!("--save-state: cannot write {}", path.display()))
}

/// The spec text with the files it names by path (an STL surface) read in,
/// relative to the folder of `spec_path` (the library reads no files).
pub(crate) fn inline_files(text: &str, spec_path: &std::path::Path) -> Result<String> {
    let Ok(mut v) = serde_json::from_str::<serde_json::Value>(text.trim_start_matches('\u{feff}'))
    else {
        // not JSON: the parser names what is wrong
        return Ok(text.to_string());
    };
    let base = spec_path.parent().map(PathBuf::from).unwrap_or_default();
    let mut found = false;
    crate::dem::scenarios::surface::inline_stl_files(&mut v, &mut |p| {
        found = true;
        let path = base.join(p);
        std::fs::read(&path).map_err(|e| format!("cannot read {}: {e}", path.display()))
    })
    .map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(if found {
        v.to_string()
    } else {
        text.to_string()
    })
}

/// The specs of `--sweep KEY=V1,V2,...`: each value set at the dotted `key`,
/// every spec validated before anything runs.
fn sweep_specs(
    base: &serde_json::Value,
    arg: &str,
) -> Result<(String, Vec<f64>, Vec<ScenarioSpec>)> {
    let Some((key, list)) = arg.split_once('=') else {
        bail!("--sweep: expected KEY=V1,V2,... (got `{arg}`)");
    };
    let key = key.trim();
    if key.is_empty() || key == "kind" {
        bail!("--sweep: name a spec key to vary (got `{key}`)");
    }
    let mut values = Vec::new();
    for v in list.split(',') {
        let x: f64 = v
            .trim()
            .parse()
            .map_err(|_| anyhow::anyhow!("--sweep: `{}` is not a number", v.trim()))?;
        if !x.is_finite() {
            bail!("--sweep: `{}` is not a finite number", v.trim());
        }
        values.push(x);
    }
    let mut specs = Vec::new();
    for &x in &values {
        let mut v = base.clone();
        crate::study::set_number(&mut v, key, x).map_err(|e| anyhow::anyhow!("--sweep: {e}"))?;
        let spec = ScenarioSpec::from_json(&v.to_string())
            .map_err(|e| anyhow::anyhow!("--sweep {key}={x}: {e}"))?;
        specs.push(spec);
    }
    Ok((key.to_string(), values, specs))
}

/// Most frames `--out` writes (a typo in --snapshot-every cannot fill the disk).
const MAX_FRAMES: usize = 5000;

/// Writes the frames of `simulate --out DIR`.
struct FrameWriter {
    dir: PathBuf,
    frames: Vec<(f64, u32, String)>,
    walls_file: Option<String>,
    walls_pose: Vec<crate::dem::walls::Pose>,
    count: usize,
    error: Option<String>,
}

impl FrameWriter {
    fn frame(&mut self, sim: &crate::dem::world::Simulation) {
        if self.error.is_some() || self.count >= MAX_FRAMES {
            return;
        }
        let k = self.count;
        self.count += 1;
        let name = format!("particles_{k:05}.vtp");
        let mut write = |name: &str, text: String| -> bool {
            match std::fs::write(self.dir.join(name), text) {
                Ok(()) => true,
                Err(e) => {
                    self.error = Some(format!(
                        "--out: cannot write {}: {e}",
                        self.dir.join(name).display()
                    ));
                    false
                }
            }
        };
        if !write(&name, crate::dem::vtk::particles_vtp(sim)) {
            return;
        }
        // walls are written again only when one of them moved
        let poses: Vec<_> = sim.state.walls.iter().map(|w| *w.pose()).collect();
        if self.walls_file.is_none() || poses != self.walls_pose {
            let p = &sim.state.particles;
            let c = p.pos.iter().fold(crate::dem::Vec3::ZERO, |a, &x| a + x)
                * (1.0 / p.len().max(1) as f64);
            let extent = p.pos.iter().map(|&x| (x - c).norm()).fold(0.0, f64::max) + 0.005;
            let wname = format!("walls_{k:05}.vtp");
            if !write(&wname, crate::dem::vtk::walls_vtp(sim, extent)) {
                return;
            }
            self.walls_file = Some(wname);
            self.walls_pose = poses;
        }
        self.frames.push((sim.state.time, 0, name));
        if let Some(w) = &self.walls_file {
            self.frames.push((sim.state.time, 1, w.clone()));
        }
    }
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
    /// Time every scenario's example at a fidelity, beside the 14,000 bed in
    /// the same run: particle-steps/s inside each scenario and as a share of
    /// the bed's rate (small systems pay per-step overhead).
    Scenarios(BenchScenariosArgs),
}

#[derive(Debug, Args)]
pub struct BenchScenariosArgs {
    /// `quick` or `paper` (a paper-fidelity rib_drop runs for many minutes).
    #[arg(long, default_value = "quick")]
    pub fidelity: String,
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Scenario kinds to time (comma-separated; default: every kind).
    #[arg(long, value_delimiter = ',')]
    pub kinds: Vec<String>,
    #[arg(long)]
    pub json: bool,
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
    let text = inline_files(&text, &a.spec)?;
    let spec = ScenarioSpec::from_json(&text)?;
    for d in spec.deprecations() {
        eprintln!("warning: {d}");
    }
    let plausible = |s: &ScenarioSpec| -> Result<()> {
        if !a.allow_extreme {
            crate::dem::scenarios::limits::check_plausible(s)?;
        }
        Ok(())
    };
    plausible(&spec)?;
    if !(a.snapshot_every.is_finite() && a.snapshot_every > 0.0) {
        bail!("--snapshot-every: must be a finite number of seconds > 0");
    }
    if a.sweep.is_some() && a.save_state.is_some() {
        bail!("--save-state: saves one run's bed; run it once without --sweep, then --from-state it with --sweep");
    }
    let from_state = a.from_state.as_deref().map(read_state).transpose()?;
    let from_state = from_state.as_ref();
    let Some(sweep) = &a.sweep else {
        let result = run_one(&spec, &a, a.out.clone(), from_state)?;
        if a.json {
            println!("{}", serde_json::to_string(&result)?);
        } else {
            print_summary(&result);
        }
        return Ok(());
    };
    // the spec as written, with its defaults filled in, is what the sweep varies
    let base = serde_json::to_value(&spec)?;
    let (key, values, specs) = sweep_specs(&base, sweep)?;
    for (x, s) in values.iter().zip(&specs) {
        plausible(s).map_err(|e| anyhow::anyhow!("--sweep {key}={x}: {e}"))?;
    }
    let mut results = Vec::new();
    for (x, s) in values.iter().zip(&specs) {
        if !a.json {
            eprintln!("{key} = {x}");
        }
        let out = a.out.as_ref().map(|d| d.join(format!("{key}={x}")));
        results.push(run_one(s, &a, out, from_state)?);
    }
    if a.json {
        println!(
            "{}",
            serde_json::to_string(&serde_json::json!({
                "key": key,
                "values": values,
                "results": results,
            }))?
        );
    } else {
        print_sweep(&key, &values, &results);
    }
    Ok(())
}

/// The scalars of a sweep, one column per value.
fn print_sweep(key: &str, values: &[f64], results: &[SimResult]) {
    let mut names: Vec<&String> = results.iter().flat_map(|r| r.scalars.keys()).collect();
    names.sort();
    names.dedup();
    let w = names
        .iter()
        .map(|n| n.len())
        .max()
        .unwrap_or(0)
        .max(key.len());
    print!("{key:<w$}");
    for v in values {
        print!(" {v:>14}");
    }
    println!();
    for n in names {
        print!("{n:<w$}");
        for r in results {
            match r.scalars.get(n) {
                Some(x) => print!(" {x:>14.7e}"),
                None => print!(" {:>14}", "-"),
            }
        }
        println!();
    }
    print!("{:<w$}", "wall_s");
    for r in results {
        print!(" {:>14.2}", r.performance.wall_s);
    }
    println!();
}

/// Runs one spec with the progress bar and, with `out`, the ParaView frames.
fn run_one(
    spec: &ScenarioSpec,
    a: &SimulateArgs,
    out: Option<PathBuf>,
    from_state: Option<&Checkpoint>,
) -> Result<SimResult> {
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
    let mut frames = match &out {
        Some(dir) => {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("--out: cannot create {}", dir.display()))?;
            Some(FrameWriter {
                dir: dir.clone(),
                frames: Vec::new(),
                walls_file: None,
                walls_pose: Vec::new(),
                count: 0,
                error: None,
            })
        }
        None => None,
    };
    let mut snap = |sim: &crate::dem::world::Simulation| {
        if let Some(w) = frames.as_mut() {
            w.frame(sim);
        }
    };
    let mut saved: Option<Result<()>> = None;
    let mut on_settled = |cp: &Checkpoint| {
        if let Some(path) = &a.save_state {
            saved = Some(write_state(path, cp));
        }
    };
    let mut control = RunControl {
        cancel: None,
        progress: Some(&mut progress),
        progress_every: 2000,
        snapshot: if out.is_some() { Some(&mut snap) } else { None },
        snapshot_every_s: a.snapshot_every,
        from_state,
        on_settled: a.save_state.as_ref().map(|_| &mut on_settled as _),
        ..Default::default()
    };
    let result = spec.run(a.threads, &mut control);
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let result = result?;
    if let Some(path) = &a.save_state {
        match saved {
            Some(r) => r?,
            None => bail!(
                "--save-state: the run ended before its bed settled (outcome {}); nothing saved to {}",
                result.manifest.outcome,
                path.display()
            ),
        }
        if !a.json {
            eprintln!("saved the settled bed to {}", path.display());
        }
    }
    if let (Some(dir), Some(w)) = (&out, frames.take()) {
        if let Some(e) = w.error {
            bail!(e);
        }
        std::fs::write(dir.join("remora.pvd"), crate::dem::vtk::pvd(&w.frames))
            .with_context(|| format!("--out: cannot write {}", dir.display()))?;
        std::fs::write(
            dir.join("result.json"),
            serde_json::to_string_pretty(&result)?,
        )
        .with_context(|| format!("--out: cannot write {}", dir.display()))?;
        if w.count >= MAX_FRAMES {
            eprintln!("warning: --out kept the first {MAX_FRAMES} frames; raise --snapshot-every");
        }
        if !a.json {
            eprintln!(
                "wrote {} frames to {} (open remora.pvd in ParaView)",
                w.count,
                dir.display()
            );
        }
    }
    Ok(result)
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
    let b = match a.command {
        BenchCommand::Dem(b) => b,
        BenchCommand::Scenarios(b) => return run_bench_scenarios(b),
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
        let r = spec.run(b.threads, &mut RunControl::default())?;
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
    Ok(())
}
