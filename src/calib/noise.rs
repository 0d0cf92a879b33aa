//! The noise model of one recorded channel (a load cell, a balance): what a
//! recording does that is not physics, estimated from the data and reported
//! as nuisance.
//!
//! The residual of a channel (recorded minus simulated, or a stretch where
//! the physics is flat: the pre-turn baseline, the late plateau) is
//!
//! ```text
//!   r(t) = tare + drift·t + u(t) + w
//! ```
//!
//! with `u` an Ornstein–Uhlenbeck process — the continuous-time AR(1), so
//! unevenly sampled recordings are handled exactly: corr(u(t), u(t+Δ)) =
//! exp(−Δ/τ), marginal SD `sigma_ar` — and `w` white noise of SD
//! `sigma_white`. Its exact Gaussian likelihood comes from a scalar Kalman
//! filter in O(n); the same filter whitens the residuals (each innovation
//! over its predicted SD: iid N(0, 1) under the model), and tare and drift,
//! being linear, are estimated by generalised least squares inside it.
//! The three variance parameters are found by maximum likelihood
//! (Nelder–Mead on their logarithms).

use crate::doe::optimize::nelder_mead;
use serde::Serialize;

/// The fitted noise of one channel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NoiseModel {
    /// Constant offset (the tare left in the reading), in the channel's unit.
    pub tare: f64,
    /// Linear drift, unit per second.
    pub drift_per_s: f64,
    /// SD of the white part.
    pub sigma_white: f64,
    /// Marginal SD of the correlated (AR(1)) part.
    pub sigma_ar: f64,
    /// Correlation time of the AR(1) part, s.
    pub tau_s: f64,
}

/// Which mean terms a fit estimates (the others stay 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MeanTerms {
    pub tare: bool,
    pub drift: bool,
}

/// A noise model fitted to one series, with its likelihood.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NoiseFit {
    pub model: NoiseModel,
    /// The AR(1) coefficient at the series' median step, exp(−Δt/τ).
    pub ar1_rho: f64,
    /// Negative log-likelihood at the estimate.
    pub nll: f64,
    pub n: usize,
    /// The effective sample size of the series' mean under the model.
    pub n_eff: f64,
}

/// The Kalman filter's gains for one set of variance parameters on one time
/// base: the filter is linear in the data, so one pass of gains whitens any
/// number of series (the data and the mean's regressors).
struct Gains {
    phi: Vec<f64>,
    k: Vec<f64>,
    /// Innovation variances.
    f: Vec<f64>,
}

fn gains(t: &[f64], sigma_white: f64, sigma_ar: f64, tau: f64) -> Gains {
    let n = t.len();
    let (sw2, sa2) = (sigma_white * sigma_white, sigma_ar * sigma_ar);
    let (mut phi, mut k, mut f) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut p = sa2;
    for i in 0..n {
        let ph = if i == 0 {
            0.0
        } else {
            (-(t[i] - t[i - 1]) / tau).exp()
        };
        // predicted state variance: the stationary variance at the start
        let pm = if i == 0 {
            sa2
        } else {
            ph * ph * p + sa2 * (1.0 - ph * ph)
        };
        let fi = pm + sw2;
        let ki = if fi > 0.0 { pm / fi } else { 0.0 };
        p = (1.0 - ki) * pm;
        phi[i] = ph;
        k[i] = ki;
        f[i] = fi;
    }
    Gains { phi, k, f }
}

impl Gains {
    /// The series whose standardised innovations are `e` (the inverse of
    /// [`Gains::whiten`]): i.i.d. unit `e` give a draw of the model.
    fn color(&self, e: &[f64]) -> Vec<f64> {
        let mut x = 0.0;
        let mut out = Vec::with_capacity(e.len());
        for (i, ei) in e.iter().enumerate() {
            let xm = self.phi[i] * x;
            let nu = ei * self.f[i].sqrt();
            x = xm + self.k[i] * nu;
            out.push(xm + nu);
        }
        out
    }

    /// The standardised innovations of `y`.
    fn whiten(&self, y: &[f64]) -> Vec<f64> {
        let mut x = 0.0;
        let mut out = Vec::with_capacity(y.len());
        for (i, yi) in y.iter().enumerate() {
            let xm = self.phi[i] * x;
            let nu = yi - xm;
            x = xm + self.k[i] * nu;
            out.push(nu / self.f[i].sqrt());
        }
        out
    }

    fn half_log_det(&self) -> f64 {
        0.5 * self
            .f
            .iter()
            .map(|f| (2.0 * std::f64::consts::PI * f).ln())
            .sum::<f64>()
    }
}

