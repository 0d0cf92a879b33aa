//! Is there anything to fit? Two questions a response must answer before its
//! ANOVA and its optimum mean anything:
//!
//! - does it vary over the design at all ([`constant_value`])? A response whose
//!   range is zero, or inside rounding, has no ANOVA: every sum of squares is 0
//!   and every F is 0/0. [`crate::doe::analyze`] refuses it with
//!   [`DoeError::ConstantResponse`], so callers can report it as constant;
//! - is its range over the design larger than the replicate noise
//!   ([`noise_check`])? The replicated points (centre points) give the pure-error
//!   standard deviation s; `n` runs of pure noise span on average d₂(n)·s (d₂ the
//!   expected range of `n` standard normal samples, Tippett 1925). A response
//!   whose whole range is not above that is a surface fitted to noise.
//!
//! [`DoeError::ConstantResponse`]: crate::doe::DoeError::ConstantResponse

use crate::doe::fit::{pure_error, Observations};
use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, Normal};

/// A range at most this fraction of the largest |y| is rounding, not variation
/// (about 4.5e6 ulps: sums of hundreds of particle masses in another order
/// differ by far less).
pub const CONSTANT_RELATIVE_RANGE: f64 = 1e-9;

/// The value of a response that does not vary (range zero or inside rounding,
/// see [`CONSTANT_RELATIVE_RANGE`]); `None` when it varies or is empty.
pub fn constant_value(y: &[f64]) -> Option<f64> {
    let (lo, hi) = min_max(y)?;
    let scale = lo.abs().max(hi.abs());
    if hi == lo {
        Some(lo)
    } else if hi - lo <= CONSTANT_RELATIVE_RANGE * scale {
        Some(y.iter().sum::<f64>() / y.len() as f64)
    } else {
        None
    }
}

fn min_max(y: &[f64]) -> Option<(f64, f64)> {
    if y.is_empty() || y.iter().any(|v| !v.is_finite()) {
        return None;
    }
    Some(
        y.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            }),
    )
}

/// The expected range of `n` independent standard normal samples,
/// d₂(n) = ∫ 1 − Φ(x)ⁿ − (1 − Φ(x))ⁿ dx (d₂(2) = 2/√π = 1.1284, d₂(5) = 2.3259,
/// d₂(10) = 3.0775). 0 for n < 2.
pub fn expected_normal_range(n: usize) -> f64 {
    if n < 2 {
        return 0.0;
    }
    let Ok(norm) = Normal::new(0.0, 1.0) else {
        return f64::NAN;
    };
    let nf = n as i32;
    let f = |x: f64| {
        let p = norm.cdf(x);
        1.0 - p.powi(nf) - (1.0 - p).powi(nf)
    };
    // the integrand is below 1e-30 outside [-12, 12] for n ≤ 1e6
    simpson(f, -12.0, 12.0, 4800)
}

/// Composite Simpson's rule for ∫ₐᵇ f with `m` (even) intervals.
fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, m: usize) -> f64 {
    let h = (b - a) / m as f64;
    let mut s = f(a) + f(b);
    for i in 1..m {
        let x = a + i as f64 * h;
        s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(x);
    }
    s * h / 3.0
}

