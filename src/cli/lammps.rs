//! `remora export lammps SPEC.json DIR` and `remora import lammps DIR`: a
//! scenario as a LAMMPS deck for a run too big for this machine, and that
//! run read back as the scenario's result.

use crate::dem::lammps_deck::{
    self, DUMP_FILE, FORMAT, LOG_FILE, MANIFEST_FILE, PRESS_FILE, PULL_FILE,
};
use crate::dem::scenarios::ScenarioSpec;
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct ExportArgs {
    #[command(subcommand)]
    pub command: ExportCommand,
}

#[derive(Debug, Subcommand)]
pub enum ExportCommand {
    /// Write a LAMMPS input deck (`in.remora`, `particles.data`,
    /// `remora-export.json`) with the spec's physics, geometry and protocol;
    /// run it with `lmp -in in.remora` (or `mpirun -np P lmp -in in.remora`)
    /// in DIR, then `remora import lammps DIR`. What the deck cannot express
    /// is refused, naming the field.
    Lammps(ExportLammpsArgs),
}

#[derive(Debug, Args)]
pub struct ExportLammpsArgs {
    /// Scenario spec (JSON), as `remora simulate` takes it.
    pub spec: PathBuf,
    /// Folder to write the deck into (created; files already there are replaced).
    pub dir: PathBuf,
    /// Export physical inputs outside their documented plausible range.
    #[arg(long)]
    pub allow_extreme: bool,
    /// Print the export's manifest as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct ImportArgs {
    #[command(subcommand)]
    pub command: ImportCommand,
}

#[derive(Debug, Subcommand)]
pub enum ImportCommand {
    /// Read a finished run of an exported deck (DIR's `final.dump` and
    /// `log.lammps`) into the scenario's result, measured by Remora's own code.
    Lammps(ImportLammpsArgs),
}

#[derive(Debug, Args)]
pub struct ImportLammpsArgs {
    /// The folder `remora export lammps` wrote and LAMMPS ran in.
    pub dir: PathBuf,
    /// The LAMMPS log (default: DIR/log.lammps).
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Print the result as one JSON object (the same as `remora simulate --json`).
    #[arg(long)]
    pub json: bool,
}

fn read(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))
}

pub fn run_export(a: ExportArgs) -> Result<()> {
    let ExportCommand::Lammps(a) = a.command;
    let text = read(&a.spec)?;
    let text = super::sim::inline_files(&text, &a.spec)?;
    let spec = ScenarioSpec::from_json(&text)?;
    if !a.allow_extreme {
        crate::dem::scenarios::limits::check_plausible(&spec)?;
    }
    let case = spec.export_case()?;
    let deck = lammps_deck::write_deck(&case)?;
    std::fs::create_dir_all(&a.dir)
        .with_context(|| format!("cannot create {}", a.dir.display()))?;
    let manifest = serde_json::json!({
        "format": FORMAT,
        "kind": case.kind,
        "spec": serde_json::to_value(&spec)?,
        "written_by": crate::dem::ENGINE_VERSION,
        "atoms": deck.atoms,
        "layer_atoms": deck.layer_atoms,
        "time_step_s": deck.time_step_s,
        "steps": deck.steps,
        "simulated_s": case.protocol.duration_s(),
        "protocol": case.protocol,
        "approximations": deck.approximations,
        "differences": deck.differences,
        "files": deck.files.iter().map(|(n, _)| n).collect::<Vec<_>>(),
        "run": "lmp -in in.remora (or mpirun -np P lmp -in in.remora), then remora import lammps DIR",
    });
    let mut files = deck.files.clone();
    files.push((
        MANIFEST_FILE.into(),
        serde_json::to_string_pretty(&manifest)? + "\n",
    ));
    // a run of an earlier deck must not be read back as this one's
    for stale in [DUMP_FILE, LOG_FILE, PRESS_FILE, PULL_FILE] {
        let path = a.dir.join(stale);
        if path.exists() {
            std::fs::remove_file(&path)
                .with_context(|| format!("cannot remove the earlier run's {}", path.display()))?;
        }
    }
    for (name, body) in &files {
        let path = a.dir.join(name);
        std::fs::write(&path, body).with_context(|| format!("cannot write {}", path.display()))?;
    }
    if a.json {
        println!("{}", serde_json::to_string(&manifest)?);
    } else {
        let layer = if deck.layer_atoms > 0 {
            format!(" and {} frozen wall spheres", deck.layer_atoms)
        } else {
            String::new()
        };
        println!(
            "wrote {} ({} particles{layer}, {} steps of {:.4e} s, {} s simulated)",
            a.dir.display(),
            deck.atoms,
            deck.steps,
            deck.time_step_s,
            case.protocol.duration_s()
        );
        for x in deck.approximations.iter().chain(&deck.differences) {
            println!("  differs from Remora: {x}");
        }
        println!(
            "run: cd {} && lmp -in in.remora   (or mpirun -np P lmp -in in.remora); then remora import lammps {}",
            a.dir.display(),
            a.dir.display()
        );
    }
    Ok(())
}

pub fn run_import(a: ImportArgs) -> Result<()> {
    let ImportCommand::Lammps(a) = a.command;
    let manifest: serde_json::Value = serde_json::from_str(&read(&a.dir.join(MANIFEST_FILE))?)
        .with_context(|| format!("{}: not JSON", MANIFEST_FILE))?;
    if manifest["format"] != FORMAT {
        bail!(
            "{}: format is {}, expected \"{FORMAT}\" (write the folder with remora export lammps)",
            MANIFEST_FILE,
            manifest["format"]
        );
    }
    let spec = ScenarioSpec::from_json(&manifest["spec"].to_string())
        .map_err(|e| anyhow::anyhow!("{MANIFEST_FILE}: spec: {e}"))?;
    let case = spec.export_case()?;
    if manifest["atoms"].as_u64() != Some(case.sim.state.particles.len() as u64) {
        bail!(
            "{MANIFEST_FILE}: {} atoms, but this build places {} for its spec (exported by {}); export again",
            manifest["atoms"],
            case.sim.state.particles.len(),
            manifest["written_by"]
        );
    }
    use crate::dem::scenarios::ExportProtocol;
    let log_path = a.log.clone().unwrap_or_else(|| a.dir.join(LOG_FILE));
    let (run, engine) = if let ExportProtocol::Pull { .. } = &case.protocol {
        // the bodies move as prescribed: the trace is the result
        let (mut run, engine) = lammps_deck::imported_log(&read(&log_path)?)?;
        (run.trace, run.trace_cut) = lammps_deck::parse_pull(&read(&a.dir.join(PULL_FILE))?)?;
        (run, engine)
    } else {
        let dump = read(&a.dir.join(DUMP_FILE)).map_err(|e| {
            e.context(format!(
                "{DUMP_FILE} is written at the end of the LAMMPS run (run lmp -in in.remora in {})",
                a.dir.display()
            ))
        })?;
        let (mut run, engine) = lammps_deck::imported_run(&dump, &read(&log_path)?)?;
        if let ExportProtocol::TurnHold { press: Some(_), .. } = &case.protocol {
            let text = read(&a.dir.join(PRESS_FILE))?;
            run.press_force_n = Some(lammps_deck::parse_press(&text)?);
        }
        (run, engine)
    };
    let result = spec.import_result(case, &run, &engine)?;
    if a.json {
        println!("{}", serde_json::to_string(&result)?);
    } else {
        println!("{} computed by {engine}", result.kind);
        for (k, v) in &result.scalars {
            println!("  {k}: {v}");
        }
    }
    Ok(())
}
