//! Least-squares fit of a response-surface model and everything Design-Expert
//! reports about it: ANOVA with Type III (partial) sums of squares, lack of fit,
//! fit statistics, coded coefficients with SE/t/p/CI/VIF, the equation in coded
//! and actual units, canonical analysis and residual diagnostics.
//!
//! The fit is data; rendering it (tables, JSON) is the caller's business.

use crate::doe::canonical::{self, Canonical};
use crate::doe::dist::{f_sf, t_quantile, t_two_sided};
use crate::doe::error::DoeError;
use crate::doe::factor::Factor;
use crate::doe::linalg::{dependent_columns, ols, quad_form, rss_estimable, Ols};
use crate::doe::model::{ModelSpec, Term};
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

/// One ANOVA row; `None` where the value does not exist for that source.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnovaRow {
    pub source: String,
    pub sum_of_squares: Option<f64>,
    pub df: Option<usize>,
    pub mean_square: Option<f64>,
    pub f_value: Option<f64>,
    pub p_value: Option<f64>,
}

/// One coefficient in coded units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Coefficient {
    pub term: String,
    pub estimate: f64,
    pub std_error: f64,
    pub t_value: f64,
    pub p_value: f64,
    pub ci_low: f64,
    pub ci_high: f64,
    /// Variance inflation factor (none for the intercept).
    pub vif: Option<f64>,
}

/// Fit statistics as Design-Expert prints them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitStatistics {
    pub std_dev: f64,
    pub mean: f64,
    pub cv_percent: f64,
    pub r_squared: f64,
    pub adj_r_squared: f64,
    /// Predicted R² = 1 − PRESS / SS_total (NaN → null when a run has leverage 1).
    pub pred_r_squared: f64,
    pub press: f64,
    /// (max ŷ − min ŷ) / √(p·MSE/n) over the design runs (p includes the intercept).
    pub adeq_precision: f64,
}

/// Per-run residual diagnostics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunDiagnostic {
    /// Run number (1-based, in the order given).
    pub run: usize,
    pub actual: f64,
    pub predicted: f64,
    pub residual: f64,
    pub leverage: f64,
    pub internally_studentized: f64,
    pub externally_studentized: f64,
    pub cooks_distance: f64,
    pub dffits: f64,
}

/// An equation: term name → coefficient, in model order (serialised as a JSON object).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Equation(pub Vec<(String, f64)>);

impl Equation {
    pub fn get(&self, term: &str) -> Option<f64> {
        self.0.iter().find(|(n, _)| n == term).map(|(_, v)| *v)
    }
}

impl Serialize for Equation {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

impl<'de> Deserialize<'de> for Equation {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Equation;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a map of term name to coefficient")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut a: A,
            ) -> Result<Equation, A::Error> {
                let mut v = Vec::new();
                while let Some((k, x)) = a.next_entry::<String, f64>()? {
                    v.push((k, x));
                }
                Ok(Equation(v))
            }
        }
        d.deserialize_map(V)
    }
}

/// A prediction at one point with its 95 % (or other level) intervals.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Prediction {
    pub predicted: f64,
    /// Standard error of the mean prediction.
    pub se_mean: f64,
    pub ci_low: f64,
    pub ci_high: f64,
    pub pi_low: f64,
    pub pi_high: f64,
}

/// A fitted model and its analysis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitResult {
    pub response: String,
    pub factors: Vec<Factor>,
    /// Model terms including `Intercept` first.
    pub terms: Vec<String>,
    /// The terms as exponent vectors (same order as `terms`).
    pub model: Vec<Term>,
    pub n: usize,
    pub p: usize,
    pub n_distinct_points: usize,
    pub anova: Vec<AnovaRow>,
    pub coefficients: Vec<Coefficient>,
    pub fit_statistics: FitStatistics,
    pub equation_coded: Equation,
    pub equation_actual: Equation,
    pub canonical: Option<Canonical>,
    pub diagnostics: Vec<RunDiagnostic>,
    /// Residual mean square (σ̂²) and its degrees of freedom.
    pub mse: f64,
    pub df_residual: usize,
    /// (XᵀX)⁻¹ in coded units for the model terms (at the average block), for
    /// intervals at new points.
    pub xtx_inv: Vec<Vec<f64>>,
    /// Block effects (sum to zero), when the runs were blocked; predictions are at the average block.
    #[serde(default)]
    pub block_effects: Equation,
}