/// Least squares of `y` on the columns `x`: coefficients (a column that
/// adds nothing, all zeros or a copy of others, gets 0).
pub fn least_squares(x: &[Vec<f64>], y: &[f64]) -> Vec<f64> {
    let k = x.len();
    if k == 0 {
        return Vec::new();
    }
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>();
    // one or two columns (tare, drift): the closed forms
    if k == 1 {
        let (sxx, sxy) = (dot(&x[0], &x[0]), dot(&x[0], y));
        return vec![if sxx > 0.0 { sxy / sxx } else { 0.0 }];
    }
    if k == 2 {
        let (a, b, d) = (dot(&x[0], &x[0]), dot(&x[0], &x[1]), dot(&x[1], &x[1]));
        let (u, v) = (dot(&x[0], y), dot(&x[1], y));
        let det = a * d - b * b;
        if det.abs() <= 1e-300 {
            return vec![if a > 0.0 { u / a } else { 0.0 }, 0.0];
        }
        return vec![(d * u - b * v) / det, (a * v - b * u) / det];
    }
    {
        // the common, well-posed case: Cholesky of the normal equations;
        // a near-singular one falls through to the eigen-decomposition
        let mut a = nalgebra::DMatrix::<f64>::zeros(k, k);
        let mut b = nalgebra::DVector::<f64>::zeros(k);
        for i in 0..k {
            b[i] = dot(&x[i], y);
            for j in 0..=i {
                let v = dot(&x[i], &x[j]);
                a[(i, j)] = v;
                a[(j, i)] = v;
            }
        }
        let diag_ok = (0..k).all(|i| a[(i, i)] > 0.0);
        if diag_ok {
            if let Some(c) = a.clone().cholesky() {
                let l = c.l();
                let min_l = (0..k)
                    .map(|i| l[(i, i)] / a[(i, i)].sqrt())
                    .fold(1.0, f64::min);
                if min_l > 1e-5 {
                    return c.solve(&b).iter().copied().collect();
                }
            }
        }
    }
    // normal equations, scaled to unit diagonal; an eigen-decomposition
    // drops the directions the data cannot resolve
    let d: Vec<f64> = x.iter().map(|c| dot(c, c).sqrt()).collect();
    let mut a = nalgebra::DMatrix::<f64>::zeros(k, k);
    let mut b = nalgebra::DVector::<f64>::zeros(k);
    for i in 0..k {
        if d[i] <= 0.0 {
            continue;
        }
        b[i] = dot(&x[i], y) / d[i];
        for j in 0..=i {
            if d[j] <= 0.0 {
                continue;
            }
            let v = dot(&x[i], &x[j]) / (d[i] * d[j]);
            a[(i, j)] = v;
            a[(j, i)] = v;
        }
    }
    let eig = nalgebra::SymmetricEigen::new(a);
    let top = eig.eigenvalues.iter().copied().fold(0.0_f64, f64::max);
    let mut z = nalgebra::DVector::<f64>::zeros(k);
    for (m, &l) in eig.eigenvalues.iter().enumerate() {
        if l > top * 1e-10 && l > 0.0 {
            let v = eig.eigenvectors.column(m);
            z += v * (v.dot(&b) / l);
        }
    }
    (0..k)
        .map(|i| if d[i] > 0.0 { z[i] / d[i] } else { 0.0 })
        .collect()
}

impl NoiseModel {
    fn mean(&self, t: f64) -> f64 {
        self.tare + self.drift_per_s * t
    }

    /// The residuals with the mean taken out, whitened: iid N(0, 1) when the
    /// model holds.
    pub fn whiten(&self, t: &[f64], r: &[f64]) -> Vec<f64> {
        let g = gains(t, self.sigma_white, self.sigma_ar, self.tau_s);
        let y: Vec<f64> = t.iter().zip(r).map(|(t, r)| r - self.mean(*t)).collect();
        g.whiten(&y)
    }

    /// The exact negative log-likelihood of the residuals `r` at times `t`.
    pub fn nll(&self, t: &[f64], r: &[f64]) -> f64 {
        let g = gains(t, self.sigma_white, self.sigma_ar, self.tau_s);
        let y: Vec<f64> = t.iter().zip(r).map(|(t, r)| r - self.mean(*t)).collect();
        let e = g.whiten(&y);
        0.5 * e.iter().map(|v| v * v).sum::<f64>() + g.half_log_det()
    }

    /// The covariance of two readings `dt` apart (`dt` = 0: the variance).
    pub fn covariance(&self, dt: f64) -> f64 {
        let ar = self.sigma_ar * self.sigma_ar * (-dt.abs() / self.tau_s).exp();
        if dt == 0.0 {
            ar + self.sigma_white * self.sigma_white
        } else {
            ar
        }
    }

