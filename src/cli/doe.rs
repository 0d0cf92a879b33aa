//! CLI commands of the statistics half: `design`, `fit`, `optimize`, `compare`.
//! Parsing CSV and printing tables/JSON lives here; the numbers come from `crate::doe`.

use crate::doe::optimize::{self, Goal, OptimizeOptions, Region, ResponseGoal};
use crate::doe::{self, compare, design, AnalysisOptions, Factor, ModelSpec, Observations};
use crate::report::fit::{num, pfmt, render_analysis};
use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, Subcommand, ValueEnum};
use std::collections::HashMap;
use std::fmt::Write as _;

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

// ---------------------------------------------------------------- design

fn run_design(a: DesignArgs) -> Result<()> {
    let factors: Vec<Factor> = a
        .factors
        .iter()
        .map(|s| Factor::parse(s))
        .collect::<Result<_, _>>()?;
    let mut d = match a.kind {
        DesignType::Bbd => design::box_behnken(&factors, a.center.unwrap_or(5), a.blocks)?,
        DesignType::Ccd => {
            let (variant, alpha) = match a.alpha.trim().to_ascii_lowercase().as_str() {
                "rotatable" | "circumscribed" | "ccc" => (design::CcdVariant::Circumscribed, None),
                "face" | "face-centred" | "face-centered" | "ccf" => {
                    (design::CcdVariant::FaceCentred, None)
                }
                "inscribed" | "cci" => (design::CcdVariant::Inscribed, None),
                other => {
                    let v: f64 = other.parse().map_err(|_| {
                        anyhow!(
                            "--alpha '{other}': expected rotatable, face, inscribed or a number"
                        )
                    })?;
                    (design::CcdVariant::Circumscribed, Some(v))
                }
            };
            design::central_composite(&factors, variant, alpha, a.center.unwrap_or(6), a.blocks)?
        }
        DesignType::Factorial => {
            if a.blocks {
                bail!("--blocks is not available for the 3^k factorial");
            }
            design::three_level_factorial(&factors, a.center.unwrap_or(0))?
        }
    };
    if a.randomize || a.seed.is_some() {
        let seed = a.seed.unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_nanos() as u64)
                .unwrap_or(0)
        });
        d.randomize(seed);
        if a.format == Format::Csv {
            eprintln!("randomised run order with seed {seed}");
        }
    }
    match a.format {
        Format::Json => println!("{}", serde_json::to_string_pretty(&d)?),
        Format::Csv => print!("{}", design_csv(&d)?),
    }
    Ok(())
}

fn design_csv(d: &doe::Design) -> Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut head = vec!["Std".to_string(), "Run".to_string(), "Block".to_string()];
    head.extend(d.factors.iter().map(|f| f.name.clone()));
    w.write_record(&head)?;
    for r in d.runs_in_run_order() {
        let mut rec = vec![
            r.std_order.to_string(),
            r.run_order.to_string(),
            r.block.to_string(),
        ];
        rec.extend(r.actual.iter().map(|v| fmt_level(*v)));
        w.write_record(&rec)?;
    }
    Ok(String::from_utf8(
        w.into_inner().map_err(|e| anyhow!("{e}"))?,
    )?)
}

fn fmt_level(v: f64) -> String {
    let r = (v * 1e9).round() / 1e9;
    format!("{r}")
}

// ---------------------------------------------------------------- CSV input

/// A CSV file read as text, with the line number of each record.
struct Table {
    path: String,
    headers: Vec<String>,
    rows: Vec<(u64, Vec<String>)>,
}

impl Table {
    fn read(path: &str) -> Result<Table> {
        let mut r = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .flexible(true)
            .from_path(path)
            .with_context(|| format!("cannot read {path}"))?;
        let headers: Vec<String> = r
            .headers()
            .with_context(|| format!("{path}: cannot read the header"))?
            .iter()
            .map(|s| s.trim().to_string())
            .collect();
        for (i, h) in headers.iter().enumerate() {
            if let Some(j) = headers[..i].iter().position(|o| o == h) {
                bail!(
                    "{path}: column '{h}' appears twice in the header (columns {} and {}): name each column once",
                    j + 1,
                    i + 1
                );
            }
        }
        let mut rows = Vec::new();
        for rec in r.records() {
            let rec = rec.with_context(|| format!("{path}: malformed CSV"))?;
            let line = rec.position().map_or(0, |p| p.line());
            if rec.iter().all(|c| c.trim().is_empty()) {
                continue;
            }
            if rec.len() != headers.len() {
                bail!(
                    "{path} line {line}: {} cells, but the header has {} columns",
                    rec.len(),
                    headers.len()
                );
            }
            rows.push((line, rec.iter().map(|s| s.trim().to_string()).collect()));
        }
        Ok(Table {
            path: path.to_string(),
            headers,
            rows,
        })
    }

