//! Box–Cox suggestion: the power λ minimising the residual SS of the model fitted
//! to the normalised transform y^(λ) = (y^λ − 1)/(λ ẏ^(λ−1)) (ln y · ẏ at λ = 0),
//! with an approximate 95 % interval, as Design-Expert's Box–Cox plot reads it.

use crate::doe::dist::t_quantile;
use crate::doe::error::DoeError;
use crate::doe::fit::{design_matrix, Observations};
use crate::doe::linalg::rss_estimable;
use crate::doe::model::Term;
use serde::{Deserialize, Serialize};

/// The Box–Cox result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoxCox {
    /// λ with the smallest residual SS on a grid −3…3 refined to 0.001.
    pub best_lambda: f64,
    pub ci_low: f64,
    pub ci_high: f64,
    /// ln(residual SS) at λ = 1 (no transform) and at the best λ.
    pub ln_rss_current: f64,
    pub ln_rss_best: f64,
    /// `none` when λ = 1 lies inside the interval; else the conventional power
    /// nearest the best λ (`inverse`, `inverse square root`, `log`, `square root`, `square`, …).
    pub recommendation: String,
    pub recommended_lambda: f64,
    /// ln(residual SS) against λ every 0.1 over −3…3, for the Box–Cox plot.
    #[serde(default)]
    pub curve: Vec<[f64; 2]>,
    /// ln of the residual SS that bounds the 95 % interval of λ (the plot's
    /// horizontal line).
    #[serde(default)]
    pub ln_rss_limit: f64,
}

fn rss_at(obs: &Observations, x: &[Vec<f64>], lambda: f64) -> f64 {
    let y = &obs.response;
    let n = y.len() as f64;
    let gm = (y.iter().map(|v| v.ln()).sum::<f64>() / n).exp();
    let z: Vec<f64> = y
        .iter()
        .map(|&v| {
            if lambda.abs() < 1e-12 {
                gm * v.ln()
            } else {
                (v.powf(lambda) - 1.0) / (lambda * gm.powf(lambda - 1.0))
            }
        })
        .collect();
    rss_estimable(x, &z).0
}

/// Box–Cox analysis for the model `terms` (intercept first). Needs y > 0.
pub fn box_cox(obs: &Observations, terms: &[Term]) -> Result<BoxCox, DoeError> {
    if obs.response.iter().any(|&v| v <= 0.0) {
        return Err(DoeError::Data(
            "Box–Cox needs a strictly positive response".into(),
        ));
    }
    let (x, nb) = design_matrix(obs, terms);
    let n = obs.response.len();
    let df = n.saturating_sub(terms.len() + nb).max(1) as f64;
    let grid: Vec<f64> = (0..=600).map(|i| -3.0 + i as f64 * 0.01).collect();
    let vals: Vec<f64> = grid.iter().map(|&l| rss_at(obs, &x, l)).collect();
    let (mut bi, mut bv) = (0, f64::INFINITY);
    for (i, &v) in vals.iter().enumerate() {
        if v < bv {
            bi = i;
            bv = v;
        }
    }
    // Golden-section refinement around the grid minimum.
    let (mut a, mut b) = (
        grid[bi.saturating_sub(1)],
        grid[(bi + 1).min(grid.len() - 1)],
    );
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let c = b - g * (b - a);
        let d = a + g * (b - a);
        if rss_at(obs, &x, c) < rss_at(obs, &x, d) {
            b = d;
        } else {
            a = c;
        }
    }
    let best = 0.5 * (a + b);
    let best_rss = rss_at(obs, &x, best).min(bv);
    let t = t_quantile(0.975, df);
    let limit = best_rss * (1.0 + t * t / df);
    let inside: Vec<f64> = grid
        .iter()
        .zip(&vals)
        .filter(|(_, &v)| v <= limit)
        .map(|(&l, _)| l)
        .collect();
    let ci_low = inside.first().cloned().unwrap_or(best);
    let ci_high = inside.last().cloned().unwrap_or(best);
    let common = [
        (-1.0, "inverse"),
        (-0.5, "inverse square root"),
        (0.0, "log"),
        (0.5, "square root"),
        (1.0, "none"),
        (2.0, "square"),
        (3.0, "cube"),
        (-2.0, "inverse square"),
        (-3.0, "inverse cube"),
    ];
    let (recommended_lambda, recommendation) = if ci_low <= 1.0 && 1.0 <= ci_high {
        (1.0, "none".to_string())
    } else {
        let (l, n) = common
            .iter()
            .min_by(|a, b| (a.0 - best).abs().total_cmp(&(b.0 - best).abs()))
            .cloned()
            .unwrap_or((1.0, "none"));
        (l, n.to_string())
    };
    Ok(BoxCox {
        best_lambda: best,
        ci_low,
        ci_high,
        ln_rss_current: rss_at(obs, &x, 1.0).ln(),
        ln_rss_best: best_rss.ln(),
        recommendation,
        recommended_lambda,
        curve: grid
            .iter()
            .zip(&vals)
            .step_by(10)
            .map(|(&l, &v)| [l, v.ln()])
            .collect(),
        ln_rss_limit: limit.ln(),
    })
}