impl FitResult {
    /// Coefficients in model order.
    pub fn beta(&self) -> Vec<f64> {
        self.coefficients.iter().map(|c| c.estimate).collect()
    }

    /// The model terms, intercept first.
    pub fn model_terms(&self) -> Vec<Term> {
        self.model.clone()
    }

    /// Prediction at a coded point.
    pub fn predict_coded(&self, x: &[f64]) -> f64 {
        self.model
            .iter()
            .zip(&self.coefficients)
            .map(|(t, c)| c.estimate * t.eval(x))
            .sum()
    }

    /// Coded → actual for a point.
    pub fn to_actual(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(&self.factors)
            .map(|(&c, f)| f.to_actual(c))
            .collect()
    }

    /// Actual → coded for a point.
    pub fn to_coded(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(&self.factors)
            .map(|(&a, f)| f.to_coded(a))
            .collect()
    }

    /// Prediction with confidence and prediction intervals at `level` (e.g. 0.95).
    pub fn predict_interval(&self, x: &[f64], level: f64) -> Prediction {
        self.predict_interval_m(x, level, 1)
    }

    /// As [`FitResult::predict_interval`], the prediction interval for the mean of `m` new runs.
    pub fn predict_interval_m(&self, x: &[f64], level: f64, m: usize) -> Prediction {
        let row: Vec<f64> = self.model.iter().map(|t| t.eval(x)).collect();
        let yhat = self.predict_coded(x);
        let v = quad_form(&self.xtx_inv, &row);
        let se = (self.mse * v).sqrt();
        let sp = (self.mse * (v + 1.0 / m.max(1) as f64)).sqrt();
        let t = t_quantile(0.5 + level / 2.0, self.df_residual as f64);
        Prediction {
            predicted: yhat,
            se_mean: se,
            ci_low: yhat - t * se,
            ci_high: yhat + t * se,
            pi_low: yhat - t * sp,
            pi_high: yhat + t * sp,
        }
    }

    /// The ANOVA row of `source`, if present.
    pub fn anova_row(&self, source: &str) -> Option<&AnovaRow> {
        self.anova.iter().find(|r| r.source == source)
    }
}

/// Fits a model family (see [`ModelSpec`]).
pub fn fit(obs: &Observations, model: &ModelSpec) -> Result<FitResult, DoeError> {
    fit_terms(obs, &model.terms(obs.factors.len())?)
}

/// The model matrix in coded units for `terms`.
pub fn model_matrix(coded: &[Vec<f64>], terms: &[Term]) -> Vec<Vec<f64>> {
    coded
        .iter()
        .map(|x| terms.iter().map(|t| t.eval(x)).collect())
        .collect()
}

/// The full regression matrix: intercept, block columns, then the other terms;
/// returns it with the number of block columns.
pub(crate) fn design_matrix(obs: &Observations, terms: &[Term]) -> (Vec<Vec<f64>>, usize) {
    let xm = model_matrix(&obs.coded(), terms);
    let bc = obs.block_columns();
    let nb = bc.first().map_or(0, |r| r.len());
    if nb == 0 {
        return (xm, 0);
    }
    let x = xm
        .iter()
        .zip(&bc)
        .map(|(r, b)| {
            let mut row = vec![r[0]];
            row.extend(b);
            row.extend(&r[1..]);
            row
        })
        .collect();
    (x, nb)
}