    fn column(&self, name: &str) -> Result<usize> {
        let name = name.trim();
        self.headers.iter().position(|h| h == name).ok_or_else(|| {
            anyhow!(
                "{}: column '{name}' not found (columns: {})",
                self.path,
                self.headers.join(", ")
            )
        })
    }

    /// The value of column `c` on row `i`; `None` when the cell is empty.
    fn number(&self, i: usize, c: usize) -> Result<Option<f64>> {
        let (line, rec) = &self.rows[i];
        let cell = rec.get(c).map(|s| s.as_str()).unwrap_or("");
        if cell.is_empty() {
            return Ok(None);
        }
        cell.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .map(Some)
            .ok_or_else(|| {
                anyhow!(
                    "{} line {line}, column '{}': '{cell}' is not a number",
                    self.path,
                    self.headers[c]
                )
            })
    }
}

fn is_bookkeeping(h: &str) -> bool {
    ["std", "run", "block"].contains(&h.to_ascii_lowercase().as_str())
}

fn parse_ranges(ranges: &[String]) -> Result<HashMap<String, (f64, f64)>> {
    let mut m = HashMap::new();
    for r in ranges {
        let (name, lh) = r
            .rsplit_once('=')
            .ok_or_else(|| anyhow!("--range '{r}': expected NAME=LOW:HIGH"))?;
        let (lo, hi) = lh
            .split_once(':')
            .ok_or_else(|| anyhow!("--range '{r}': expected NAME=LOW:HIGH"))?;
        let lo: f64 = lo
            .trim()
            .parse()
            .map_err(|_| anyhow!("--range '{r}': LOW is not a number"))?;
        let hi: f64 = hi
            .trim()
            .parse()
            .map_err(|_| anyhow!("--range '{r}': HIGH is not a number"))?;
        m.insert(name.trim().to_string(), (lo, hi));
    }
    Ok(m)
}

/// Factor names from `--factors`, or every column not excluded.
fn factor_names(t: &Table, given: &Option<String>, exclude: &[String]) -> Result<Vec<String>> {
    let names: Vec<String> = match given {
        Some(s) => s
            .split(',')
            .map(|x| x.trim().to_string())
            .filter(|x| !x.is_empty())
            .collect(),
        None => t
            .headers
            .iter()
            .filter(|h| !is_bookkeeping(h) && !exclude.contains(h))
            .cloned()
            .collect(),
    };
    if names.is_empty() {
        bail!("{}: no factor columns", t.path);
    }
    for (i, n) in names.iter().enumerate() {
        t.column(n)?;
        if names[..i].contains(n) {
            bail!("factor '{n}' is given twice");
        }
    }
    Ok(names)
}

/// The block column: `--block NAME`, else a column named Block (any case), unless `--no-blocks`.
fn block_column(t: &Table, given: &Option<String>, none: bool) -> Result<Option<usize>> {
    if none {
        return Ok(None);
    }
    match given {
        Some(b) => Ok(Some(t.column(b)?)),
        None => Ok(t
            .headers
            .iter()
            .position(|h| h.eq_ignore_ascii_case("block"))),
    }
}

/// Reads the observations of `response`; rows whose response cell is empty are skipped.
fn read_observations(
    t: &Table,
    names: &[String],
    response: &str,
    ranges: &HashMap<String, (f64, f64)>,
    block: Option<usize>,
) -> Result<Observations> {
    let rc = t.column(response)?;
    let fc: Vec<usize> = names.iter().map(|n| t.column(n)).collect::<Result<_>>()?;
    for r in ranges.keys() {
        if !names.contains(r) {
            bail!(
                "--range names '{r}', which is not one of the factors ({})",
                names.join(", ")
            );
        }
    }
    let mut runs = Vec::new();
    let mut y = Vec::new();
    let mut labels = Vec::new();
    for i in 0..t.rows.len() {
        let Some(v) = t.number(i, rc)? else { continue };
        if let Some(b) = block {
            let l = t.rows[i].1.get(b).cloned().unwrap_or_default();
            if l.is_empty() {
                bail!(
                    "{} line {}, column '{}': empty block",
                    t.path,
                    t.rows[i].0,
                    t.headers[b]
                );
            }
            labels.push(l);
        }
        let mut row = Vec::new();
        for &c in &fc {
            match t.number(i, c)? {
                Some(x) => row.push(x),
                None => bail!(
                    "{} line {}, column '{}': empty cell",
                    t.path,
                    t.rows[i].0,
                    t.headers[c]
                ),
            }
        }
        runs.push(row);
        y.push(v);
    }
    if y.is_empty() {
        bail!("{}: no rows with a value for '{response}'", t.path);
    }
    let obs = Observations::from_data(names, runs, response, y, ranges)
        .with_context(|| t.path.clone())?;
    if block.is_some() {
        return Ok(obs.with_blocks(labels)?);
    }
    Ok(obs)
}

