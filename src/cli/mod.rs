//! Command-line front end: argument parsing (clap), reading and writing files,
//! progress display. The pure libraries (`dem`, `doe`) are called from here.

pub mod calibrate;
pub mod diagnose;
pub mod doe;
pub mod flows;
pub mod geometry;
pub mod lammps;
pub mod recordings;
pub mod serve;
pub mod sim;
pub mod study;
pub mod worker;

use clap::{Parser, Subcommand};

/// Remora: DEM experiments for coating pastes and the best bionic rib structure.
#[derive(Debug, Parser)]
#[command(name = "remora", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run one DEM scenario from a JSON spec.
    Simulate(sim::SimulateArgs),
    /// Scenario helpers (`remora scenario example KIND`).
    Scenario(sim::ScenarioArgs),
    /// Benchmarks (`remora bench dem ...`).
    Bench(sim::BenchArgs),
    /// Geometry: the ribbed tape as STL, STL inspection.
    Geometry(geometry::GeometryArgs),
    #[command(flatten)]
    Doe(doe::DoeCommand),
    /// The HTTP study service (REST API, job queue; SQLite, or PostgreSQL shared
    /// with `remora worker` processes).
    Serve(serve::ServeArgs),
    /// A worker process: runs queued jobs from a shared database (`remora
    /// worker --db postgres://... [--jobs N] [--threads N]`), on any host.
    Worker(worker::WorkerArgs),
    /// Studies offline (`remora study run FILE.json`, `remora study resume DB`).
    Study(study::StudyArgs),
    /// Lab recordings (`remora recordings check FILE...`): read and validate
    /// `remora.recording/1` JSON and CSV series.
    Recordings(recordings::RecordingsArgs),
    /// Calibrate named parameters against recordings, with 90 % intervals
    /// (`remora calibrate --recordings FILE... --free NAME=LOW:HIGH`, or a
    /// flow of the paper: `remora calibrate adhesion --recordings ...`).
    Calibrate(calibrate::CalibrateArgs),
    /// The discrepancy engine: where drip or rib recordings depart from the
    /// base model, which left-out physics explains it (or that none does),
    /// and the fit with it (`remora diagnose --recordings FILE... --json`).
    Diagnose(diagnose::DiagnoseArgs),
    /// A scenario for another engine: `remora export lammps SPEC.json DIR`
    /// writes a LAMMPS input deck for a run too big for one machine.
    Export(lammps::ExportArgs),
    /// A run of an exported deck read back as the scenario's result:
    /// `remora import lammps DIR [--json]`.
    Import(lammps::ImportArgs),
}

/// Parses the command line, runs the command and returns the process exit code.
/// Errors are printed as one line on stderr.
pub fn main_entry() -> i32 {
    let cli = Cli::parse();
    if !matches!(cli.command, Command::Serve(_) | Command::Worker(_)) {
        default_sigpipe();
    }
    init_tracing();
    let result = match cli.command {
        Command::Simulate(a) => sim::run_simulate(a),
        Command::Scenario(a) => sim::run_scenario(a),
        Command::Bench(a) => sim::run_bench(a),
        Command::Geometry(a) => geometry::run(a),
        Command::Doe(c) => doe::run(c),
        Command::Serve(a) => serve::run_serve(a),
        Command::Worker(a) => worker::run_worker(a),
        Command::Study(a) => study::run(a),
        Command::Recordings(a) => recordings::run(a),
        Command::Calibrate(a) => calibrate::run(a),
        Command::Diagnose(a) => diagnose::run(a),
        Command::Export(a) => lammps::run_export(a),
        Command::Import(a) => lammps::run_import(a),
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            // One line: the chain of causes joined, so scripts can grep it.
            let msg = format!("{e:#}").replace('\n', " ");
            eprintln!("error: {msg}");
            e.downcast_ref::<Exit>().map_or(1, |x| x.code)
        }
    }
}

/// An error that ends the process with its own exit code (`remora study`
/// names the step that failed by it).
#[derive(Debug)]
pub struct Exit {
    pub code: i32,
    /// The step that failed (`runs`, `analysis`, `optimum`, `confirmation`).
    pub step: &'static str,
    pub message: String,
}

impl std::fmt::Display for Exit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.step, self.message)
    }
}

impl std::error::Error for Exit {}

/// A closed pipe ends a command quietly, as it does other Unix tools
/// (`remora scenario example pulloff | head -5`), instead of a panic in
/// `println!`. Not for `serve`, which must outlive its clients' sockets.
fn default_sigpipe() {
    #[cfg(unix)]
    // SAFETY: resetting a signal's disposition before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn init_tracing() {
    use tracing_subscriber::EnvFilter;
    let filter = EnvFilter::try_from_env("REMORA_LOG").unwrap_or_else(|_| EnvFilter::new("warn"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
}