/// Pure-error sum of squares and df: the residual of one mean per distinct point
/// (plus block effects when blocked).
pub(crate) fn pure_error(obs: &Observations) -> (f64, usize) {
    let (groups, distinct) = obs.point_groups();
    let y = &obs.response;
    let n = y.len();
    let bc = obs.block_columns();
    if bc.first().map_or(0, |r| r.len()) == 0 {
        let mut sums = vec![0.0; distinct];
        let mut counts = vec![0usize; distinct];
        for (g, v) in groups.iter().zip(y) {
            sums[*g] += v;
            counts[*g] += 1;
        }
        let ss = groups
            .iter()
            .zip(y)
            .map(|(g, v)| (v - sums[*g] / counts[*g] as f64).powi(2))
            .sum();
        return (ss, n - distinct);
    }
    let x: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let mut r: Vec<f64> = (0..distinct)
                .map(|g| f64::from(u8::from(groups[i] == g)))
                .collect();
            r.extend(&bc[i]);
            r
        })
        .collect();
    let (ss, rank) = rss_estimable(&x, y);
    (ss, n - rank)
}

/// Checks that `terms` can be estimated from `obs`; returns the model matrix.
pub(crate) fn checked_matrix(
    obs: &Observations,
    terms: &[Term],
) -> Result<Vec<Vec<f64>>, DoeError> {
    let n = obs.runs.len();
    let p = terms.len();
    let (_, distinct) = obs.point_groups();
    if distinct < p {
        return Err(DoeError::TooFewDistinctPoints { terms: p, distinct });
    }
    if n <= p {
        return Err(DoeError::TooFewRuns { terms: p, runs: n });
    }
    let x = model_matrix(&obs.coded(), terms);
    let dep = dependent_columns(&x);
    let aliased: Vec<String> = terms
        .iter()
        .zip(&dep)
        .filter(|(_, &d)| d)
        .map(|(t, _)| t.name())
        .collect();
    if !aliased.is_empty() {
        return Err(DoeError::Aliased(aliased));
    }
    Ok(x)
}

