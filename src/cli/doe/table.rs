//! CSV input: a table read as text with its line numbers, and the factor,
//! block and response columns, ranges and model read from it.

use crate::doe::{ModelSpec, Observations};
use anyhow::{anyhow, bail, Context, Result};
use std::collections::HashMap;

/// A CSV file read as text, with the line number of each record.
pub(super) struct Table {
    pub(super) path: String,
    pub(super) headers: Vec<String>,
    pub(super) rows: Vec<(u64, Vec<String>)>,
}

impl Table {
    pub(super) fn read(path: &str) -> Result<Table> {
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

    pub(super) fn column(&self, name: &str) -> Result<usize> {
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
    pub(super) fn number(&self, i: usize, c: usize) -> Result<Option<f64>> {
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

pub(super) fn parse_ranges(ranges: &[String]) -> Result<HashMap<String, (f64, f64)>> {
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
pub(super) fn factor_names(
    t: &Table,
    given: &Option<String>,
    exclude: &[String],
) -> Result<Vec<String>> {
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
pub(super) fn block_column(t: &Table, given: &Option<String>, none: bool) -> Result<Option<usize>> {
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
pub(super) fn read_observations(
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

pub(super) fn model_spec(model: &str, terms: &Option<String>) -> Result<ModelSpec> {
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
