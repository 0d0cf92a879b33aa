//! A Gaussian-process emulator of one observable over the unit cube of the
//! free parameters: the cheap stand-in for DEM runs that calibration
//! searches, with its own uncertainty.
//!
//! ```text
//!   y(u) = β + f(u) + ε,   f ~ GP(0, σf² exp(−½ Σ_j (Δu_j/ℓ_j)²)),   ε ~ N(0, σn²)
//! ```
//!
//! `h` is a constant trend, estimated by generalised least squares
//! (universal kriging, so the trend's own uncertainty is in the predictive
//! variance).
//! The nugget `σn²` is the run-to-run scatter a DEM run shows at nearly the
//! same parameters (its chaos, its particle placement): it is estimated, and
//! reported as the simulation's noise. The length scales, `σf²` and `σn²`
//! maximise the restricted (REML) likelihood, Nelder–Mead on their logs from
//! a few starts. Outputs are standardised before the fit.

use crate::doe::optimize::nelder_mead;
use nalgebra::{DMatrix, DVector};

/// Length scales are kept inside this range (unit-cube coordinates).
const ELL_RANGE: (f64, f64) = (0.03, 20.0);
/// The nugget relative to the signal variance is kept inside this range.
const NUGGET_RANGE: (f64, f64) = (1e-8, 10.0);

/// Hyper-parameters of a fitted emulator (standardised units).
#[derive(Debug, Clone, PartialEq)]
pub struct Hyper {
    pub length: Vec<f64>,
    pub signal_var: f64,
    pub nugget_var: f64,
}

/// A fitted emulator.
#[derive(Debug, Clone)]
pub struct Gp {
    x: Vec<Vec<f64>>,
    hyper: Hyper,
    y_mean: f64,
    y_scale: f64,
    chol: nalgebra::Cholesky<f64, nalgebra::Dyn>,
    /// K⁻¹(y − Hβ)
    alpha: DVector<f64>,
    beta: DVector<f64>,
    /// K⁻¹H
    kinv_h: DMatrix<f64>,
    /// (HᵀK⁻¹H)⁻¹
    hkh_inv: DMatrix<f64>,
}

/// A prediction: the latent mean and variance (the nugget excluded).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    pub mean: f64,
    pub var: f64,
}

/// The trend's basis: a constant. (A linear trend was tried: with a sharp
/// likelihood its spurious slope along a parameter the runs do not depend
/// on moved the deviance by more than an interval's threshold.)
fn basis(_u: &[f64]) -> Vec<f64> {
    vec![1.0]
}

fn kernel(a: &[f64], b: &[f64], hp: &Hyper) -> f64 {
    let s: f64 = a
        .iter()
        .zip(b)
        .zip(&hp.length)
        .map(|((x, y), l)| ((x - y) / l).powi(2))
        .sum();
    hp.signal_var * (-0.5 * s).exp()
}

struct Solved {
    chol: nalgebra::Cholesky<f64, nalgebra::Dyn>,
    alpha: DVector<f64>,
    beta: DVector<f64>,
    kinv_h: DMatrix<f64>,
    hkh_inv: DMatrix<f64>,
    /// The negative restricted log-likelihood.
    nrll: f64,
}

fn solve(x: &[Vec<f64>], y: &DVector<f64>, hp: &Hyper) -> Option<Solved> {
    let n = x.len();
    let k = DMatrix::from_fn(n, n, |i, j| {
        kernel(&x[i], &x[j], hp) + if i == j { hp.nugget_var } else { 0.0 }
    });
    let p = basis(&x[0]).len();
    let h = DMatrix::from_fn(n, p, |i, j| basis(&x[i])[j]);
    let chol = k.cholesky()?;
    let kinv_h = chol.solve(&h);
    let hkh = h.transpose() * &kinv_h;
    let hkh_chol = hkh.clone().cholesky()?;
    let hkh_inv = hkh_chol.inverse();
    let beta = &hkh_inv * (kinv_h.transpose() * y);
    let r = y - &h * &beta;
    let alpha = chol.solve(&r);
    let logdet_k: f64 = 2.0 * chol.l().diagonal().iter().map(|v| v.ln()).sum::<f64>();
    let logdet_h: f64 = 2.0 * hkh_chol.l().diagonal().iter().map(|v| v.ln()).sum::<f64>();
    let nrll = 0.5 * (r.dot(&alpha) + logdet_k + logdet_h);
    nrll.is_finite().then_some(Solved {
        chol,
        alpha,
        beta,
        kinv_h,
        hkh_inv,
        nrll,
    })
}