/// Fits an explicit list of terms (must include the intercept first).
pub fn fit_terms(obs: &Observations, terms: &[Term]) -> Result<FitResult, DoeError> {
    let k = obs.factors.len();
    if terms.first().map(|t| t.is_intercept()) != Some(true) {
        return Err(DoeError::InvalidModel(
            "the model must start with the intercept".into(),
        ));
    }
    if terms.iter().any(|t| t.powers.len() != k) {
        return Err(DoeError::InvalidModel(format!(
            "terms must have {k} exponents"
        )));
    }
    checked_matrix(obs, terms)?;
    let (x, nb) = design_matrix(obs, terms);
    let y = &obs.response;
    let n = y.len();
    let p = terms.len();
    if n <= p + nb {
        return Err(DoeError::TooFewRuns {
            terms: p + nb,
            runs: n,
        });
    }
    if nb > 0 {
        let dep = dependent_columns(&x);
        let aliased: Vec<String> = (0..x[0].len())
            .filter(|&c| dep[c])
            .map(|c| {
                if c <= nb {
                    "Block".to_string()
                } else {
                    terms[c - nb].name()
                }
            })
            .collect();
        if !aliased.is_empty() {
            return Err(DoeError::Aliased(aliased));
        }
    }
    // Column of term j in the full matrix.
    let col = |j: usize| if j == 0 { 0 } else { j + nb };
    let o: Ols = ols(&x, y);
    let df_res = n - p - nb;
    let mse = o.rss / df_res as f64;
    let mean = y.iter().sum::<f64>() / n as f64;
    let sst: f64 = y.iter().map(|v| (v - mean).powi(2)).sum();
    let ss_block = if nb > 0 {
        let xb: Vec<Vec<f64>> = x.iter().map(|r| r[..=nb].to_vec()).collect();
        sst - rss_estimable(&xb, y).0
    } else {
        0.0
    };
    let ss_model = sst - ss_block - o.rss;

    let mut anova = Vec::new();
    let row = |source: &str, ss: f64, df: usize, f_den: Option<(f64, usize)>| {
        let ms = ss / df as f64;
        let (f, pv) = match f_den {
            Some((den, dfd)) if df > 0 && dfd > 0 => {
                let f = ms / den;
                (Some(f), Some(f_sf(f, df as f64, dfd as f64)))
            }
            _ => (None, None),
        };
        AnovaRow {
            source: source.to_string(),
            sum_of_squares: Some(ss),
            df: Some(df),
            mean_square: if df > 0 { Some(ms) } else { None },
            f_value: f,
            p_value: pv,
        }
    };
    if nb > 0 {
        anova.push(row("Block", ss_block, nb, None));
    }
    if p > 1 {
        anova.push(row("Model", ss_model, p - 1, Some((mse, df_res))));
        for (j, t) in terms.iter().enumerate().skip(1) {
            // Type III (partial) SS of a one-column term: b_j² / c_jj.
            let c = col(j);
            let ss = o.beta[c] * o.beta[c] / o.xtx_inv[c][c];
            anova.push(row(&t.name(), ss, 1, Some((mse, df_res))));
        }
    }
    anova.push(row("Residual", o.rss, df_res, None));
    // Lack of fit / pure error from replicated points.
    let (_, distinct) = obs.point_groups();
    let (ss_pe, df_pe) = pure_error(obs);
    if df_pe > 0 {
        let df_lof = df_res.saturating_sub(df_pe);
        let ms_pe = ss_pe / df_pe as f64;
        let ss_lof = (o.rss - ss_pe).max(0.0);
        if df_lof > 0 {
            anova.push(row("Lack of Fit", ss_lof, df_lof, Some((ms_pe, df_pe))));
        }
        anova.push(row("Pure Error", ss_pe, df_pe, None));
    }
    anova.push(AnovaRow {
        source: "Cor Total".into(),
        sum_of_squares: Some(sst),
        df: Some(n - 1),
        mean_square: None,
        f_value: None,
        p_value: None,
    });

    // Coefficients (block effects are reported apart).
    let tq = t_quantile(0.975, df_res as f64);
    let coefficients: Vec<Coefficient> = terms
        .iter()
        .enumerate()
        .map(|(j, t)| {
            let c = col(j);
            let se = (mse * o.xtx_inv[c][c]).sqrt();
            let tv = o.beta[c] / se;
            let vif = if j == 0 {
                None
            } else {
                let m = x.iter().map(|r| r[c]).sum::<f64>() / n as f64;
                let ssj: f64 = x.iter().map(|r| (r[c] - m).powi(2)).sum();
                Some(o.xtx_inv[c][c] * ssj)
            };
            Coefficient {
                term: t.name(),
                estimate: o.beta[c],
                std_error: se,
                t_value: tv,
                p_value: t_two_sided(tv, df_res as f64),
                ci_low: o.beta[c] - tq * se,
                ci_high: o.beta[c] + tq * se,
                vif,
            }
        })
        .collect();
    let beta: Vec<f64> = (0..p).map(|j| o.beta[col(j)]).collect();

    // Fit statistics; with blocks, R² values are taken after removing the block SS.
    let press: f64 = o
        .residuals
        .iter()
        .zip(&o.leverage)
        .map(|(e, h)| {
            if 1.0 - h <= 1e-12 {
                f64::NAN
            } else {
                (e / (1.0 - h)).powi(2)
            }
        })
        .sum();
    // Predictions at the average block, over the design runs.
    let model_pred: Vec<f64> = x
        .iter()
        .map(|r| (0..p).map(|j| beta[j] * r[col(j)]).sum())
        .collect();
    let ymax = model_pred.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let ymin = model_pred.iter().cloned().fold(f64::INFINITY, f64::min);
    let sd = mse.sqrt();
    let base = sst - ss_block;
    let fit_statistics = FitStatistics {
        std_dev: sd,
        mean,
        cv_percent: 100.0 * sd / mean,
        r_squared: 1.0 - o.rss / base,
        adj_r_squared: 1.0 - mse / (base / (n - 1 - nb) as f64),
        pred_r_squared: 1.0 - press / base,
        press,
        adeq_precision: (ymax - ymin) / (p as f64 * mse / n as f64).sqrt(),
    };

    // Diagnostics.
    let pp = (p + nb) as f64;
    let diagnostics = (0..n)
        .map(|i| {
            let h = o.leverage[i];
            let e = o.residuals[i];
            let r = e / (mse * (1.0 - h)).sqrt();
            let dfe = df_res as f64;
            let t = if dfe > 1.0 {
                r * ((dfe - 1.0) / (dfe - r * r)).sqrt()
            } else {
                f64::NAN
            };
            RunDiagnostic {
                run: i + 1,
                actual: y[i],
                predicted: o.fitted[i],
                residual: e,
                leverage: h,
                internally_studentized: r,
                externally_studentized: t,
                cooks_distance: r * r * h / (pp * (1.0 - h)),
                dffits: t * (h / (1.0 - h)).sqrt(),
            }
        })
        .collect();
    let levels = obs.block_levels();
    let block_effects = if nb > 0 {
        let mut v: Vec<(String, f64)> = (0..nb)
            .map(|l| (levels[l].clone(), o.beta[1 + l]))
            .collect();
        let last = -v.iter().map(|e| e.1).sum::<f64>();
        v.push((levels[nb].clone(), last));
        Equation(v)
    } else {
        Equation::default()
    };
    let xtx_inv: Vec<Vec<f64>> = (0..p)
        .map(|a| (0..p).map(|b| o.xtx_inv[col(a)][col(b)]).collect())
        .collect();

    let equation_coded = Equation(
        terms
            .iter()
            .zip(&beta)
            .map(|(t, b)| (t.name(), *b))
            .collect(),
    );
    let equation_actual = actual_equation(&obs.factors, terms, &beta);

    let mut fit = FitResult {
        response: obs.response_name.clone(),
        factors: obs.factors.clone(),
        terms: terms.iter().map(|t| t.name()).collect(),
        model: terms.to_vec(),
        n,
        p,
        n_distinct_points: distinct,
        anova,
        coefficients,
        fit_statistics,
        equation_coded,
        equation_actual,
        canonical: None,
        diagnostics,
        mse,
        df_residual: df_res,
        xtx_inv,
        block_effects,
    };
    fit.canonical = canonical::canonical(&fit);
    Ok(fit)
}

