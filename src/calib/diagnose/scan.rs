//! The whitened residuals of one recording against the base model, and the
//! linear algebra every test of the diagnosis shares: a column whitened by
//! the recording's noise model and made orthogonal to its nuisance (level,
//! drift, the base parameters' sensitivities), and a joint least-squares fit
//! of amplitudes shared across recordings, with sign constraints.

use crate::calib::noise::{
    estimate_columns_reml_from, estimate_pooled_reml, reml_cost, NoiseModel, PooledFit, Series,
    Whitener,
};
use serde::Serialize;
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// A reading is a handling spike when it stands this many SDs off the mean
/// of its two neighbours while they agree with each other.
const SPIKE_SD: f64 = 6.0;

/// The flexible mean's columns on `(t, r)` under a first noise estimate.
pub type FlexFn<'a> = dyn Fn(&[f64], &[f64], &NoiseModel) -> Vec<Vec<f64>> + 'a;

/// One recording prepared for the tests: its readings (spikes dropped), the
/// residual against the base model, the fitted noise and the orthonormal
/// basis of its whitened nuisance.
#[derive(Clone)]
pub struct Prepared {
    pub t: Vec<f64>,
    /// Recorded minus base model, g.
    pub r: Vec<f64>,
    /// The nuisance columns on `t`.
    pub nuisance: Vec<Vec<f64>>,
    pub noise: NoiseModel,
    /// The nuisance coefficients of the null fit.
    pub beta: Vec<f64>,
    w: std::sync::Arc<Whitener>,
    /// Orthonormal basis of the whitened nuisance columns.
    q: Vec<Vec<f64>>,
    /// The whitened residual, orthogonal to the nuisance: iid N(0, 1) under
    /// the null (up to the nuisance's degrees of freedom).
    pub e: Vec<f64>,
    /// The standardised innovations of the noise alone (under the flexible
    /// mean the noise was fitted with; under the null's mean when prepared
    /// with a given noise).
    pub innov: Vec<f64>,
    /// Readings dropped as handling spikes.
    pub spikes: usize,
    pub n_eff: f64,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Gram–Schmidt (twice, for stability): an orthonormal basis of `cols`,
/// dropping columns that add nothing.
fn orthonormal(cols: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let mut q: Vec<Vec<f64>> = Vec::new();
    for c in cols {
        let norm0 = dot(c, c).sqrt();
        if norm0 <= 0.0 {
            continue;
        }
        let mut v = c.clone();
        for _ in 0..2 {
            for b in &q {
                let p = dot(&v, b);
                v.iter_mut().zip(b).for_each(|(x, y)| *x -= p * y);
            }
        }
        let norm = dot(&v, &v).sqrt();
        if norm > norm0 * 1e-9 {
            v.iter_mut().for_each(|x| *x /= norm);
            q.push(v);
        }
    }
    q
}

/// The spikes of `r`: readings far off both neighbours while the neighbours
/// agree (a step moves the neighbours apart and is kept).
fn spikes(t: &[f64], r: &[f64], m: &NoiseModel) -> Vec<usize> {
    let n = r.len();
    let mut out = Vec::new();
    for k in 1..n.saturating_sub(1) {
        let (c0, c1a, c1b) = (
            m.covariance(0.0),
            m.covariance(t[k] - t[k - 1]),
            m.covariance(t[k + 1] - t[k]),
        );
        let c2 = m.covariance(t[k + 1] - t[k - 1]);
        // Var(r_k − (r_{k−1} + r_{k+1})/2) and Var(r_{k+1} − r_{k−1})
        let var_d = c0 + 0.5 * (c0 + c2) - (c1a + c1b);
        let var_s = 2.0 * (c0 - c2);
        let d = r[k] - 0.5 * (r[k - 1] + r[k + 1]);
        let s = r[k + 1] - r[k - 1];
        if var_d > 0.0
            && d.abs() > SPIKE_SD * var_d.sqrt()
            && s.abs() < 3.0 * var_s.max(var_d).sqrt()
        {
            out.push(k);
        }
    }
    out
}

/// The mean `Σ_j beta_j cols_j` at each of `n` readings.
fn mean_of(cols: &[Vec<f64>], beta: &[f64], n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| cols.iter().zip(beta).map(|(c, b)| c[i] * b).sum())
        .collect()
}

