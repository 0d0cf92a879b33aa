//! Least squares for small dense problems: faer's Householder QR for the solve,
//! a Gram–Schmidt pass to find aliased (linearly dependent) columns first.

use faer::prelude::*;
use faer::Mat;

/// Result of an ordinary least-squares fit with a full-rank model matrix.
#[derive(Debug, Clone)]
pub(crate) struct Ols {
    pub beta: Vec<f64>,
    /// (XᵀX)⁻¹, p×p.
    pub xtx_inv: Vec<Vec<f64>>,
    pub fitted: Vec<f64>,
    pub residuals: Vec<f64>,
    pub rss: f64,
    /// Diagonal of the hat matrix.
    pub leverage: Vec<f64>,
}

/// Columns of `x` (n×p, row major) that are linear combinations of earlier
/// columns: `true` where column j adds nothing new. Relative tolerance 1e-9.
pub(crate) fn dependent_columns(x: &[Vec<f64>]) -> Vec<bool> {
    let n = x.len();
    let p = x.first().map_or(0, |r| r.len());
    let mut basis: Vec<Vec<f64>> = Vec::new();
    let mut dep = vec![false; p];
    for j in 0..p {
        let mut v: Vec<f64> = (0..n).map(|i| x[i][j]).collect();
        let norm0 = v.iter().map(|a| a * a).sum::<f64>().sqrt();
        if norm0 == 0.0 {
            dep[j] = true;
            continue;
        }
        // Two passes of modified Gram–Schmidt for stability.
        for _ in 0..2 {
            for q in &basis {
                let d: f64 = q.iter().zip(&v).map(|(a, b)| a * b).sum();
                for (vi, qi) in v.iter_mut().zip(q) {
                    *vi -= d * qi;
                }
            }
        }
        let norm = v.iter().map(|a| a * a).sum::<f64>().sqrt();
        if norm <= 1e-9 * norm0 {
            dep[j] = true;
        } else {
            basis.push(v.into_iter().map(|a| a / norm).collect());
        }
    }
    dep
}

// Index loops over small matrices read like the formulas they implement.
#[allow(clippy::needless_range_loop)]
/// Ordinary least squares via faer's QR. `x` must have full column rank
/// (check with [`dependent_columns`] first) and more rows than columns.
pub(crate) fn ols(x: &[Vec<f64>], y: &[f64]) -> Ols {
    let n = x.len();
    let p = x.first().map_or(0, |r| r.len());
    let xm = Mat::<f64>::from_fn(n, p, |i, j| x[i][j]);
    let ym = Mat::<f64>::from_fn(n, 1, |i, _| y[i]);
    let qr = xm.qr();
    let b = qr.solve_lstsq(&ym);
    let beta: Vec<f64> = (0..p).map(|j| b[(j, 0)]).collect();
    let r = qr.thin_R();
    // R⁻¹ by back substitution (upper triangular, p×p).
    let mut rinv = vec![vec![0.0; p]; p];
    for col in 0..p {
        for i in (0..=col).rev() {
            let mut s = if i == col { 1.0 } else { 0.0 };
            for k in i + 1..=col {
                s -= r[(i, k)] * rinv[k][col];
            }
            rinv[i][col] = s / r[(i, i)];
        }
    }
    // (XᵀX)⁻¹ = R⁻¹ R⁻ᵀ.
    let mut xtx_inv = vec![vec![0.0; p]; p];
    for i in 0..p {
        for j in 0..=i {
            let s: f64 = (i.max(j)..p).map(|k| rinv[i][k] * rinv[j][k]).sum();
            xtx_inv[i][j] = s;
            xtx_inv[j][i] = s;
        }
    }
    let fitted: Vec<f64> = x
        .iter()
        .map(|row| row.iter().zip(&beta).map(|(a, b)| a * b).sum())
        .collect();
    let residuals: Vec<f64> = y.iter().zip(&fitted).map(|(a, b)| a - b).collect();
    let rss = residuals.iter().map(|e| e * e).sum();
    let leverage = x.iter().map(|row| quad_form(&xtx_inv, row)).collect();
    Ols {
        beta,
        xtx_inv,
        fitted,
        residuals,
        rss,
        leverage,
    }
}

/// vᵀ M v.
pub(crate) fn quad_form(m: &[Vec<f64>], v: &[f64]) -> f64 {
    let mut s = 0.0;
    for (i, mi) in m.iter().enumerate() {
        for (j, mij) in mi.iter().enumerate() {
            s += v[i] * mij * v[j];
        }
    }
    s
}

/// Residual sum of squares of the least-squares fit on the estimable subset of columns.
pub(crate) fn rss_estimable(x: &[Vec<f64>], y: &[f64]) -> (f64, usize) {
    let dep = dependent_columns(x);
    let keep: Vec<usize> = (0..dep.len()).filter(|&j| !dep[j]).collect();
    if keep.is_empty() {
        return (y.iter().map(|v| v * v).sum(), 0);
    }
    let xs: Vec<Vec<f64>> = x
        .iter()
        .map(|r| keep.iter().map(|&j| r[j]).collect())
        .collect();
    (ols(&xs, y).rss, keep.len())
}