fn model_spec(model: &str, terms: &Option<String>) -> Result<ModelSpec> {
    Ok(match terms {
        Some(t) => ModelSpec::Terms(
            t.split(',')
                .map(|s| s.trim().to_string())
                .filter(|s| !s.is_empty())
                .collect(),
        ),
        None => ModelSpec::parse(model)?,
    })
}

// ---------------------------------------------------------------- fit

fn run_fit(a: FitArgs) -> Result<()> {
    let t = Table::read(&a.data)?;
    let names = factor_names(&t, &a.factors, std::slice::from_ref(&a.response))?;
    if names.contains(&a.response) {
        bail!("'{}' is both the response and a factor", a.response);
    }
    let block = block_column(&t, &a.block, a.no_blocks)?;
    let mut exclude = vec![a.response.clone()];
    exclude.extend(block.map(|b| t.headers[b].clone()));
    let names = if a.factors.is_some() {
        names
    } else {
        factor_names(&t, &None, &exclude)?
    };
    if let Some(b) = block {
        if names.contains(&t.headers[b]) {
            bail!("'{}' is both the block column and a factor", t.headers[b]);
        }
    }
    let obs = read_observations(&t, &names, &a.response, &parse_ranges(&a.ranges)?, block)?;
    let opts = AnalysisOptions {
        model: model_spec(&a.model, &a.terms)?,
        reduce_alpha: a.reduce,
        fit_summary: true,
        box_cox: true,
    };
    let an = doe::analyze(&obs, &opts)
        .with_context(|| format!("fitting '{}' in {}", a.response, a.data))?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&an.json())?);
    } else {
        print!("{}", render_analysis(&an, a.diagnostics));
    }
    Ok(())
}

fn parse_goal(spec: &str) -> Result<ResponseGoal> {
    let bad = |why: &str| {
        anyhow!("--goal '{spec}': {why} (expected 'NAME=maximize|minimize|target|range|none[,low=L,high=H,target=T,weight=W,importance=I]')")
    };
    let (name, rest) = spec.split_once('=').ok_or_else(|| bad("no '='"))?;
    let mut parts = rest.split(',');
    let goal = Goal::parse(parts.next().unwrap_or("")).map_err(|e| bad(&e.to_string()))?;
    let mut g = ResponseGoal::new(name.trim(), goal);
    for kv in parts {
        let (k, v) = kv
            .split_once('=')
            .ok_or_else(|| bad(&format!("'{kv}' is not key=value")))?;
        let v: f64 = v
            .trim()
            .parse()
            .map_err(|_| bad(&format!("'{}' is not a number", v.trim())))?;
        match k.trim() {
            "low" => g.low = Some(v),
            "high" => g.high = Some(v),
            "target" => g.target = Some(v),
            "weight" => {
                g.weight_low = v;
                g.weight_high = v;
            }
            "weight_low" => g.weight_low = v,
            "weight_high" => g.weight_high = v,
            "importance" => {
                if v.fract() != 0.0 || !(1.0..=5.0).contains(&v) {
                    return Err(bad("importance must be an integer 1 to 5"));
                }
                g.importance = v as u32;
            }
            other => return Err(bad(&format!("unknown key '{other}'"))),
        }
    }
    Ok(g)
}

