//! The runs to fit: factor levels (actual and coded), the response and blocks.

use crate::doe::error::DoeError;
use crate::doe::factor::Factor;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// Runs of an experiment: factors (whose low/high define coding), the levels of
/// each run in actual units, and one response.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Observations {
    pub factors: Vec<Factor>,
    /// `runs[i][j]`: level of factor j in run i, actual units.
    pub runs: Vec<Vec<f64>>,
    pub response_name: String,
    pub response: Vec<f64>,
    /// Block label of each run, when the runs were blocked (`None`: one block).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub blocks: Option<Vec<String>>,
}

impl Observations {
    /// Checks shapes and values; factors keep the given coding.
    pub fn new(
        factors: Vec<Factor>,
        runs: Vec<Vec<f64>>,
        response_name: &str,
        response: Vec<f64>,
    ) -> Result<Observations, DoeError> {
        if runs.len() != response.len() {
            return Err(DoeError::Data(format!(
                "{} runs but {} response values",
                runs.len(),
                response.len()
            )));
        }
        for f in &factors {
            f.validate()?;
        }
        for (i, r) in runs.iter().enumerate() {
            if r.len() != factors.len() {
                return Err(DoeError::Data(format!(
                    "run {} has {} levels, expected {} (one per factor)",
                    i + 1,
                    r.len(),
                    factors.len()
                )));
            }
            if let Some(j) = r.iter().position(|v| !v.is_finite()) {
                return Err(DoeError::Data(format!(
                    "run {}: level of factor '{}' is not finite",
                    i + 1,
                    factors[j].name
                )));
            }
        }
        if let Some(i) = response.iter().position(|v| !v.is_finite()) {
            return Err(DoeError::Data(format!(
                "run {}: response '{response_name}' is not finite",
                i + 1
            )));
        }
        for (j, f) in factors.iter().enumerate() {
            let first = runs.first().map(|r| r[j]);
            if let Some(v) = first {
                if runs.iter().all(|r| r[j] == v) {
                    return Err(DoeError::ConstantFactor {
                        name: f.name.clone(),
                        value: v,
                    });
                }
            }
        }
        Ok(Observations {
            factors,
            runs,
            response_name: response_name.to_string(),
            response,
            blocks: None,
        })
    }

    /// The same runs, blocked: `labels[i]` is the block of run i. Fewer than two
    /// distinct labels means no blocking.
    pub fn with_blocks(mut self, labels: Vec<String>) -> Result<Observations, DoeError> {
        if labels.len() != self.runs.len() {
            return Err(DoeError::Data(format!(
                "{} block labels for {} runs",
                labels.len(),
                self.runs.len()
            )));
        }
        let distinct = labels.iter().filter(|l| **l != labels[0]).count();
        self.blocks = if distinct == 0 { None } else { Some(labels) };
        Ok(self)
    }

    /// The distinct block labels in order of first appearance (empty when unblocked).
    pub fn block_levels(&self) -> Vec<String> {
        let mut v: Vec<String> = Vec::new();
        for l in self.blocks.iter().flatten() {
            if !v.contains(l) {
                v.push(l.clone());
            }
        }
        v
    }

    /// Block columns (sum-to-zero coding, one fewer than the blocks): run i gets +1 in
    /// the column of its block, and −1 in every column when it is in the last block.
    pub fn block_columns(&self) -> Vec<Vec<f64>> {
        let levels = self.block_levels();
        let nb = levels.len().saturating_sub(1);
        (0..self.runs.len())
            .map(|i| {
                let mut r = vec![0.0; nb];
                if let Some(b) = &self.blocks {
                    let l = levels.iter().position(|x| *x == b[i]).unwrap_or(0);
                    if l == nb {
                        r.iter_mut().for_each(|v| *v = -1.0);
                    } else {
                        r[l] = 1.0;
                    }
                }
                r
            })
            .collect()
    }

    /// Like [`Observations::new`], coding each factor from its minimum and maximum
    /// in the data unless `ranges` gives (low, high) for it by name.
    pub fn from_data(
        names: &[String],
        runs: Vec<Vec<f64>>,
        response_name: &str,
        response: Vec<f64>,
        ranges: &HashMap<String, (f64, f64)>,
    ) -> Result<Observations, DoeError> {
        let mut factors = Vec::new();
        for (j, n) in names.iter().enumerate() {
            let col: Vec<f64> = runs.iter().filter_map(|r| r.get(j).cloned()).collect();
            let f = match ranges.get(n) {
                Some(&(lo, hi)) => Factor::new(n, "", lo, hi)?,
                None => Factor::from_data(n, &col)?,
            };
            factors.push(f);
        }
        Observations::new(factors, runs, response_name, response)
    }

    /// The runs in coded units.
    pub fn coded(&self) -> Vec<Vec<f64>> {
        self.runs
            .iter()
            .map(|r| {
                r.iter()
                    .zip(&self.factors)
                    .map(|(&v, f)| f.to_coded(v))
                    .collect()
            })
            .collect()
    }

    /// The same runs with another response (for transformed fits).
    pub fn with_response(&self, response: Vec<f64>) -> Observations {
        Observations {
            response,
            ..self.clone()
        }
    }

    /// Index of the distinct point each run belongs to, and the number of distinct points.
    pub fn point_groups(&self) -> (Vec<usize>, usize) {
        let coded = self.coded();
        let mut keys: Vec<Vec<i64>> = Vec::new();
        let mut group = Vec::with_capacity(coded.len());
        for r in &coded {
            let key: Vec<i64> = r.iter().map(|v| (v * 1e9).round() as i64).collect();
            match keys.iter().position(|k| *k == key) {
                Some(g) => group.push(g),
                None => {
                    keys.push(key);
                    group.push(keys.len() - 1);
                }
            }
        }
        (group, keys.len())
    }
}
