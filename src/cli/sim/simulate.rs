//! `remora simulate`: one run or a sweep of a scenario spec, its saved state,
//! its frames and the summary it prints.

use super::{inline_files, SimulateArgs};
use crate::dem::checkpoint::Checkpoint;
use crate::dem::scenarios::{ScenarioSpec, SimResult};
use crate::dem::world::RunControl;
use anyhow::{bail, Context, Result};
use std::path::PathBuf;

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
        // a pair name's `/` would make a folder: write it as `-`
        let folder = format!("{key}={x}").replace('/', "-");
        let out = a.out.as_ref().map(|d| d.join(&folder));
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