    /// The effective sample size of the mean of readings at `t`: n² σ² / 1ᵀΣ1
    /// (n for white noise, fewer the longer the correlation lasts).
    pub fn effective_n(&self, t: &[f64]) -> f64 {
        let n = t.len();
        if n == 0 {
            return 0.0;
        }
        let var = self.covariance(0.0);
        let mut total = 0.0;
        for i in 0..n {
            total += var;
            for j in (i + 1)..n {
                let c = self.covariance(t[j] - t[i]);
                if c <= var * 1e-12 {
                    break;
                }
                total += 2.0 * c;
            }
        }
        if total <= 0.0 {
            return n as f64;
        }
        (n as f64).powi(2) * var / total
    }
}

/// For given variances: the mean terms (columns `cols`) by GLS, and the
/// negative log-likelihood of `r` with them taken out.
fn gls_profile(
    t: &[f64],
    r: &[f64],
    cols: &[Vec<f64>],
    sw: f64,
    sa: f64,
    tau: f64,
) -> (Vec<f64>, f64) {
    let n = t.len();
    let g = gains(t, sw, sa, tau);
    let yw = g.whiten(r);
    let xw: Vec<Vec<f64>> = cols.iter().map(|c| g.whiten(c)).collect();
    let beta = least_squares(&xw, &yw);
    let ss: f64 = (0..n)
        .map(|i| {
            let fit: f64 = xw.iter().zip(&beta).map(|(c, b)| c[i] * b).sum();
            (yw[i] - fit).powi(2)
        })
        .sum();
    (beta, 0.5 * ss + g.half_log_det())
}

/// The restricted-likelihood (REML) term of the noise's variances under the
/// mean `cols`: ½ ln det(X̃ᵀX̃) of the whitened columns X̃ (a pseudo-determinant
/// over the directions the columns span). Added to the profile likelihood it
/// takes out the bias the fitted mean puts into the variances: a mean with
/// many columns (window levels, steps) absorbs slow noise, and maximum
/// likelihood then shortens the correlation time and shrinks the variances.
fn reml_term(t: &[f64], cols: &[Vec<f64>], sw: f64, sa: f64, tau: f64) -> f64 {
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>();
    let g = gains(t, sw, sa, tau);
    let xw: Vec<Vec<f64>> = cols.iter().map(|c| g.whiten(c)).collect();
    let k = xw.len();
    let d: Vec<f64> = xw.iter().map(|c| dot(c, c).sqrt()).collect();
    let mut a = nalgebra::DMatrix::<f64>::zeros(k, k);
    for i in 0..k {
        for j in 0..=i {
            if d[i] > 0.0 && d[j] > 0.0 {
                let v = dot(&xw[i], &xw[j]) / (d[i] * d[j]);
                a[(i, j)] = v;
                a[(j, i)] = v;
            }
        }
    }
    let eig = nalgebra::SymmetricEigen::new(a);
    let top = eig.eigenvalues.iter().copied().fold(0.0_f64, f64::max);
    let logdet: f64 = eig
        .eigenvalues
        .iter()
        .filter(|&&l| l > top * 1e-10 && l > 0.0)
        .map(|l| l.ln())
        .sum::<f64>()
        + d.iter()
            .filter(|v| **v > 0.0)
            .map(|v| 2.0 * v.ln())
            .sum::<f64>();
    0.5 * logdet
}

impl NoiseModel {
    /// The negative log-likelihood of residuals `r` at `t` under this
    /// model's variances, with tare and drift (as `terms` asks) fitted by
    /// GLS: the likelihood of a fixed noise that a misfit cannot bend.
    pub fn profile_nll(&self, t: &[f64], r: &[f64], terms: MeanTerms) -> f64 {
        let mut cols: Vec<Vec<f64>> = Vec::new();
        if terms.tare {
            cols.push(vec![1.0; t.len()]);
        }
        if terms.drift {
            cols.push(t.to_vec());
        }
        gls_profile(t, r, &cols, self.sigma_white, self.sigma_ar, self.tau_s).1
    }

    /// Under this model's variances (its tare and drift ignored): the
    /// coefficients of the mean columns `cols` by GLS and the negative
    /// log-likelihood of `r` with them taken out.
    pub fn gls(&self, t: &[f64], r: &[f64], cols: &[Vec<f64>]) -> (Vec<f64>, f64) {
        gls_profile(t, r, cols, self.sigma_white, self.sigma_ar, self.tau_s)
    }

    /// The whitening filter of this model's variances on the time base `t`:
    /// [`Whitener::apply`] turns a series into its standardised innovations.
    pub fn whitener(&self, t: &[f64]) -> Whitener {
        Whitener(gains(t, self.sigma_white, self.sigma_ar, self.tau_s))
    }
}

/// A whitening filter for one time base (linear: whitening a sum is the sum
/// of the whitened parts).
pub struct Whitener(Gains);

impl Whitener {
    pub fn apply(&self, y: &[f64]) -> Vec<f64> {
        self.0.whiten(y)
    }