/// P(W ≤ w) for the range W of `n` independent standard normal samples,
/// n ∫ φ(x) (Φ(x + w) − Φ(x))ⁿ⁻¹ dx over [−12, 12].
pub fn normal_range_cdf(n: usize, w: f64) -> f64 {
    if n < 2 || w <= 0.0 {
        return if n < 2 { 1.0 } else { 0.0 };
    }
    let Ok(norm) = Normal::new(0.0, 1.0) else {
        return f64::NAN;
    };
    let k = n as i32 - 1;
    let f = |x: f64| {
        let phi = (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt();
        phi * (norm.cdf(x + w) - norm.cdf(x)).max(0.0).powi(k)
    };
    (n as f64 * simpson(f, -12.0, 12.0, 4800)).clamp(0.0, 1.0)
}

/// The `p` quantile of the range of `n` standard normal samples (bisection on
/// [`normal_range_cdf`]); 0 for n < 2.
pub fn normal_range_quantile(n: usize, p: f64) -> f64 {
    if n < 2 {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0f64, 20.0f64);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if normal_range_cdf(n, mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Whether a response's range over the design stands above its replicate noise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoiseCheck {
    /// Runs in the design.
    pub runs: usize,
    /// Distinct design points run more than once.
    pub replicated_points: usize,
    /// Degrees of freedom of pure error (runs − distinct points, less blocks).
    pub pure_error_df: usize,
    /// √(SS_pe / df_pe): the replicate noise; `None` without replicates.
    pub pure_error_sd: Option<f64>,
    /// max − min of the response over the design.
    pub response_range: f64,
    /// d₂(runs) · pure_error_sd: the range pure noise would span over as many runs.
    pub noise_range: Option<f64>,
    /// The 95 % quantile of that range (pure noise spans more in 1 case in 20).
    pub noise_range_95: Option<f64>,
    /// response_range / noise_range (`None` without replicates or with zero noise).
    pub range_over_noise: Option<f64>,
    /// True when the design's range is not larger than noise alone spans in
    /// 95 % of cases (`noise_range_95`): a range pure noise gives 1 time in 20
    /// or more often, so a surface fitted to it is a surface fitted to noise
    /// and its optimum is not a finding.
    pub noise_limited: bool,
    /// The replicates returned identical values (pure error 0 within rounding):
    /// they repeat one deterministic run and measure no noise.
    pub identical_replicates: bool,
    /// One plain sentence saying which case this is.
    pub verdict: String,
}

/// A number with four significant digits, in exponent form when far from 1.
fn sig(v: f64) -> String {
    if v == 0.0 || (1e-3..1e6).contains(&v.abs()) {
        format!("{v:.4}")
    } else {
        format!("{v:.4e}")
    }
}

/// Compares the response's range over the design with its replicate noise.
pub fn noise_check(obs: &Observations) -> NoiseCheck {
    let y = &obs.response;
    let n = y.len();
    let (lo, hi) = min_max(y).unwrap_or((0.0, 0.0));
    let range = hi - lo;
    let (groups, distinct) = obs.point_groups();
    let mut sizes = vec![0usize; distinct];
    for g in &groups {
        sizes[*g] += 1;
    }
    let replicated_points = sizes.iter().filter(|&&c| c > 1).count();
    let (ss_pe, df_pe) = if replicated_points > 0 {
        pure_error(obs)
    } else {
        (0.0, 0)
    };
    let scale = lo.abs().max(hi.abs());
    let sd = (df_pe > 0).then(|| (ss_pe.max(0.0) / df_pe as f64).sqrt());
    let identical = sd.is_some_and(|s| s <= CONSTANT_RELATIVE_RANGE * scale);
    let d2 = expected_normal_range(n);
    let noise_range = sd.map(|s| d2 * s);
    let q95 = normal_range_quantile(n, 0.95);
    let noise_range_95 = sd.map(|s| q95 * s);
    let range_over_noise = noise_range
        .filter(|&r| r > 0.0 && !identical)
        .map(|r| range / r);
    let noise_limited = !identical && noise_range_95.is_some_and(|r| range <= r);
    let verdict = match (sd, noise_range) {
        (None, _) | (_, None) => format!(
            "no replicated design points: the replicate noise is not measured, so nothing \
             shows whether the range over the design ({}) is more than noise",
            sig(range)
        ),
        _ if identical => format!(
            "the {replicated_points} replicated point(s) returned identical responses (pure error 0): \
             they repeat one deterministic run and measure no noise, so lack of fit and \
             significance are judged against the model residual only"
        ),
        (Some(s), Some(r)) if noise_limited => format!(
            "NOT ABOVE NOISE: the range over the design ({}) is {:.2} x what replicate \
             noise alone spans over {n} runs on average ({} = {d2:.3} x s, s = {}) and \
             within what it spans in 95 % of cases ({} = {q95:.3} x s): the surface is \
             fitted to noise and its optimum is not a finding (more replicates, a \
             larger bed or a wider factor range would tell)",
            sig(range),
            range / r,
            sig(r),
            sig(s),
            sig(q95 * s)
        ),
        (Some(s), Some(r)) => format!(
            "the range over the design ({}) is {:.2} x what replicate noise alone \
             spans over {n} runs ({} = {d2:.3} x s, s = {})",
            sig(range),
            range / r,
            sig(r),
            sig(s)
        ),
    };
    NoiseCheck {
        runs: n,
        replicated_points,
        pure_error_df: df_pe,
        pure_error_sd: sd,
        response_range: range,
        noise_range,
        noise_range_95,
        range_over_noise,
        noise_limited,
        identical_replicates: identical,
        verdict,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::doe::Factor;

    fn obs(runs: Vec<Vec<f64>>, y: Vec<f64>) -> Observations {
        let f = |n: &str| Factor {
            name: n.into(),
            unit: String::new(),
            low: -1.0,
            high: 1.0,
        };
        Observations::new(vec![f("A"), f("B")], runs, "y", y).unwrap()
    }

    #[test]
    fn constant_means_zero_range_or_rounding() {
        assert_eq!(constant_value(&[12.5, 12.5, 12.5]), Some(12.5));
        let r = constant_value(&[12.5, 12.5 * (1.0 + 1e-13), 12.5]).unwrap();
        assert!((r - 12.5).abs() < 1e-11);
        assert_eq!(constant_value(&[0.0, 0.0]), Some(0.0));
        assert_eq!(constant_value(&[12.5, 12.5001]), None);
        assert_eq!(constant_value(&[0.0, 1e-300]), None);
        assert_eq!(constant_value(&[]), None);
        assert_eq!(constant_value(&[1.0, f64::NAN]), None);
    }

    #[test]
    fn expected_range_matches_the_tables() {
        // Tippett's d2 (ASTM / Montgomery's control-chart tables)
        for (n, d2) in [
            (2, std::f64::consts::FRAC_2_SQRT_PI),
            (3, 1.692569),
            (5, 2.325929),
            (10, 3.077505),
        ] {
            let got = expected_normal_range(n);
            assert!((got - d2).abs() < 1e-5, "d2({n}) = {got}, table {d2}");
        }
        assert_eq!(expected_normal_range(1), 0.0);
    }

    #[test]
    fn range_quantiles_match_the_tables() {
        // n = 2: W = √2 |Z|, so the 95 % point is √2 · 1.959964
        let q2 = normal_range_quantile(2, 0.95);
        assert!(
            (q2 - std::f64::consts::SQRT_2 * 1.959964).abs() < 1e-5,
            "{q2}"
        );
        // upper 5 % points of the range (Pearson & Hartley, Biometrika Tables, table 22)
        for (n, q) in [(3, 3.31), (5, 3.86), (10, 4.47), (20, 5.01)] {
            let got = normal_range_quantile(n, 0.95);
            assert!((got - q).abs() < 0.01, "q95({n}) = {got}, table {q}");
        }
        // the CDF's mean is d2: ∫ (1 − F) dw
        let (h, mut mean) = (0.01, 0.0);
        for i in 0..1500 {
            mean += h * (1.0 - normal_range_cdf(5, (i as f64 + 0.5) * h));
        }
        assert!((mean - expected_normal_range(5)).abs() < 1e-4, "{mean}");
    }

    fn square(centre: &[f64], corners: [f64; 4]) -> Observations {
        let mut runs = vec![
            vec![-1.0, -1.0],
            vec![1.0, -1.0],
            vec![-1.0, 1.0],
            vec![1.0, 1.0],
        ];
        let mut y = corners.to_vec();
        for &c in centre {
            runs.push(vec![0.0, 0.0]);
            y.push(c);
        }
        obs(runs, y)
    }

    #[test]
    fn a_range_below_the_noise_is_flagged() {
        // centre replicates spread as much as the whole design
        let c = noise_check(&square(&[0.0, 1.0, -1.0, 0.5], [0.2, -0.3, 0.1, 0.4]));
        assert_eq!(c.replicated_points, 1);
        assert_eq!(c.pure_error_df, 3);
        assert!(c.noise_limited, "{c:?}");
        assert!(c.verdict.starts_with("NOT ABOVE NOISE"), "{}", c.verdict);
        // s of the centre points: mean 0.125, SS = 2.1875, s = sqrt(2.1875 / 3)
        let s = (2.1875f64 / 3.0).sqrt();
        assert!((c.pure_error_sd.unwrap() - s).abs() < 1e-12);
        assert!((c.noise_range.unwrap() - expected_normal_range(8) * s).abs() < 1e-12);
    }

    #[test]
    fn a_range_far_above_the_noise_is_not_flagged() {
        let c = noise_check(&square(&[5.0, 5.01, 4.99], [1.0, 9.0, 2.0, 8.0]));
        assert!(!c.noise_limited, "{c:?}");
        assert!(c.range_over_noise.unwrap() > 50.0);
    }

    #[test]
    fn identical_replicates_and_no_replicates_are_said_plainly() {
        let c = noise_check(&square(&[5.0, 5.0, 5.0], [1.0, 9.0, 2.0, 8.0]));
        assert!(c.identical_replicates && !c.noise_limited, "{c:?}");
        assert!(c.verdict.contains("identical"), "{}", c.verdict);
        let c = noise_check(&square(&[5.0], [1.0, 9.0, 2.0, 8.0]));
        assert_eq!(c.replicated_points, 0);
        assert!(c.pure_error_sd.is_none() && !c.noise_limited);
        assert!(c.verdict.starts_with("no replicated"), "{}", c.verdict);
    }
}
