//! Least-squares fit of a response-surface model and everything Design-Expert
//! reports about it: ANOVA with Type III (partial) sums of squares, lack of fit,
//! fit statistics, coded coefficients with SE/t/p/CI/VIF, the equation in coded
//! and actual units, canonical analysis and residual diagnostics.
//!
//! The fit is data; rendering it (tables, JSON) is the caller's business.

use crate::doe::canonical;
use crate::doe::dist::{f_sf, t_quantile, t_two_sided};
use crate::doe::error::DoeError;
use crate::doe::linalg::{dependent_columns, ols, rss_estimable, Ols};
use crate::doe::model::{ModelSpec, Term};

mod observations;
mod result;

pub use observations::Observations;
pub use result::{
    actual_equation, AnovaRow, Coefficient, Equation, FitResult, FitStatistics, Prediction,
    RunDiagnostic,
};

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