fn run_optimize(a: OptimizeArgs) -> Result<()> {
    let t = Table::read(&a.data)?;
    let goals: Vec<ResponseGoal> = a
        .goals
        .iter()
        .map(|g| parse_goal(g))
        .collect::<Result<_>>()?;
    let responses: Vec<String> = goals.iter().map(|g| g.response.clone()).collect();
    for r in &responses {
        t.column(r)?;
    }
    let block = block_column(&t, &a.block, a.no_blocks)?;
    let mut exclude = responses.clone();
    exclude.extend(block.map(|b| t.headers[b].clone()));
    let names = factor_names(&t, &a.factors, &exclude)?;
    // One coding for every response: the factor ranges over all rows (or --range).
    let mut ranges = parse_ranges(&a.ranges)?;
    for n in &names {
        if ranges.contains_key(n) {
            continue;
        }
        let c = t.column(n)?;
        let mut vals = Vec::new();
        for i in 0..t.rows.len() {
            if let Some(v) = t.number(i, c)? {
                vals.push(v);
            }
        }
        let f = Factor::from_data(n, &vals).with_context(|| t.path.clone())?;
        ranges.insert(n.clone(), (f.low, f.high));
    }
    let model = ModelSpec::parse(&a.model)?;
    let mut fits = Vec::new();
    for r in &responses {
        let obs = read_observations(&t, &names, r, &ranges, block)?;
        let opts = AnalysisOptions {
            model: model.clone(),
            reduce_alpha: a.reduce,
            fit_summary: false,
            box_cox: false,
        };
        let an =
            doe::analyze(&obs, &opts).with_context(|| format!("fitting '{r}' in {}", a.data))?;
        fits.push(an.fit);
    }
    let region = match a.region.trim().to_ascii_lowercase().as_str() {
        "cube" => Region::Cube,
        "sphere" => {
            let obs = read_observations(&t, &names, &responses[0], &ranges, block)?;
            let radius = obs
                .coded()
                .iter()
                .map(|x| x.iter().map(|v| v * v).sum::<f64>().sqrt())
                .fold(0.0, f64::max);
            Region::Sphere { radius }
        }
        other => bail!("--region '{other}': expected cube or sphere"),
    };
    let opts = OptimizeOptions {
        region,
        random_starts: a.starts,
        seed: a.seed,
        max_solutions: a.solutions,
        level: 0.95,
    };
    let res = optimize::optimize(&fits, &goals, &opts)?;
    let mut confirmations = Vec::new();
    if !a.confirm.is_empty() {
        let best = res
            .solutions
            .iter()
            .find(|s| s.rank == a.confirm_rank)
            .ok_or_else(|| {
                anyhow!(
                    "--confirm-rank {}: there are {} solutions",
                    a.confirm_rank,
                    res.solutions.len()
                )
            })?;
        for c in &a.confirm {
            let (name, vals) = c
                .split_once('=')
                .ok_or_else(|| anyhow!("--confirm '{c}': expected NAME=v1:v2:..."))?;
            let fit = fits
                .iter()
                .find(|f| f.response == name.trim())
                .ok_or_else(|| {
                    anyhow!(
                        "--confirm '{c}': '{}' is not an optimised response",
                        name.trim()
                    )
                })?;
            let obs: Vec<f64> = vals
                .split(':')
                .map(|v| {
                    v.trim()
                        .parse::<f64>()
                        .map_err(|_| anyhow!("--confirm '{c}': '{}' is not a number", v.trim()))
                })
                .collect::<Result<_>>()?;
            confirmations.push(optimize::confirm(fit, &best.coded, &obs, 0.95)?);
        }
    }
    if a.json {
        let mut v = serde_json::to_value(&res)?;
        if let Some(m) = v.as_object_mut() {
            m.insert("confirmation".into(), serde_json::to_value(&confirmations)?);
            m.insert("region".into(), serde_json::to_value(region)?);
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    let mut s = String::new();
    let _ = writeln!(s, "Goals");
    for g in &res.goals {
        let _ = writeln!(
            s,
            "  {:<20} {:?}  limits {} .. {}{}  importance {}",
            g.response,
            g.goal,
            g.low,
            g.high,
            if g.target.is_finite() {
                format!("  target {}", g.target)
            } else {
                String::new()
            },
            g.importance
        );
    }
    let _ = writeln!(s, "Region: {region:?}\n");
    for sol in &res.solutions {
        let _ = writeln!(
            s,
            "Solution {}  desirability {:.4}",
            sol.rank, sol.desirability
        );
        for (f, (x, c)) in res.factors.iter().zip(sol.actual.iter().zip(&sol.coded)) {
            let _ = writeln!(s, "    {f} = {x:.6} (coded {c:.4})");
        }
        for r in &sol.responses {
            let _ = writeln!(
                s,
                "    {} = {:.6}   95% CI {:.6} .. {:.6}   95% PI {:.6} .. {:.6}   d = {:.4}",
                r.response, r.predicted, r.ci_low, r.ci_high, r.pi_low, r.pi_high, r.desirability
            );
        }
    }
    for c in &confirmations {
        let _ = writeln!(s, "\nConfirmation of {} at solution {}: mean of {} runs {:.6}, 95% PI for that mean {:.6} .. {:.6}: {}", c.response, a.confirm_rank, c.n, c.observed_mean, c.pi_low, c.pi_high, if c.inside { "confirmed (inside)" } else { "NOT confirmed (outside)" });
    }
    print!("{s}");
    Ok(())
}

// ---------------------------------------------------------------- compare

/// Reads one sample: a CSV column (by name, or the first all-numeric column) or one number per line.
fn read_sample(path: &str, column: &Option<String>) -> Result<Vec<f64>> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .trim(csv::Trim::All)
        .flexible(true)
        .from_path(path)
        .with_context(|| format!("cannot read {path}"))?;
    let mut recs = Vec::new();
    for rec in r.records() {
        let rec = rec.with_context(|| format!("{path}: malformed CSV"))?;
        let line = rec.position().map_or(0, |p| p.line());
        if rec.iter().all(|c| c.is_empty()) {
            continue;
        }
        recs.push((line, rec.iter().map(|c| c.to_string()).collect::<Vec<_>>()));
    }
    if recs.is_empty() {
        bail!("{path}: no values");
    }
    let header = recs[0].1.iter().any(|c| c.parse::<f64>().is_err());
    let (head, body) = if header {
        (Some(recs[0].1.clone()), &recs[1..])
    } else {
        (None, &recs[..])
    };
    let col = match (column, &head) {
        (Some(c), Some(h)) => h
            .iter()
            .position(|x| x == c.trim())
            .ok_or_else(|| anyhow!("{path}: column '{c}' not found (columns: {})", h.join(", ")))?,
        (Some(c), None) => bail!("{path}: has no header, so no column '{c}'"),
        (None, _) => {
            let ncol = body.iter().map(|r| r.1.len()).max().unwrap_or(0);
            (0..ncol)
                .find(|&j| {
                    body.iter()
                        .all(|r| r.1.get(j).is_some_and(|c| c.parse::<f64>().is_ok()))
                })
                .unwrap_or(0)
        }
    };
    let cname = head
        .as_ref()
        .and_then(|h| h.get(col).cloned())
        .unwrap_or_else(|| format!("#{}", col + 1));
    body.iter()
        .map(|(line, r)| {
            let cell = r.get(col).map(|s| s.as_str()).unwrap_or("");
            cell.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    anyhow!("{path} line {line}, column '{cname}': '{cell}' is not a number")
                })
        })
        .collect()
}