    /// The series whose whitened form is `e` (the inverse of `apply`).
    pub fn color(&self, e: &[f64]) -> Vec<f64> {
        self.0.color(e)
    }

    /// The log-determinant part of the Gaussian negative log-likelihood.
    pub fn half_log_det(&self) -> f64 {
        self.0.half_log_det()
    }
}

/// Fits the noise model to the residuals `r` at times `t` (strictly
/// increasing; at least 8 points): tare and drift as `terms` asks (by GLS),
/// the variances by maximum likelihood.
pub fn estimate(t: &[f64], r: &[f64], terms: MeanTerms) -> Result<NoiseFit, String> {
    estimate_with(t, r, terms, None)
}

/// [`estimate`] with the correlation time at most `max_tau` (an
/// instrument's noise is short-correlated: capped, a smooth misfit cannot
/// pass for red noise).
pub fn estimate_with(
    t: &[f64],
    r: &[f64],
    terms: MeanTerms,
    max_tau: Option<f64>,
) -> Result<NoiseFit, String> {
    let mut cols: Vec<Vec<f64>> = Vec::new();
    if terms.tare {
        cols.push(vec![1.0; t.len()]);
    }
    if terms.drift {
        cols.push(t.to_vec());
    }
    let fit = estimate_columns(t, r, &cols, max_tau)?;
    let mut it = fit.beta.iter().copied();
    let tare = if terms.tare {
        it.next().unwrap_or(0.0)
    } else {
        0.0
    };
    let drift = if terms.drift {
        it.next().unwrap_or(0.0)
    } else {
        0.0
    };
    let model = NoiseModel {
        tare,
        drift_per_s: drift,
        ..fit.model
    };
    Ok(NoiseFit {
        model,
        ar1_rho: fit.ar1_rho,
        nll: fit.nll,
        n: fit.n,
        n_eff: model.effective_n(t),
    })
}

/// A noise fit with any mean columns: the variances by maximum likelihood,
/// the columns' coefficients by GLS inside it.
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnsFit {
    /// The variances (tare and drift 0: the columns carry the mean).
    pub model: NoiseModel,
    /// One coefficient per column.
    pub beta: Vec<f64>,
    pub ar1_rho: f64,
    pub nll: f64,
    pub n: usize,
}

/// Fits the noise model to `r` at `t` with the mean `cols · beta` (any
/// number of columns, each as long as `t`), the correlation time at most
/// `max_tau`.
pub fn estimate_columns(
    t: &[f64],
    r: &[f64],
    cols: &[Vec<f64>],
    max_tau: Option<f64>,
) -> Result<ColumnsFit, String> {
    fit_columns(t, r, cols, max_tau, None, false)
}

/// [`estimate_columns`] by restricted maximum likelihood (REML,
/// [`reml_term`]), started from `start`'s variances when given (a bootstrap
/// draw of a fitted model: one shorter simplex search instead of three):
/// for a mean of many columns, whose fit would otherwise take slow noise for
/// signal. `nll` stays the profile likelihood.
pub fn estimate_columns_reml_from(
    t: &[f64],
    r: &[f64],
    cols: &[Vec<f64>],
    max_tau: Option<f64>,
    start: Option<&NoiseModel>,
) -> Result<ColumnsFit, String> {
    fit_columns(t, r, cols, max_tau, start, true)
}

/// One series of a pooled noise fit: its times, residual and mean columns.
#[derive(Clone, Copy)]
pub struct Series<'a> {
    pub t: &'a [f64],
    pub r: &'a [f64],
    pub cols: &'a [Vec<f64>],
}

/// A noise fit shared by several series (the recordings of one
/// instrument): one slow (AR(1)) part, the white part each series' own or
/// shared too, each series' mean columns by GLS.
#[derive(Debug, Clone, PartialEq)]
pub struct PooledFit {
    /// Per series (equal but for the white SD when that is each's own).
    pub models: Vec<NoiseModel>,
    /// Per series, one coefficient per column.
    pub beta: Vec<Vec<f64>>,
    /// The summed REML cost at the estimate (profile likelihood plus the
    /// REML term): what a likelihood ratio against separate fits compares.
    pub reml_cost: f64,
}

/// The REML cost of `r` at `t` with the mean `cols` under `m`'s variances:
/// the profile negative log-likelihood plus ½ ln det of the whitened
/// columns. Separate fits and a pooled one are compared on it (the same
/// mean in both, so restricted likelihoods are comparable).
pub fn reml_cost(m: &NoiseModel, t: &[f64], r: &[f64], cols: &[Vec<f64>]) -> f64 {
    let (sw, sa, tau) = (m.sigma_white, m.sigma_ar, m.tau_s);
    gls_profile(t, r, cols, sw, sa, tau).1 + reml_term(t, cols, sw, sa, tau)
}

