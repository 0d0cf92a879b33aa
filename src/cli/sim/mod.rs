//! CLI commands of the engine: `simulate`, `scenario example`, `bench dem`.

use crate::dem::scenarios::ScenarioSpec;
use anyhow::{bail, Result};
use clap::{Args, Subcommand};
use std::path::PathBuf;

mod bench;
mod simulate;

pub use bench::run_bench;
pub use simulate::run_simulate;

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
    /// e.g. `particle_radius_mm=0.6,0.8,1.0,1.2,1.5` or `ribs.strip_depth_mm=10,14,18`,
    /// or a material parameter: `pair.polymer/galvanized_steel.jkr_surface_energy_j_m2=2,4`,
    /// `material.polymer.shear_modulus_pa=1e6,2e6`);
    /// prints a table (or, with --json, `{"key", "values", "results"}`); with
    /// --out each run writes into DIR/KEY=VALUE (a `/` in KEY written as `-`).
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
    /// Run `remora diagnose` on every case of a concealed-effect suite
    /// (`remora-synth suite --out SUITE` makes one; `remora-synth score`
    /// scores the results against its answer key, which this never reads).
    Diagnose(crate::cli::diagnose::BenchDiagnoseArgs),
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