fn hyper_of(z: &[f64], d: usize) -> Hyper {
    let clamp = |v: f64, (lo, hi): (f64, f64)| v.exp().clamp(lo, hi);
    Hyper {
        length: z[..d].iter().map(|&v| clamp(v, ELL_RANGE)).collect(),
        signal_var: z[d].exp().clamp(1e-4, 1e4),
        nugget_var: z[d].exp().clamp(1e-4, 1e4) * clamp(z[d + 1], NUGGET_RANGE),
    }
}

impl Gp {
    /// Fits an emulator to runs at `x` (unit-cube points, at least 2) with
    /// observed values `y`. `None` when the values are not finite.
    pub fn fit(x: &[Vec<f64>], y: &[f64]) -> Option<Gp> {
        let n = x.len();
        if n < 2 || y.len() != n || y.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let d = x[0].len();
        let y_mean = y.iter().sum::<f64>() / n as f64;
        let sd = (y.iter().map(|v| (v - y_mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        let y_scale = if sd > 0.0 { sd } else { 1.0 };
        let ys = DVector::from_iterator(n, y.iter().map(|v| (v - y_mean) / y_scale));
        let cost = |z: &[f64]| {
            let hp = hyper_of(z, d);
            match solve(x, &ys, &hp) {
                Some(s) => {
                    // a soft pull back into the box the clamps keep
                    let excess: f64 = z
                        .iter()
                        .zip(hyper_to_z(&hp).iter())
                        .map(|(a, b)| (a - b).powi(2))
                        .sum();
                    s.nrll + excess
                }
                None => f64::INFINITY,
            }
        };
        let mut best: Option<(Vec<f64>, f64)> = None;
        for (ell, nug) in [(0.3f64, 1e-3f64), (1.0, 1e-2), (0.1, 1e-4), (2.0, 0.3)] {
            let mut z0 = vec![ell.ln(); d];
            z0.push(0.0);
            z0.push(nug.ln());
            let (z, c) = nelder_mead(&cost, &z0, 0.7, 400);
            if c.is_finite() && best.as_ref().is_none_or(|(_, b)| c < *b) {
                best = Some((z, c));
            }
        }
        let (z, _) = best?;
        Self::with_hyper(x, y, hyper_of(&z, d), true)
    }

    /// Fits with fixed hyper-parameters (standardised units): for tests and
    /// for refitting without a search.
    pub fn with_hyper(x: &[Vec<f64>], y: &[f64], hyper: Hyper, standardise: bool) -> Option<Gp> {
        let n = x.len();
        let (y_mean, y_scale) = if standardise {
            let m = y.iter().sum::<f64>() / n as f64;
            let sd = (y.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n as f64).sqrt();
            (m, if sd > 0.0 { sd } else { 1.0 })
        } else {
            (0.0, 1.0)
        };
        let ys = DVector::from_iterator(n, y.iter().map(|v| (v - y_mean) / y_scale));
        let s = solve(x, &ys, &hyper)?;
        Some(Gp {
            x: x.to_vec(),
            hyper,
            y_mean,
            y_scale,
            chol: s.chol,
            alpha: s.alpha,
            beta: s.beta,
            kinv_h: s.kinv_h,
            hkh_inv: s.hkh_inv,
        })
    }

    /// The latent mean and variance at `u` (in the observable's units).
    pub fn predict(&self, u: &[f64]) -> Prediction {
        let n = self.x.len();
        let ks = DVector::from_iterator(n, self.x.iter().map(|xi| kernel(xi, u, &self.hyper)));
        let h = DVector::from_vec(basis(u));
        let mean = h.dot(&self.beta) + ks.dot(&self.alpha);
        let v = self.chol.solve(&ks);
        let g = &h - self.kinv_h.transpose() * &ks;
        let var = (self.hyper.signal_var - ks.dot(&v) + g.dot(&(&self.hkh_inv * &g))).max(0.0);
        Prediction {
            mean: self.y_mean + self.y_scale * mean,
            var: var * self.y_scale * self.y_scale,
        }
    }

    /// The estimated run-to-run scatter (nugget) as a variance, in the
    /// observable's units.
    pub fn nugget_var(&self) -> f64 {
        self.hyper.nugget_var * self.y_scale * self.y_scale
    }

    pub fn hyper(&self) -> &Hyper {
        &self.hyper
    }
}

fn hyper_to_z(hp: &Hyper) -> Vec<f64> {
    let mut z: Vec<f64> = hp.length.iter().map(|l| l.ln()).collect();
    z.push(hp.signal_var.ln());
    z.push((hp.nugget_var / hp.signal_var).ln());
    z
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn two_points_with_fixed_hyper_parameters_match_the_closed_form() {
        // constant trend, unit signal variance, length 0.5, nugget 0.01:
        // K = [[1.01, c], [c, 1.01]], c = exp(-0.5 (0.6/0.5)^2)
        let x = vec![vec![0.2], vec![0.8]];
        let y = [1.0, 3.0];
        let hp = Hyper {
            length: vec![0.5],
            signal_var: 1.0,
            nugget_var: 0.01,
        };
        let gp = Gp::with_hyper(&x, &y, hp, false).unwrap();
        let c = (-0.5f64 * (0.6f64 / 0.5).powi(2)).exp();
        // symmetric data: beta = 2 (GLS mean), residuals ±1
        let beta = 2.0;
        let u = 0.5;
        let k = (-0.5f64 * (0.3f64 / 0.5).powi(2)).exp(); // the same to both points
        let p = gp.predict(&[u]);
        // k* is symmetric, so k*ᵀK⁻¹r = 0 at the midpoint
        assert!((p.mean - beta).abs() < 1e-12, "{p:?}");
        // var = 1 - k*ᵀK⁻¹k* + (1 - 1ᵀK⁻¹k*)² / (1ᵀK⁻¹1)
        let s = 1.0 / (1.01 + c); // K⁻¹ on (1, 1)
        let kk = 2.0 * k * k * s;
        let one_k = 2.0 * k * s;
        let one_one = 2.0 * s;
        let var = 1.0 - kk + (1.0 - one_k).powi(2) / one_one;
        assert!((p.var - var).abs() < 1e-12, "{} vs {var}", p.var);
        // at a training point: k0 = (1, c), K⁻¹(-1, 1) = (-1, 1)/(1.01 - c)
        let p0 = gp.predict(&[0.2]);
        let mean0 = beta + (c - 1.0) / (1.01 - c);
        assert!((p0.mean - mean0).abs() < 1e-12, "{} vs {mean0}", p0.mean);
    }

    #[test]
    fn a_smooth_function_is_emulated_from_a_few_runs() {
        let f = |u: &[f64]| (3.0 * u[0]).sin() + 0.5 * u[1] * u[1];
        let mut rng = Rng::new(3);
        let x: Vec<Vec<f64>> = (0..25)
            .map(|_| vec![rng.uniform(), rng.uniform()])
            .collect();
        let y: Vec<f64> = x.iter().map(|u| f(u)).collect();
        let gp = Gp::fit(&x, &y).unwrap();
        let mut worst: f64 = 0.0;
        let mut z_out = 0;
        for _ in 0..200 {
            let u = [0.1 + 0.8 * rng.uniform(), 0.1 + 0.8 * rng.uniform()];
            let p = gp.predict(&u);
            let e = (p.mean - f(&u)).abs();
            worst = worst.max(e);
            if e > 3.0 * (p.var + gp.nugget_var()).sqrt() + 1e-6 {
                z_out += 1;
            }
        }
        assert!(worst < 0.05, "worst error {worst}");
        // the stated uncertainty covers the error nearly everywhere
        assert!(z_out <= 10, "{z_out} of 200 outside 3 sd");
        // at a training point the latent variance nearly vanishes
        assert!(gp.predict(&x[0]).var < 1e-3);
    }

    #[test]
    fn the_nugget_measures_the_scatter_of_noisy_runs() {
        let mut rng = Rng::new(11);
        let x: Vec<Vec<f64>> = (0..60).map(|_| vec![rng.uniform()]).collect();
        let y: Vec<f64> = x
            .iter()
            .map(|u| {
                let g = (-2.0 * rng.uniform().max(1e-300).ln()).sqrt()
                    * (2.0 * std::f64::consts::PI * rng.uniform()).cos();
                2.0 * u[0] + 0.1 * g
            })
            .collect();
        let gp = Gp::fit(&x, &y).unwrap();
        let sd = gp.nugget_var().sqrt();
        assert!((sd - 0.1).abs() < 0.03, "nugget sd {sd}");
        let p = gp.predict(&[0.5]);
        assert!((p.mean - 1.0).abs() < 0.06, "{p:?}");
    }
}