/// One recording to prepare: its readings and residual, its nuisance
/// columns, its flexible mean, the cap on its noise's correlation time and
/// a start for the fit (a bootstrap draw of a fitted model).
pub struct Recording<'a> {
    pub t: &'a [f64],
    pub r: &'a [f64],
    pub nuisance: &'a dyn Fn(&[f64]) -> Vec<Vec<f64>>,
    pub flex: &'a FlexFn<'a>,
    pub max_tau: f64,
    pub start: Option<NoiseModel>,
}

/// The level of the likelihood-ratio test of one slow noise shared by the
/// recordings against one each (its SD and correlation time: 2 per
/// recording): 1 %, so an instrument's noise is shared unless its
/// recordings plainly differ.
pub const SHARED_NOISE_ALPHA: f64 = 0.01;

/// Whether the recordings' slow noise is shared, and the likelihood ratio
/// that decided it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NoiseSharing {
    /// One slow (AR(1)) noise for all recordings (the white part stays
    /// each recording's own).
    pub shared: bool,
    /// 2 (cost shared − Σ cost each), REML; 0 for one recording.
    pub lrt: f64,
    /// Its degrees of freedom, 2 (k − 1).
    pub df: usize,
    /// Its p-value on χ²(df) (1 for one recording).
    pub p_value: f64,
}

/// Per recording: the noise model and the flexible mean's fitted values.
/// `shared` None: each recording fitted alone and all together (the slow
/// part shared, the white part each's own), the shared fit kept unless the
/// likelihood ratio rejects it; Some: that decision taken as given (a
/// bootstrap draw repeats the data's).
#[allow(clippy::type_complexity)]
fn fit_noise(
    recs: &[Recording],
    data: &[Series],
    shared: Option<bool>,
) -> Result<(Vec<(NoiseModel, Vec<f64>)>, NoiseSharing), (usize, String)> {
    let own = || -> Result<Vec<(NoiseModel, Vec<f64>)>, (usize, String)> {
        recs.iter()
            .zip(data)
            .enumerate()
            .map(|(k, (rec, s))| {
                let fit = estimate_columns_reml_from(
                    s.t,
                    s.r,
                    s.cols,
                    Some(rec.max_tau),
                    rec.start.as_ref(),
                )
                .map_err(|e| (k, e))?;
                let mean = mean_of(s.cols, &fit.beta, s.t.len());
                Ok((fit.model, mean))
            })
            .collect()
    };
    let given = |shared: bool| NoiseSharing {
        shared,
        lrt: 0.0,
        df: 0,
        p_value: 1.0,
    };
    if recs.len() < 2 || shared == Some(false) {
        return Ok((own()?, given(false)));
    }
    let cap = recs.iter().map(|r| r.max_tau).fold(f64::INFINITY, f64::min);
    let starts: Option<Vec<NoiseModel>> = recs.iter().map(|r| r.start).collect();
    let pooled = estimate_pooled_reml(data, Some(cap), true, starts.as_deref());
    let pooled_means = |p: &PooledFit| -> Vec<(NoiseModel, Vec<f64>)> {
        data.iter()
            .zip(&p.models)
            .zip(&p.beta)
            .map(|((s, m), beta)| (*m, mean_of(s.cols, beta, s.t.len())))
            .collect()
    };
    if shared == Some(true) {
        return match pooled {
            Ok(p) => Ok((pooled_means(&p), given(true))),
            Err(_) => Ok((own()?, given(false))),
        };
    }
    let own = own()?;
    let Ok(pooled) = pooled else {
        return Ok((own, given(false)));
    };
    let each: f64 = own
        .iter()
        .zip(data)
        .map(|((m, _), s)| reml_cost(m, s.t, s.r, s.cols))
        .sum();
    let lrt = (2.0 * (pooled.reml_cost - each)).max(0.0);
    let df = 2 * (recs.len() - 1);
    let p_value = ChiSquared::new(df as f64).map_or(1.0, |d| d.sf(lrt));
    let shared = p_value.is_finite() && p_value >= SHARED_NOISE_ALPHA;
    let sharing = NoiseSharing {
        shared,
        lrt,
        df,
        p_value,
    };
    if shared {
        Ok((pooled_means(&pooled), sharing))
    } else {
        Ok((own, sharing))
    }
}

