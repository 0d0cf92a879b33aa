//! CLI commands of the engine: `simulate`, `scenario example`, `bench dem`.

use clap::Args;

#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Scenario spec (JSON).
    pub spec: std::path::PathBuf,
}
#[derive(Debug, Args)]
pub struct ScenarioArgs {}
#[derive(Debug, Args)]
pub struct BenchArgs {}

pub fn run_simulate(_a: SimulateArgs) -> anyhow::Result<()> {
    anyhow::bail!("simulate: not implemented yet")
}
pub fn run_scenario(_a: ScenarioArgs) -> anyhow::Result<()> {
    anyhow::bail!("scenario: not implemented yet")
}
pub fn run_bench(_a: BenchArgs) -> anyhow::Result<()> {
    anyhow::bail!("bench: not implemented yet")
}