fn run_compare(a: CompareArgs) -> Result<()> {
    let xa = read_sample(&a.a, &a.column)?;
    let xb = read_sample(&a.b, &a.column)?;
    let c =
        compare::compare(&xa, &xb).with_context(|| format!("comparing {} with {}", a.a, a.b))?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&c)?);
        return Ok(());
    }
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<10}{:>6}{:>14}{:>14}{:>10}{:>14}{:>14}",
        "Sample", "n", "Mean", "Std. Dev.", "C.V. %", "Min", "Max"
    );
    for (name, x) in [(&a.a, &c.a), (&a.b, &c.b)] {
        let _ = writeln!(
            s,
            "{:<10}{:>6}{}{}{:>10.4}{}{}   ({name})",
            if std::ptr::eq(x, &c.a) { "a" } else { "b" },
            x.n,
            num(Some(x.mean), 14),
            num(Some(x.std_dev), 14),
            x.cv_percent,
            num(Some(x.min), 14),
            num(Some(x.max), 14)
        );
    }
    let _ = writeln!(
        s,
        "\nSD reduction (a -> b): {:.2} %   C.V. reduction: {:.2} %   variance ratio a/b: {:.4}",
        c.sd_reduction_percent, c.cv_reduction_percent, c.variance_ratio
    );
    let _ = writeln!(
        s,
        "{:<34}{:>12}{:>10}{:>10}{:>10}",
        "Test", "Statistic", "df1", "df2", "p-value"
    );
    for (n, t) in [
        ("F test, equal variances", &c.f_test),
        ("Levene (mean)", &c.levene),
        ("Brown-Forsythe (median)", &c.brown_forsythe),
    ] {
        let _ = writeln!(
            s,
            "{:<34}{:>12.4}{:>10.0}{:>10.0}{}",
            n,
            t.statistic,
            t.df1,
            t.df2,
            pfmt(Some(t.p_value))
        );
    }
    let _ = writeln!(
        s,
        "{:<34}{:>12.4}{:>10.2}{:>10}{}",
        "Welch t, equal means",
        c.welch_t.statistic,
        c.welch_t.df1,
        "",
        pfmt(Some(c.welch_t.p_value))
    );
    print!("{s}");
    Ok(())
}