impl Prepared {
    /// Fits the noise and whitens under the null (the residual is nuisance
    /// plus noise). The noise's variances are fitted by REML under a flexible mean
    /// (the nuisance plus `flex(t, r)`'s columns: the mean may move between
    /// windows of the hold and step at drips), so a departure from the base
    /// model is not taken for noise; readings found to be handling spikes
    /// are dropped first.
    pub fn new(
        t: &[f64],
        r: &[f64],
        nuisance: &dyn Fn(&[f64]) -> Vec<Vec<f64>>,
        flex: &FlexFn,
        max_tau: f64,
        start: Option<&NoiseModel>,
    ) -> Result<Prepared, String> {
        let rec = Recording {
            t,
            r,
            nuisance,
            flex,
            max_tau,
            start: start.copied(),
        };
        let (mut v, _) = Self::new_shared(&[rec], Some(false)).map_err(|(_, e)| e)?;
        Ok(v.remove(0))
    }

    /// [`Prepared::new`] for the recordings of one test, whose slow noise
    /// is one instrument's: its SD and correlation time are fitted jointly
    /// (the recordings' REML costs summed; the white SD stays each
    /// recording's own, as it also carries handling outliers too small to
    /// drop and a misfit at the turn) and kept shared unless a likelihood
    /// ratio over the recordings rejects that at [`SHARED_NOISE_ALPHA`]
    /// (then each keeps its own). A fit to one recording of a few hundred
    /// readings under a flexible mean of a dozen columns is loose (its
    /// correlation time ranges over a factor of several between recordings
    /// of one load cell); shared, the recordings inform one another. Both
    /// passes (the first noise, under which spikes and steps are found, and
    /// the final one) are fitted this way; `shared` Some takes the decision
    /// as given (a bootstrap draw repeats the data's). An error names the
    /// recording (its index).
    pub fn new_shared(
        recs: &[Recording],
        shared: Option<bool>,
    ) -> Result<(Vec<Prepared>, NoiseSharing), (usize, String)> {
        // the windows first (no steps yet), then the spikes
        let probe = NoiseModel {
            tare: 0.0,
            drift_per_s: 0.0,
            sigma_white: 1.0,
            sigma_ar: 1.0,
            tau_s: 1.0,
        };
        let cols_of = |rec: &Recording, t: &[f64], r: &[f64], m: &NoiseModel| {
            let mut cols = (rec.nuisance)(t);
            cols.extend((rec.flex)(t, r, m));
            cols
        };
        let first: Vec<Vec<Vec<f64>>> = recs
            .iter()
            .map(|rec| cols_of(rec, rec.t, rec.r, &probe))
            .collect();
        let data: Vec<Series> = recs
            .iter()
            .zip(&first)
            .map(|(rec, c)| Series {
                t: rec.t,
                r: rec.r,
                cols: c,
            })
            .collect();
        let (fit1, _) = fit_noise(recs, &data, shared)?;
        let mut kept: Vec<(Vec<f64>, Vec<f64>, usize)> = Vec::with_capacity(recs.len());
        for (rec, (m1, mean1)) in recs.iter().zip(&fit1) {
            let dev: Vec<f64> = rec.r.iter().zip(mean1).map(|(a, b)| a - b).collect();
            let drop = spikes(rec.t, &dev, m1);
            let keep: Vec<usize> = (0..rec.t.len()).filter(|i| !drop.contains(i)).collect();
            let t2: Vec<f64> = keep.iter().map(|&i| rec.t[i]).collect();
            let r2: Vec<f64> = keep.iter().map(|&i| rec.r[i]).collect();
            kept.push((t2, r2, drop.len()));
        }
        // then with the steps `flex` finds under that noise
        let second: Vec<Vec<Vec<f64>>> = recs
            .iter()
            .zip(&kept)
            .zip(&fit1)
            .map(|((rec, (t2, r2, _)), (m1, _))| cols_of(rec, t2, r2, m1))
            .collect();
        let data: Vec<Series> = kept
            .iter()
            .zip(&second)
            .map(|((t2, r2, _), c)| Series {
                t: t2,
                r: r2,
                cols: c,
            })
            .collect();
        let (fit2, sharing) = fit_noise(recs, &data, shared)?;
        let out = recs
            .iter()
            .zip(&kept)
            .zip(fit2)
            .map(|((rec, (t2, r2, dropped)), (m2, mean2))| {
                let cols = (rec.nuisance)(t2);
                let (beta, _) = m2.gls(t2, r2, &cols);
                let mut p = Self::with_noise(t2, r2, cols, m2, beta, *dropped);
                // the innovations under the flexible mean: the noise with whatever
                // the base model missed taken out (what a bootstrap resamples)
                let dev: Vec<f64> = r2.iter().zip(&mean2).map(|(a, b)| a - b).collect();
                p.innov = p.w.apply(&dev);
                p
            })
            .collect();
        Ok((out, sharing))
    }

