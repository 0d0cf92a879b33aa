//! CLI commands of the statistics half: `design`, `fit`, `optimize`, `compare`.
//! Parsing CSV and printing tables/JSON lives here; the numbers come from `crate::doe`.

use anyhow::Result;
use clap::{Args, Subcommand, ValueEnum};

mod compare;
mod design;
mod fit;
mod optimize;
mod table;

use compare::run_compare;
use design::run_design;
use fit::run_fit;
use optimize::run_optimize;

#[derive(Debug, Subcommand)]
pub enum DoeCommand {
    /// Generate an experimental design (bbd, ccd, factorial).
    Design(Box<DesignArgs>),
    /// Fit a response surface to a CSV of runs and print the ANOVA.
    Fit(Box<FitArgs>),
    /// Numerical optimisation of fitted responses.
    Optimize(Box<OptimizeArgs>),
    /// Stability comparison of two sample sets.
    Compare(Box<CompareArgs>),
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum DesignType {
    /// Box–Behnken (3–7 factors).
    Bbd,
    /// Central composite (see --alpha).
    Ccd,
    /// 3^k full factorial.
    Factorial,
}

#[derive(Debug, Clone, Copy, ValueEnum, PartialEq)]
pub enum Format {
    Csv,
    Json,
}

#[derive(Debug, Args)]
pub struct DesignArgs {
    /// Design type.
    #[arg(value_enum)]
    pub kind: DesignType,
    /// A factor as 'Name[unit]=low:high' (repeat, in letter order A, B, C, …).
    #[arg(long = "factor", required = true)]
    pub factors: Vec<String>,
    /// Number of centre points (default: 5 for bbd, 6 for ccd, 0 extra for factorial).
    #[arg(long)]
    pub center: Option<usize>,
    /// Seed of the randomised run order (implies --randomize).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Randomise the run order (within blocks).
    #[arg(long)]
    pub randomize: bool,
    /// Use the design's published blocks (bbd with 4–7 factors; ccd: factorial/axial blocks).
    #[arg(long)]
    pub blocks: bool,
    /// CCD axial distance: rotatable (circumscribed), face, inscribed, or a number.
    #[arg(long, default_value = "rotatable")]
    pub alpha: String,
    /// Output format.
    #[arg(long, value_enum, default_value = "csv")]
    pub format: Format,
}

#[derive(Debug, Args)]
pub struct FitArgs {
    /// CSV with a header of factor and response names; values in actual units.
    #[arg(long)]
    pub data: String,
    /// The response column.
    #[arg(long)]
    pub response: String,
    /// Factor columns, comma-separated, in letter order (default: every other column
    /// except Std, Run and Block).
    #[arg(long)]
    pub factors: Option<String>,
    /// Model: quadratic, linear, 2fi, mean (or cubic).
    #[arg(long, default_value = "quadratic")]
    pub model: String,
    /// Explicit hierarchical term list instead of --model, e.g. 'A,B,C,AB,B^2'.
    #[arg(long)]
    pub terms: Option<String>,
    /// Backward elimination with this alpha to exit (hierarchy kept).
    #[arg(long)]
    pub reduce: Option<f64>,
    /// Code a factor from LOW:HIGH instead of its min/max in the data: NAME=LOW:HIGH (repeatable).
    #[arg(long = "range")]
    pub ranges: Vec<String>,
    /// Block column (default: a column named Block with two or more values).
    #[arg(long)]
    pub block: Option<String>,
    /// Ignore any Block column.
    #[arg(long)]
    pub no_blocks: bool,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    pub json: bool,
    /// Also print per-run diagnostics in the tables.
    #[arg(long)]
    pub diagnostics: bool,
}

#[derive(Debug, Args)]
pub struct OptimizeArgs {
    /// CSV with a header of factor and response names; values in actual units.
    #[arg(long)]
    pub data: String,
    /// A goal per response: 'NAME=maximize|minimize|target|range|none[,low=L][,high=H][,target=T][,weight=W][,weight_low=W][,weight_high=W][,importance=I]'.
    #[arg(long = "goal", required = true)]
    pub goals: Vec<String>,
    /// Factor columns, comma-separated (default: every column that is not a goal, Std, Run or Block).
    #[arg(long)]
    pub factors: Option<String>,
    /// Model fitted to every response.
    #[arg(long, default_value = "quadratic")]
    pub model: String,
    /// Backward elimination of each response model with this alpha.
    #[arg(long)]
    pub reduce: Option<f64>,
    /// Code a factor from LOW:HIGH: NAME=LOW:HIGH (repeatable).
    #[arg(long = "range")]
    pub ranges: Vec<String>,
    /// Search region: cube (default) or sphere (radius: the farthest design point, for rotatable designs).
    #[arg(long, default_value = "cube")]
    pub region: String,
    /// Number of random starts (on top of the 3^k grid of starts).
    #[arg(long, default_value_t = 50)]
    pub starts: usize,
    /// Seed of the random starts.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Number of ranked solutions to print.
    #[arg(long, default_value_t = 5)]
    pub solutions: usize,
    /// Block column (default: a column named Block with two or more values).
    #[arg(long)]
    pub block: Option<String>,
    /// Ignore any Block column.
    #[arg(long)]
    pub no_blocks: bool,
    /// Confirmation runs at a solution (see --confirm-rank): NAME=v1:v2:... (repeatable).
    #[arg(long = "confirm")]
    pub confirm: Vec<String>,
    /// Which ranked solution the confirmation runs were made at.
    #[arg(long, default_value_t = 1)]
    pub confirm_rank: usize,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// First sample set (the control): CSV column or one number per line.
    #[arg(long)]
    pub a: String,
    /// Second sample set (e.g. the bionic tape).
    #[arg(long)]
    pub b: String,
    /// Column to read in both files (default: the first numeric column).
    #[arg(long)]
    pub column: Option<String>,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    pub json: bool,
}

pub fn run(cmd: DoeCommand) -> Result<()> {
    match cmd {
        DoeCommand::Design(a) => run_design(*a),
        DoeCommand::Fit(a) => run_fit(*a),
        DoeCommand::Optimize(a) => run_optimize(*a),
        DoeCommand::Compare(a) => run_compare(*a),
    }
}