/// The noise shared by `series` by REML (their costs summed): the slow
/// part's SD and correlation time (at most `max_tau`) shared, the white SD
/// each series' own when `own_white` (it carries what is not the
/// instrument's: handling outliers too small to drop, a misfit at the
/// turn); started from `start` (one model per series) when given.
pub fn estimate_pooled_reml(
    series: &[Series],
    max_tau: Option<f64>,
    own_white: bool,
    start: Option<&[NoiseModel]>,
) -> Result<PooledFit, String> {
    let SeriesFit { models, beta, .. } = fit_series(series, max_tau, own_white, start, true)?;
    let reml_cost = series
        .iter()
        .zip(&models)
        .map(|(s, m)| reml_cost(m, s.t, s.r, s.cols))
        .sum();
    Ok(PooledFit {
        models,
        beta,
        reml_cost,
    })
}

fn fit_columns(
    t: &[f64],
    r: &[f64],
    cols: &[Vec<f64>],
    max_tau: Option<f64>,
    start: Option<&NoiseModel>,
    reml: bool,
) -> Result<ColumnsFit, String> {
    let SeriesFit {
        models,
        mut beta,
        nll,
        dt_med,
    } = fit_series(
        &[Series { t, r, cols }],
        max_tau,
        false,
        start.map(std::slice::from_ref),
        reml,
    )?;
    let model = models[0];
    Ok(ColumnsFit {
        model,
        beta: beta.pop().unwrap_or_default(),
        ar1_rho: (-dt_med[0] / model.tau_s).exp(),
        nll,
        n: t.len(),
    })
}

/// Checks one series and gives its start: the log-SDs and log-τ of ordinary
/// least squares' residuals, its variance, smallest and median step, span.
fn series_start(s: &Series) -> Result<([f64; 3], f64, f64, f64, f64), String> {
    let (t, r, cols) = (s.t, s.r, s.cols);
    let n = t.len();
    if n != r.len() {
        return Err(format!("{} times but {} values", n, r.len()));
    }
    if n < 8 {
        return Err(format!(
            "{n} points are too few to estimate a noise model (8 or more)"
        ));
    }
    if let Some(i) = (1..n).find(|&i| t[i] <= t[i - 1]) {
        return Err(format!(
            "time must increase: t[{i}] = {} follows {}",
            t[i],
            t[i - 1]
        ));
    }
    if t.iter().chain(r).any(|v| !v.is_finite()) {
        return Err("a time or value is not finite".into());
    }
    if cols.iter().any(|c| c.len() != n) {
        return Err("a mean column differs in length from the series".into());
    }
    // the start: ordinary least squares, the residuals' variance and lag-1 correlation
    let beta0 = least_squares(cols, r);
    let res0: Vec<f64> = (0..n)
        .map(|i| r[i] - cols.iter().zip(&beta0).map(|(c, b)| c[i] * b).sum::<f64>())
        .collect();
    let mean0 = res0.iter().sum::<f64>() / n as f64;
    let var0 = res0.iter().map(|v| (v - mean0).powi(2)).sum::<f64>() / n as f64;
    // exactly a line up to rounding (the least squares leaves ~1e-16)
    let scale = r.iter().map(|v| v * v).sum::<f64>() / n as f64;
    if var0 <= 0.0 || var0 <= scale * 1e-24 {
        return Err("the series is exactly a straight line: no noise to model".into());
    }
    let lag1 = res0
        .windows(2)
        .map(|w| (w[0] - mean0) * (w[1] - mean0))
        .sum::<f64>()
        / (n as f64 * var0);
    let mut dts: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    dts.sort_by(f64::total_cmp);
    let dt_med = dts[dts.len() / 2];
    let span = t[n - 1] - t[0];
    let rho0 = lag1.clamp(0.05, 0.95);
    let x0 = [
        (var0 * (1.0 - rho0)).max(var0 * 1e-4).sqrt().ln(),
        (var0 * rho0).sqrt().ln(),
        -dt_med / rho0.ln(),
    ];
    Ok((x0, var0, dts[0], dt_med, span))
}

/// [`fit_series`]' answer: per series its model, its columns' coefficients
/// and its median time step; the summed profile negative log-likelihood.
struct SeriesFit {
    models: Vec<NoiseModel>,
    beta: Vec<Vec<f64>>,
    nll: f64,
    dt_med: Vec<f64>,
}