    /// Prepared under a given noise model (no fitting).
    pub fn with_noise(
        t: &[f64],
        r: &[f64],
        nuisance: Vec<Vec<f64>>,
        noise: NoiseModel,
        beta: Vec<f64>,
        spikes: usize,
    ) -> Prepared {
        let w = noise.whitener(t);
        let wn: Vec<Vec<f64>> = nuisance.iter().map(|c| w.apply(c)).collect();
        let q = orthonormal(&wn);
        let mut e = w.apply(r);
        for b in &q {
            let p = dot(&e, b);
            e.iter_mut().zip(b).for_each(|(x, y)| *x -= p * y);
        }
        let n_eff = noise.effective_n(t);
        let mean = mean_of(&nuisance, &beta, t.len());
        let dev: Vec<f64> = r.iter().zip(&mean).map(|(a, b)| a - b).collect();
        let innov = w.apply(&dev);
        Prepared {
            t: t.to_vec(),
            r: r.to_vec(),
            nuisance,
            noise,
            beta,
            w: std::sync::Arc::new(w),
            q,
            e,
            innov,
            spikes,
            n_eff,
        }
    }

    /// A draw of this recording's noise: its innovations resampled with
    /// replacement (their own tails, not a Gaussian's), coloured back.
    pub fn draw(&self, rng: &mut crate::rng::Rng) -> Vec<f64> {
        let n = self.innov.len();
        let rms = (self.innov.iter().map(|v| v * v).sum::<f64>() / n.max(1) as f64)
            .sqrt()
            .max(1e-12);
        let e: Vec<f64> = (0..n)
            .map(|_| self.innov[((rng.uniform() * n as f64) as usize).min(n - 1)] / rms)
            .collect();
        self.w.color(&e)
    }

    /// The same recording with a different residual (a bootstrap draw, or
    /// the residual after a fitted effect), keeping the noise model.
    pub fn with_residual(&self, r: Vec<f64>) -> Prepared {
        let mut e = self.w.apply(&r);
        for b in &self.q {
            let p = dot(&e, b);
            e.iter_mut().zip(b).for_each(|(x, y)| *x -= p * y);
        }
        Prepared {
            r,
            e,
            ..self.clone()
        }
    }

    /// A column (on `t`) whitened and made orthogonal to the nuisance.
    pub fn project(&self, c: &[f64]) -> Vec<f64> {
        let mut v = self.w.apply(c);
        for b in &self.q {
            let p = dot(&v, b);
            v.iter_mut().zip(b).for_each(|(x, y)| *x -= p * y);
        }
        v
    }

