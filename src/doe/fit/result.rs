//! What a fit gives: the ANOVA rows, coefficients, statistics, diagnostics and
//! equations, and the equation in actual units.

use crate::doe::canonical::Canonical;
use crate::doe::dist::t_quantile;
use crate::doe::factor::Factor;
use crate::doe::linalg::quad_form;
use crate::doe::model::Term;
use serde::{Deserialize, Serialize};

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