/// The variances shared by `series` (their costs summed; the white SD each
/// series' own when `own_white`), each series' columns by GLS.
fn fit_series(
    series: &[Series],
    max_tau: Option<f64>,
    own_white: bool,
    start: Option<&[NoiseModel]>,
    reml: bool,
) -> Result<SeriesFit, String> {
    if series.is_empty() {
        return Err("no series to fit a noise model to".into());
    }
    if start.is_some_and(|s| s.len() != series.len()) {
        return Err("one start per series".into());
    }
    let starts: Vec<_> = series.iter().map(series_start).collect::<Result<_, _>>()?;
    let k = starts.len();
    let kf = k as f64;
    let n: usize = series.iter().map(|s| s.t.len()).sum();
    let var0 = starts.iter().map(|s| s.1).sum::<f64>() / kf;
    let dt_min = starts.iter().map(|s| s.2).fold(f64::INFINITY, f64::min);
    let span = starts.iter().map(|s| s.4).fold(f64::INFINITY, f64::min);
    let hi_tau = max_tau.map_or(span * 10.0, |m| m.min(span * 10.0).max(dt_min));
    // the parameters: the white SD(s), the slow SD, the correlation time
    // (logarithms); one white SD per series when each has its own
    let nw = if own_white { k } else { 1 };
    let mut x0: Vec<f64> = if own_white {
        starts.iter().map(|s| s.0[0]).collect()
    } else {
        vec![starts.iter().map(|s| s.0[0]).sum::<f64>() / kf]
    };
    x0.push(starts.iter().map(|s| s.0[1]).sum::<f64>() / kf);
    x0.push(starts.iter().map(|s| s.0[2].min(hi_tau).ln()).sum::<f64>() / kf);
    // the parameters' box: SDs from 1e-6 to 10 of the data's, τ from a tenth
    // of the smallest step to ten times the span
    let sd = var0.sqrt();
    let (lo_s, hi_s) = ((sd * 1e-6).ln(), (sd * 10.0).ln());
    let (lo_t, hi_t) = ((dt_min / 10.0).ln(), hi_tau.ln());
    let bounds = |j: usize| {
        if j == nw + 1 {
            (lo_t, hi_t)
        } else {
            (lo_s, hi_s)
        }
    };
    // series i's (σ_white, σ_ar, τ) at x
    let unpack = |x: &[f64], i: usize| {
        let w = if own_white { i } else { 0 };
        (
            x[w].clamp(lo_s, hi_s).exp(),
            x[nw].clamp(lo_s, hi_s).exp(),
            x[nw + 1].clamp(lo_t, hi_t).exp(),
        )
    };
    let cost = |x: &[f64]| {
        let mut nll = 0.0;
        for (i, s) in series.iter().enumerate() {
            let (sw, sa, tau) = unpack(x, i);
            nll += gls_profile(s.t, s.r, s.cols, sw, sa, tau).1;
            if reml {
                nll += reml_term(s.t, s.cols, sw, sa, tau);
            }
        }
        // outside the box the cost grows, so the simplex comes back
        let out: f64 = x
            .iter()
            .enumerate()
            .map(|(j, v)| {
                let (lo, hi) = bounds(j);
                (v - v.clamp(lo, hi)).abs()
            })
            .sum();
        if nll.is_finite() {
            nll + out * n as f64
        } else {
            f64::MAX
        }
    };
    // the fit at the simplex's best point
    let finish = |x: &[f64]| {
        let mut betas = Vec::with_capacity(k);
        let mut models = Vec::with_capacity(k);
        let mut nll = 0.0;
        for (i, s) in series.iter().enumerate() {
            let (sw, sa, tau) = unpack(x, i);
            let (beta, v) = gls_profile(s.t, s.r, s.cols, sw, sa, tau);
            betas.push(beta);
            nll += v;
            models.push(NoiseModel {
                tare: 0.0,
                drift_per_s: 0.0,
                sigma_white: sw,
                sigma_ar: sa,
                tau_s: tau,
            });
        }
        SeriesFit {
            models,
            beta: betas,
            nll,
            dt_med: starts.iter().map(|s| s.3).collect(),
        }
    };
    // a larger simplex needs more steps to settle
    let iters = |base: usize| base * (x0.len() + 1) / 4;
    if let Some(ms) = start {
        let floor = |v: f64| v.max(sd * 1e-6).ln();
        let mut xs: Vec<f64> = if own_white {
            ms.iter().map(|m| floor(m.sigma_white)).collect()
        } else {
            vec![floor(ms[0].sigma_white)]
        };
        xs.push(floor(ms[0].sigma_ar));
        xs.push(ms[0].tau_s.min(hi_tau).ln());
        let (x, _) = nelder_mead(&cost, &xs, 0.3, iters(150));
        return Ok(finish(&x));
    }
    // two restarts from the best point shake the simplex out of a flat ridge
    let (mut x, mut best) = nelder_mead(&cost, &x0, 0.7, iters(400));
    for _ in 0..2 {
        let (x2, v2) = nelder_mead(&cost, &x, 0.3, iters(400));
        if v2 < best - 1e-9 {
            x = x2;
            best = v2;
        } else {
            break;
        }
    }
    Ok(finish(&x))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use nalgebra::{DMatrix, DVector};

    fn normal(rng: &mut Rng) -> f64 {
        // Box–Muller
        let (u1, u2) = (rng.uniform().max(1e-300), rng.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }

    /// Readings from the model, drawn as an OU process sampled exactly.
    fn draw(m: &NoiseModel, t: &[f64], seed: u64) -> Vec<f64> {
        let mut rng = Rng::new(seed);
        let mut u = m.sigma_ar * normal(&mut rng);
        let mut out = Vec::new();
        for (i, &ti) in t.iter().enumerate() {
            if i > 0 {
                let phi = (-(ti - t[i - 1]) / m.tau_s).exp();
                u = phi * u + m.sigma_ar * (1.0 - phi * phi).sqrt() * normal(&mut rng);
            }
            out.push(m.tare + m.drift_per_s * ti + u + m.sigma_white * normal(&mut rng));
        }
        out
    }

    #[test]
    fn reml_takes_out_the_bias_a_mean_of_many_columns_puts_into_the_noise() {
        // a 300 s load-cell record at 1 Hz (white 5 mg, AR(1) 7 mg, 9.5 s)
        // under a mean of a level per window (12 columns) and a drift, as a
        // diagnosis fits it: maximum likelihood shortens the correlation
        // time; REML's median over 24 records comes much nearer the truth
        let m = NoiseModel {
            tare: 0.0,
            drift_per_s: 0.0,
            sigma_white: 0.005,
            sigma_ar: 0.007,
            tau_s: 9.5,
        };
        let t: Vec<f64> = (0..330).map(|i| i as f64).collect();
        let edges = [
            0.0, 30.0, 32.0, 34.0, 38.0, 45.0, 55.0, 75.0, 110.0, 165.0, 250.0,
        ];
        let mut cols: Vec<Vec<f64>> = vec![vec![1.0; t.len()], t.clone()];
        for w in edges.windows(2) {
            cols.push(
                t.iter()
                    .map(|&x| f64::from(x >= w[0] && x < w[1]))
                    .collect(),
            );
        }
        let median = |mut v: Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let (mut ml, mut reml) = (Vec::new(), Vec::new());
        for seed in 0..24 {
            let r = draw(&m, &t, 100 + seed);
            ml.push(
                estimate_columns(&t, &r, &cols, Some(100.0))
                    .unwrap()
                    .model
                    .tau_s,
            );
            reml.push(
                estimate_columns_reml_from(&t, &r, &cols, Some(100.0), None)
                    .unwrap()
                    .model
                    .tau_s,
            );
        }
        let (ml, reml) = (median(ml), median(reml));
        eprintln!("median tau: ML {ml:.2} s, REML {reml:.2} s (truth 9.5 s)");
        assert!(
            (reml - 9.5).abs() < 0.5 * (ml - 9.5).abs(),
            "ML {ml}, REML {reml}"
        );
    }

    #[test]
    fn the_filters_likelihood_is_the_dense_gaussian_one() {
        // uneven times; the reference: the multivariate normal density with
        // the full covariance matrix, by Cholesky (nalgebra)
        let mut rng = Rng::new(3);
        let mut t = vec![0.0];
        for _ in 1..60 {
            let last = *t.last().unwrap();
            t.push(last + rng.range(0.01, 0.5));
        }
        let m = NoiseModel {
            tare: 0.3,
            drift_per_s: -0.02,
            sigma_white: 0.05,
            sigma_ar: 0.2,
            tau_s: 0.8,
        };
        let r = draw(&m, &t, 11);
        let n = t.len();
        let cov = DMatrix::from_fn(n, n, |i, j| m.covariance(t[i] - t[j]));
        let y = DVector::from_fn(n, |i, _| r[i] - m.tare - m.drift_per_s * t[i]);
        let ch = cov.cholesky().expect("positive definite");
        let z = ch.l().solve_lower_triangular(&y).unwrap();
        let logdet: f64 = 2.0 * ch.l().diagonal().iter().map(|d| d.ln()).sum::<f64>();
        let dense = 0.5 * (z.dot(&z) + logdet + n as f64 * (2.0 * std::f64::consts::PI).ln());
        let kalman = m.nll(&t, &r);
        assert!(
            (kalman - dense).abs() < 1e-9 * dense.abs().max(1.0),
            "{kalman} vs {dense}"
        );
        // whitened: the same quadratic form
        let e = m.whiten(&t, &r);
        let q: f64 = e.iter().map(|v| v * v).sum();
        assert!((q - z.dot(&z)).abs() < 1e-9 * q, "{q} vs {}", z.dot(&z));
    }

    #[test]
    fn a_load_cell_s_noise_is_recovered_from_its_readings() {
        let truth = NoiseModel {
            tare: 0.010,
            drift_per_s: 2.0e-4,
            sigma_white: 0.002,
            sigma_ar: 0.005,
            tau_s: 1.0,
        };
        let t: Vec<f64> = (0..3000).map(|i| i as f64 * 0.1).collect();
        for seed in [5, 6, 7, 8] {
            let r = draw(&truth, &t, seed);
            let fit = estimate(
                &t,
                &r,
                MeanTerms {
                    tare: true,
                    drift: true,
                },
            )
            .unwrap();
            let m = fit.model;
            let rel = |a: f64, b: f64| (a - b).abs() / b;
            assert!(rel(m.sigma_white, 0.002) < 0.1, "{m:?}");
            assert!(rel(m.sigma_ar, 0.005) < 0.25, "{m:?}");
            assert!(rel(m.tau_s, 1.0) < 0.35, "{m:?}");
            // the mean terms within a few of their standard errors (the drift's
            // is about σ_ar·sqrt(2τ/T)/(T/sqrt(12)), 1e-5/s here)
            assert!((m.tare - 0.010).abs() < 0.004, "{m:?}");
            assert!((m.drift_per_s - 2.0e-4).abs() < 5e-5, "{m:?}");
            assert!((fit.ar1_rho - (-0.1f64).exp()).abs() < 0.05, "{fit:?}");
            // the fit is at least as likely as the truth
            assert!(fit.nll <= truth.nll(&t, &r) + 1e-6);
            // correlated readings count for fewer: n_eff well below n
            assert!(fit.n_eff < 0.2 * 3000.0 && fit.n_eff > 20.0, "{fit:?}");
        }
        let r = draw(&truth, &t, 5);
        // the true model's whitened residuals are iid N(0, 1)
        let e = truth.whiten(&t, &r);
        let mean = e.iter().sum::<f64>() / e.len() as f64;
        let var = e.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / e.len() as f64;
        let lag1 = e
            .windows(2)
            .map(|w| (w[0] - mean) * (w[1] - mean))
            .sum::<f64>()
            / (e.len() as f64 * var);
        assert!(mean.abs() < 0.06 && (var - 1.0).abs() < 0.08 && lag1.abs() < 0.06);
    }

    #[test]
    fn white_noise_is_found_white_and_every_reading_counts() {
        let truth = NoiseModel {
            tare: 0.0,
            drift_per_s: 0.0,
            sigma_white: 0.01,
            sigma_ar: 0.0,
            tau_s: 1.0,
        };
        let t: Vec<f64> = (0..1000).map(|i| i as f64 * 0.5).collect();
        let r = draw(&truth, &t, 9);
        let fit = estimate(
            &t,
            &r,
            MeanTerms {
                tare: true,
                drift: false,
            },
        )
        .unwrap();
        let m = fit.model;
        // the total SD is the white one; whatever the AR part keeps is small or uncorrelated
        let total = (m.sigma_white.powi(2) + m.sigma_ar.powi(2)).sqrt();
        assert!((total - 0.01).abs() < 0.001, "{m:?}");
        assert!(m.sigma_ar < 0.004 || fit.ar1_rho < 0.1, "{fit:?}");
        assert!(fit.n_eff > 800.0, "{fit:?}");
        assert_eq!(m.drift_per_s, 0.0);
    }

    #[test]
    fn colouring_inverts_whitening() {
        let t: Vec<f64> = (0..50)
            .map(|i| i as f64 * 0.7 + (i % 3) as f64 * 0.1)
            .collect();
        let m = NoiseModel {
            tare: 0.0,
            drift_per_s: 0.0,
            sigma_white: 0.3,
            sigma_ar: 1.1,
            tau_s: 4.0,
        };
        let y = draw(&m, &t, 9);
        let w = m.whitener(&t);
        let back = w.color(&w.apply(&y));
        for (a, b) in y.iter().zip(&back) {
            assert!((a - b).abs() < 1e-12);
        }
    }

    #[test]
    fn too_little_or_bad_data_is_refused() {
        let t: Vec<f64> = (0..5).map(f64::from).collect();
        let terms = MeanTerms {
            tare: true,
            drift: true,
        };
        assert!(estimate(&t, &[0.0; 5], terms)
            .unwrap_err()
            .contains("too few"));
        let t: Vec<f64> = (0..10).map(f64::from).collect();
        let line: Vec<f64> = t.iter().map(|x| 1.0 + 2.0 * x).collect();
        assert!(estimate(&t, &line, terms)
            .unwrap_err()
            .contains("straight line"));
        let mut back = t.clone();
        back[4] = 2.0;
        assert!(estimate(&back, &line, terms)
            .unwrap_err()
            .contains("increase"));
    }
}
