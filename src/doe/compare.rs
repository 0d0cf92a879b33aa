//! Stability comparison of two sample sets (paper §3.3: peel strength of the
//! control and the bionic tape): mean, SD, CV, relative SD reduction, tests for
//! equal variance (F, Levene, Brown–Forsythe) and Welch's t test for the means.

use crate::doe::dist::{f_cdf, f_sf, t_quantile, t_two_sided};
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
    /// How far b's mean lies from a's, with 95 % confidence intervals.
    pub mean_change: MeanChange,
}

/// The change of the mean from sample a (the baseline) to sample b, with
/// confidence intervals at `level`: the difference by Welch's t interval, and
/// the ratio b/a (and the change in % of a's mean) by Fieller's theorem, whose
/// variance of `mean_b − ρ·mean_a` takes Satterthwaite's degrees of freedom.
/// Fieller's interval is bounded only when a's mean is clearly away from zero
/// (`mean_a² > t²·SE_a²`); otherwise `ratio_ci` and `change_percent_ci` are
/// absent: the baseline is too noisy (or too near zero) for a relative change.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeanChange {
    pub level: f64,
    /// mean_b − mean_a.
    pub difference: f64,
    /// Welch's interval of the difference.
    pub difference_ci: [f64; 2],
    /// Welch–Satterthwaite degrees of freedom of the difference.
    pub difference_df: f64,
    /// mean_b / mean_a (absent when mean_a is 0).
    pub ratio: Option<f64>,
    pub ratio_ci: Option<[f64; 2]>,
    /// 100 · (mean_b − mean_a) / mean_a.
    pub change_percent: Option<f64>,
    pub change_percent_ci: Option<[f64; 2]>,
}

/// Welch–Satterthwaite degrees of freedom of `va + vb` (each a variance of a
/// mean, with `da`, `db` degrees of freedom).
fn satterthwaite(va: f64, da: f64, vb: f64, db: f64) -> f64 {
    let num = (va + vb).powi(2);
    let den = va * va / da + vb * vb / db;
    if den > 0.0 {
        num / den
    } else {
        da + db
    }
}

/// [`MeanChange`] of b against a at confidence `level` (0 < level < 1).
pub fn mean_change(a: &SampleSummary, b: &SampleSummary, level: f64) -> MeanChange {
    let (na, nb) = (a.n as f64, b.n as f64);
    let (va, vb) = (a.variance / na, b.variance / nb);
    let q = 0.5 + 0.5 * level;
    let difference = b.mean - a.mean;
    let df = satterthwaite(va, na - 1.0, vb, nb - 1.0);
    let half = t_quantile(q, df) * (va + vb).sqrt();
    let ratio = (a.mean != 0.0).then(|| b.mean / a.mean);
    // Fieller: the ρ with (m_b − ρ m_a)² ≤ t² (v_b + ρ² v_a), i.e.
    // ρ² (m_a² − t² v_a) − 2 ρ m_a m_b + (m_b² − t² v_b) ≤ 0
    let ratio_ci = ratio.and_then(|r| {
        let t = t_quantile(q, satterthwaite(r * r * va, na - 1.0, vb, nb - 1.0));
        let t2 = t * t;
        let qa = a.mean * a.mean - t2 * va;
        if qa.is_nan() || qa <= 0.0 {
            return None;
        }
        let qb = a.mean * b.mean;
        let qc = b.mean * b.mean - t2 * vb;
        let disc = qb * qb - qa * qc;
        let root = disc.max(0.0).sqrt();
        Some([(qb - root) / qa, (qb + root) / qa])
    });
    MeanChange {
        level,
        difference,
        difference_ci: [difference - half, difference + half],
        difference_df: df,
        ratio,
        ratio_ci,
        change_percent: ratio.map(|r| 100.0 * (r - 1.0)),
        change_percent_ci: ratio_ci.map(|[l, h]| [100.0 * (l - 1.0), 100.0 * (h - 1.0)]),
    }
}

/// The median of a sample (the mean of the middle two for an even count).
pub fn median(v: &[f64]) -> f64 {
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
        mean_change: mean_change(&sa, &sb, 0.95),
        a: sa,
        b: sb,
    })
}