/// Expands the coded polynomial into actual units: x_coded = (x − centre)/half_range.
pub fn actual_equation(factors: &[Factor], terms: &[Term], beta: &[f64]) -> Equation {
    let k = factors.len();
    let mut acc: Vec<(Vec<u32>, f64)> = Vec::new();
    let add = |pw: Vec<u32>, c: f64, acc: &mut Vec<(Vec<u32>, f64)>| match acc
        .iter_mut()
        .find(|(p, _)| *p == pw)
    {
        Some(e) => e.1 += c,
        None => acc.push((pw, c)),
    };
    for (t, &b) in terms.iter().zip(beta) {
        // Product over factors of (a X + c)^e, a = 1/h, c = −centre/h.
        let mut poly: Vec<(Vec<u32>, f64)> = vec![(vec![0; k], b)];
        for (i, &e) in t.powers.iter().enumerate() {
            if e == 0 {
                continue;
            }
            let a = 1.0 / factors[i].half_range();
            let c = -factors[i].center() / factors[i].half_range();
            let mut next = Vec::new();
            for (pw, coef) in &poly {
                for m in 0..=e {
                    let binom = binomial(e, m);
                    let mut q = pw.clone();
                    q[i] += m;
                    next.push((q, coef * binom * a.powi(m as i32) * c.powi((e - m) as i32)));
                }
            }
            poly = next;
        }
        for (pw, c) in poly {
            add(pw, c, &mut acc);
        }
    }
    // Model order first, then any extra monomials.
    let mut out = Vec::new();
    for t in terms {
        if let Some(i) = acc.iter().position(|(p, _)| *p == t.powers) {
            let (pw, c) = acc.remove(i);
            out.push((Term { powers: pw }.name(), c));
        }
    }
    for (pw, c) in acc {
        out.push((Term { powers: pw }.name(), c));
    }
    Equation(out)
}

fn binomial(n: u32, k: u32) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}
