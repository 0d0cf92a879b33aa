//! Stability comparison of two sample sets (paper §3.3: peel strength of the
//! control and the bionic tape): mean, SD, CV, relative SD reduction, tests for
//! equal variance (F, Levene, Brown–Forsythe) and Welch's t test for the means.

use crate::doe::dist::{f_cdf, f_sf, t_two_sided};
use crate::doe::error::DoeError;
use serde::{Deserialize, Serialize};

/// Descriptive statistics of one sample (SD with n − 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleSummary {
    pub n: usize,
    pub mean: f64,
    pub std_dev: f64,
    pub variance: f64,
    pub cv_percent: f64,
    pub median: f64,
    pub min: f64,
    pub max: f64,
}

/// A test statistic with its degrees of freedom and two-sided p-value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TestResult {
    pub statistic: f64,
    pub df1: f64,
    pub df2: f64,
    pub p_value: f64,
}

/// The comparison of sample `a` (reference/control) with sample `b`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    pub a: SampleSummary,
    pub b: SampleSummary,
    /// (SD_a − SD_b)/SD_a · 100: how much steadier b is than a (the paper's "stability improved by …%").
    pub sd_reduction_percent: f64,
    /// The same on the coefficient of variation.
    pub cv_reduction_percent: f64,
    /// Var_a / Var_b.
    pub variance_ratio: f64,
    /// F test for equal variances (two-sided), F = Var_a/Var_b on (n_a − 1, n_b − 1).
    pub f_test: TestResult,
    /// Levene's test (deviations from the group means).
    pub levene: TestResult,
    /// Brown–Forsythe test (deviations from the group medians).
    pub brown_forsythe: TestResult,
    /// Welch's unequal-variance t test for equal means (statistic is t, df1 the Welch df).
    pub welch_t: TestResult,
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// Summary statistics of one sample (needs n ≥ 2).
pub fn summarize(v: &[f64]) -> Result<SampleSummary, DoeError> {
    if v.len() < 2 {
        return Err(DoeError::Data(format!(
            "a sample needs at least 2 values, got {}",
            v.len()
        )));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(DoeError::Data("sample values must be finite".into()));
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    let sd = var.sqrt();
    Ok(SampleSummary {
        n: v.len(),
        mean,
        std_dev: sd,
        variance: var,
        cv_percent: 100.0 * sd / mean,
        median: median(v),
        min: v.iter().cloned().fold(f64::INFINITY, f64::min),
        max: v.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
    })
}

/// One-way ANOVA F on absolute deviations from each group's centre (2 groups).
fn levene_like(a: &[f64], b: &[f64], ca: f64, cb: f64) -> TestResult {
    let za: Vec<f64> = a.iter().map(|x| (x - ca).abs()).collect();
    let zb: Vec<f64> = b.iter().map(|x| (x - cb).abs()).collect();
    let (na, nb) = (za.len() as f64, zb.len() as f64);
    let ma = za.iter().sum::<f64>() / na;
    let mb = zb.iter().sum::<f64>() / nb;
    let m = (za.iter().sum::<f64>() + zb.iter().sum::<f64>()) / (na + nb);
    let between = na * (ma - m).powi(2) + nb * (mb - m).powi(2);
    let within: f64 = za.iter().map(|z| (z - ma).powi(2)).sum::<f64>()
        + zb.iter().map(|z| (z - mb).powi(2)).sum::<f64>();
    let df2 = na + nb - 2.0;
    let w = between / (within / df2);
    TestResult {
        statistic: w,
        df1: 1.0,
        df2,
        p_value: f_sf(w, 1.0, df2),
    }
}

/// Compares two samples.
pub fn compare(a: &[f64], b: &[f64]) -> Result<Comparison, DoeError> {
    let sa = summarize(a)?;
    let sb = summarize(b)?;
    let (na, nb) = (a.len() as f64, b.len() as f64);
    let ratio = sa.variance / sb.variance;
    let (d1, d2) = (na - 1.0, nb - 1.0);
    let f_p = (2.0 * f_cdf(ratio, d1, d2).min(f_sf(ratio, d1, d2))).min(1.0);
    let va = sa.variance / na;
    let vb = sb.variance / nb;
    let t = (sa.mean - sb.mean) / (va + vb).sqrt();
    let df = (va + vb).powi(2) / (va * va / (na - 1.0) + vb * vb / (nb - 1.0));
    Ok(Comparison {
        sd_reduction_percent: 100.0 * (sa.std_dev - sb.std_dev) / sa.std_dev,
        cv_reduction_percent: 100.0 * (sa.cv_percent - sb.cv_percent) / sa.cv_percent,
        variance_ratio: ratio,
        f_test: TestResult {
            statistic: ratio,
            df1: d1,
            df2: d2,
            p_value: f_p,
        },
        levene: levene_like(a, b, sa.mean, sb.mean),
        brown_forsythe: levene_like(a, b, sa.median, sb.median),
        welch_t: TestResult {
            statistic: t,
            df1: df,
            df2: f64::NAN,
            p_value: t_two_sided(t, df),
        },
        a: sa,
        b: sb,
    })
}
