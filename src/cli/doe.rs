//! CLI commands of the statistics half: `design`, `fit`, `optimize`, `compare`.

use clap::{Args, Subcommand};

#[derive(Debug, Subcommand)]
pub enum DoeCommand {
    /// Generate an experimental design (bbd, ccd, factorial).
    Design(DesignArgs),
    /// Fit a response surface to a CSV of runs and print the ANOVA.
    Fit(FitArgs),
    /// Numerical optimisation of fitted responses.
    Optimize(OptimizeArgs),
    /// Stability comparison of two sample sets.
    Compare(CompareArgs),
}

#[derive(Debug, Args)]
pub struct DesignArgs {}
#[derive(Debug, Args)]
pub struct FitArgs {}
#[derive(Debug, Args)]
pub struct OptimizeArgs {}
#[derive(Debug, Args)]
pub struct CompareArgs {}

pub fn run(cmd: DoeCommand) -> anyhow::Result<()> {
    anyhow::bail!("{cmd:?}: not implemented yet")
}