    /// The whitened residual's sum of squares, restricted to `mask` (all
    /// readings when `None`), after taking out a mean `mu` (g, on `t`).
    pub fn ss_after(&self, mu: Option<&[f64]>, mask: Option<&[bool]>) -> f64 {
        let e = match mu {
            None => self.e.clone(),
            Some(mu) => {
                let r: Vec<f64> = self.r.iter().zip(mu).map(|(a, b)| a - b).collect();
                self.with_residual(r).e
            }
        };
        e.iter()
            .enumerate()
            .filter(|(i, _)| mask.is_none_or(|m| m[*i]))
            .map(|(_, v)| v * v)
            .sum()
    }

    /// Negative log-likelihood of the residual after a mean `mu`, the
    /// nuisance refitted by GLS under this noise model.
    pub fn nll_after(&self, mu: Option<&[f64]>) -> f64 {
        0.5 * self.ss_after(mu, None) + self.w.half_log_det()
    }

    /// The raw residual (g) after the nuisance and a mean `mu`: its RMS is
    /// the fit's error in the channel's unit.
    pub fn raw_rmse_after(&self, mu: Option<&[f64]>, mask: Option<&[bool]>) -> f64 {
        let r: Vec<f64> = match mu {
            None => self.r.clone(),
            Some(mu) => self.r.iter().zip(mu).map(|(a, b)| a - b).collect(),
        };
        let (beta, _) = self.noise.gls(&self.t, &r, &self.nuisance);
        let (mut ss, mut n) = (0.0, 0usize);
        for i in 0..r.len() {
            if mask.is_some_and(|m| !m[i]) {
                continue;
            }
            let fit: f64 = self.nuisance.iter().zip(&beta).map(|(c, b)| c[i] * b).sum();
            ss += (r[i] - fit).powi(2);
            n += 1;
        }
        if n == 0 {
            0.0
        } else {
            (ss / n as f64).sqrt()
        }
    }

    /// Readings in the fit less nuisance columns: the whitened sum of
    /// squares' expectation under the null.
    pub fn dof(&self) -> f64 {
        (self.t.len() - self.q.len()) as f64
    }
}

/// A joint fit of amplitudes shared across recordings: column `j` of
/// recording `i` is `cols[i][j]` (already projected; `None` where amplitude
/// `j` does not act on recording `i`); amplitude `j` is held ≥ 0 where
/// `nonneg[j]`. Gives the amplitudes and the drop in the whitened sum of
/// squares (the likelihood-ratio statistic under the fixed noise).
pub fn joint_fit(e: &[&[f64]], cols: &[Vec<Option<Vec<f64>>>], nonneg: &[bool]) -> (Vec<f64>, f64) {
    let k = nonneg.len();
    let mut g = vec![vec![0.0; k]; k];
    let mut b = vec![0.0; k];
    for (i, ci) in cols.iter().enumerate() {
        for j in 0..k {
            let Some(x) = &ci[j] else { continue };
            b[j] += dot(x, e[i]);
            for l in 0..=j {
                if let Some(y) = &ci[l] {
                    let v = dot(x, y);
                    g[j][l] += v;
                    if l != j {
                        g[l][j] += v;
                    }
                }
            }
        }
    }
    // active set: amplitudes that come out on the wrong side are held at 0
    let mut active: Vec<bool> = (0..k).map(|j| g[j][j] > 0.0).collect();
    loop {
        let idx: Vec<usize> = (0..k).filter(|&j| active[j]).collect();
        let m = idx.len();
        let mut a = vec![0.0; k];
        if m > 0 {
            let gm = nalgebra::DMatrix::from_fn(m, m, |p, q| g[idx[p]][idx[q]]);
            let bm = nalgebra::DVector::from_fn(m, |p, _| b[idx[p]]);
            let sol = match gm.clone().cholesky() {
                Some(c) => c.solve(&bm),
                None => gm
                    .pseudo_inverse(1e-12)
                    .map(|p| p * &bm)
                    .unwrap_or_else(|_| nalgebra::DVector::zeros(m)),
            };
            for (p, &j) in idx.iter().enumerate() {
                a[j] = sol[p];
            }
        }
        let wrong: Vec<usize> = idx
            .iter()
            .copied()
            .filter(|&j| nonneg[j] && a[j] < 0.0)
            .collect();
        if wrong.is_empty() {
            let drop = dot(&a, &b);
            return (a, drop.max(0.0));
        }
        // drop the most negative one and refit
        let worst = wrong
            .iter()
            .copied()
            .min_by(|&x, &y| a[x].total_cmp(&a[y]))
            .unwrap();
        active[worst] = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_joint_fit_recovers_shared_amplitudes_and_respects_signs() {
        let x1: Vec<f64> = (0..50).map(|i| i as f64 / 50.0).collect();
        let x2: Vec<f64> = (0..50).map(|i| ((i as f64) * 0.3).sin()).collect();
        let e: Vec<f64> = x1.iter().zip(&x2).map(|(a, b)| 2.0 * a - 0.5 * b).collect();
        let cols = vec![vec![Some(x1.clone()), Some(x2.clone())]];
        let (a, drop) = joint_fit(&[&e], &cols, &[false, false]);
        assert!((a[0] - 2.0).abs() < 1e-9 && (a[1] + 0.5).abs() < 1e-9);
        assert!((drop - dot(&e, &e)).abs() < 1e-9);
        // the second held ≥ 0: it goes to the boundary, the first refits
        let (a, _) = joint_fit(&[&e], &cols, &[false, true]);
        assert_eq!(a[1], 0.0);
        assert!((a[0] - dot(&x1, &e) / dot(&x1, &x1)).abs() < 1e-9);
    }

    #[test]
    fn a_spike_is_dropped_and_a_step_is_kept() {
        let t: Vec<f64> = (0..120).map(|i| i as f64).collect();
        let mut rng = crate::rng::Rng::new(5);
        let mut r: Vec<f64> = (0..120).map(|_| 0.005 * (rng.uniform() - 0.5)).collect();
        r[40] += 0.2; // a spike
        for v in r.iter_mut().skip(80) {
            *v -= 0.2; // a step
        }
        let nuis = |t: &[f64]| vec![vec![1.0; t.len()]];
        let flex = |t: &[f64], _: &[f64], _: &NoiseModel| {
            vec![t
                .iter()
                .map(|&x| if x >= 80.0 { 1.0 } else { 0.0 })
                .collect()]
        };
        let p = Prepared::new(&t, &r, &nuis, &flex, 10.0, None).unwrap();
        assert_eq!(p.spikes, 1);
        assert_eq!(p.t.len(), 119);
        assert!(!p.t.contains(&40.0) && p.t.contains(&80.0));
    }

    /// `k` recordings of 330 s at 1 Hz under the noise `m` (a drift and
    /// level left in), from `seed`.
    fn records(ms: &[NoiseModel], seed: u64) -> Vec<(Vec<f64>, Vec<f64>)> {
        let t: Vec<f64> = (-30..300).map(f64::from).collect();
        let mut rng = crate::rng::Rng::new(seed);
        ms.iter()
            .map(|m| {
                let e: Vec<f64> = (0..t.len())
                    .map(|_| {
                        let (u, v) = (rng.uniform().max(1e-300), rng.uniform());
                        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
                    })
                    .collect();
                let mut r = m.whitener(&t).color(&e);
                let (lvl, drift) = (0.01 * (rng.uniform() - 0.5), 1e-5 * (rng.uniform() - 0.5));
                r.iter_mut()
                    .zip(&t)
                    .for_each(|(v, x)| *v += lvl + drift * x);
                (t.clone(), r)
            })
            .collect()
    }

    /// Prepares `recs` as a diagnosis does (level and drift as nuisance, a
    /// level per window of the hold as flexible mean), together or alone.
    fn prepare_set(recs: &[(Vec<f64>, Vec<f64>)], together: bool) -> (Vec<Prepared>, bool) {
        let nuis = |t: &[f64]| vec![vec![1.0; t.len()], t.to_vec()];
        let flex = |t: &[f64], _: &[f64], _: &NoiseModel| {
            let edges = [
                0.0, 2.0, 4.0, 8.0, 15.0, 25.0, 45.0, 80.0, 135.0, 220.0, 301.0,
            ];
            edges
                .windows(2)
                .map(|w| {
                    t.iter()
                        .map(|&x| f64::from(x >= w[0] && x < w[1]))
                        .collect()
                })
                .collect::<Vec<Vec<f64>>>()
        };
        let r: Vec<Recording> = recs
            .iter()
            .map(|(t, r)| Recording {
                t,
                r,
                nuisance: &nuis,
                flex: &flex,
                max_tau: 16.5,
                start: None,
            })
            .collect();
        if together {
            let (p, s) = Prepared::new_shared(&r, None).unwrap();
            (p, s.shared)
        } else {
            let p = r
                .iter()
                .map(|x| Prepared::new(x.t, x.r, x.nuisance, x.flex, x.max_tau, None).unwrap())
                .collect();
            (p, false)
        }
    }

    fn load_cell(sigma_white: f64, sigma_ar: f64, tau_s: f64) -> NoiseModel {
        NoiseModel {
            tare: 0.0,
            drift_per_s: 0.0,
            sigma_white,
            sigma_ar,
            tau_s,
        }
    }

    #[test]
    fn the_recordings_of_one_load_cell_share_its_noise_and_pin_its_correlation_time() {
        // 8 sets of 4 recordings of one load cell (white 5 mg, AR(1) 7 mg
        // of 9.5 s, as the concealed-effect suite's): fitted alone, the
        // correlation times scatter over a factor of several; shared, the
        // likelihood ratio keeps one slow noise in (nearly) every set and
        // its correlation time is near the truth
        let cell = load_cell(0.005, 0.007, 9.5);
        let (mut alone, mut shared, mut kept) = (Vec::new(), Vec::new(), 0);
        for set in 0..8 {
            let recs = records(&[cell; 4], 40 + set);
            let (p, _) = prepare_set(&recs, false);
            alone.extend(p.iter().map(|p| p.noise.tau_s.ln()));
            let (p, s) = prepare_set(&recs, true);
            kept += usize::from(s);
            if s {
                assert!(p.iter().all(|q| q.noise.sigma_ar == p[0].noise.sigma_ar
                    && q.noise.tau_s == p[0].noise.tau_s));
            }
            shared.push(p[0].noise.tau_s.ln());
        }
        let rms = |v: &[f64]| {
            (v.iter().map(|x| (x - 9.5_f64.ln()).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
        };
        let (ea, es) = (rms(&alone), rms(&shared));
        eprintln!("shared in {kept}/8; rms ln(tau/9.5): alone {ea:.3}, shared {es:.3}");
        assert!(kept >= 7, "shared in {kept} of 8 sets");
        assert!(es < 0.6 * ea, "alone {ea:.3}, shared {es:.3}");
    }

    #[test]
    fn a_recording_of_another_instrument_keeps_its_own_noise() {
        // three recordings of one load cell and one of a noisier balance
        // (white 15 mg, AR(1) 15 mg of 2 s): the likelihood ratio rejects a
        // shared slow noise, and each keeps its own
        let (cell, balance) = (load_cell(0.005, 0.007, 9.5), load_cell(0.015, 0.015, 2.0));
        for set in 0..5 {
            let recs = records(&[cell, cell, cell, balance], 70 + set);
            let (p, s) = prepare_set(&recs, true);
            assert!(!s, "set {set} shared one noise");
            // its marginal SD (white and slow parts are hard to tell apart
            // at a correlation time of two readings)
            let sd = p[3].noise.covariance(0.0).sqrt();
            let truth = balance.covariance(0.0).sqrt();
            assert!(
                (sd / truth - 1.0).abs() < 0.2,
                "the balance's SD {sd}, truth {truth}"
            );
        }
    }
}
