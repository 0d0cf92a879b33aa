//! Canonical analysis of a second-order surface ŷ = b₀ + xᵀb + xᵀBx: stationary
//! point, eigenvalues of B (nalgebra's symmetric eigen) and its nature; ridge
//! analysis when the stationary point lies outside the region.

use crate::doe::error::DoeError;
use crate::doe::fit::FitResult;
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use serde::{Deserialize, Serialize};

/// The canonical analysis of a fitted second-order model (coded units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Canonical {
    /// Linear coefficients b.
    pub b: Vec<f64>,
    /// Symmetric matrix B (diagonal: pure quadratic coefficients; off-diagonal: half the interactions).
    pub b_matrix: Vec<Vec<f64>>,
    /// Eigenvalues of B, largest first.
    pub eigenvalues: Vec<f64>,
    /// Eigenvectors as columns, matching `eigenvalues`.
    pub eigenvectors: Vec<Vec<f64>>,
    /// xₛ = −½ B⁻¹ b; `None` when B is singular.
    pub stationary_point_coded: Option<Vec<f64>>,
    pub stationary_point_actual: Option<Vec<f64>>,
    pub predicted_at_stationary: Option<f64>,
    /// `maximum`, `minimum`, `saddle`, or `B singular`.
    pub nature: String,
    /// Whether the stationary point lies inside the coded cube [−1, 1]^k.
    pub inside_cube: bool,
    /// Euclidean distance of the stationary point from the centre (coded).
    pub distance_from_center: Option<f64>,
}

/// Canonical analysis, or `None` when the model has no second-order term or
/// has terms of third order or higher.
pub fn canonical(fit: &FitResult) -> Option<Canonical> {
    let k = fit.factors.len();
    if fit.model.iter().any(|t| t.order() > 2) || !fit.model.iter().any(|t| t.order() == 2) {
        return None;
    }
    let mut b = vec![0.0; k];
    let mut bm = DMatrix::<f64>::zeros(k, k);
    for (t, c) in fit.model.iter().zip(&fit.coefficients) {
        let idx: Vec<usize> = (0..k).filter(|&i| t.powers[i] > 0).collect();
        match (t.order(), idx.as_slice()) {
            (1, [i]) => b[*i] = c.estimate,
            (2, [i]) => bm[(*i, *i)] = c.estimate,
            (2, [i, j]) => {
                bm[(*i, *j)] = c.estimate / 2.0;
                bm[(*j, *i)] = c.estimate / 2.0;
            }
            _ => {}
        }
    }
    let eig = SymmetricEigen::new(bm.clone());
    let mut order: Vec<usize> = (0..k).collect();
    order.sort_by(|&a, &c| eig.eigenvalues[c].total_cmp(&eig.eigenvalues[a]));
    let eigenvalues: Vec<f64> = order.iter().map(|&i| eig.eigenvalues[i]).collect();
    let eigenvectors: Vec<Vec<f64>> = (0..k)
        .map(|r| order.iter().map(|&i| eig.eigenvectors[(r, i)]).collect())
        .collect();
    let scale = eigenvalues.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let singular = eigenvalues
        .iter()
        .any(|v| v.abs() <= 1e-10 * scale.max(1e-300));
    let b_matrix = (0..k)
        .map(|i| (0..k).map(|j| bm[(i, j)]).collect())
        .collect();
    if singular {
        return Some(Canonical {
            b,
            b_matrix,
            eigenvalues,
            eigenvectors,
            stationary_point_coded: None,
            stationary_point_actual: None,
            predicted_at_stationary: None,
            nature: "B singular".into(),
            inside_cube: false,
            distance_from_center: None,
        });
    }
    let rhs = DVector::from_iterator(k, b.iter().map(|v| -0.5 * v));
    let xs = bm.lu().solve(&rhs)?;
    let xs: Vec<f64> = xs.iter().cloned().collect();
    let nature = if eigenvalues.iter().all(|&v| v < 0.0) {
        "maximum"
    } else if eigenvalues.iter().all(|&v| v > 0.0) {
        "minimum"
    } else {
        "saddle"
    };
    Some(Canonical {
        b,
        b_matrix,
        eigenvalues,
        eigenvectors,
        stationary_point_actual: Some(fit.to_actual(&xs)),
        predicted_at_stationary: Some(fit.predict_coded(&xs)),
        nature: nature.into(),
        inside_cube: xs.iter().all(|v| v.abs() <= 1.0 + 1e-12),
        distance_from_center: Some(xs.iter().map(|v| v * v).sum::<f64>().sqrt()),
        stationary_point_coded: Some(xs),
    })
}

/// One point on a ridge path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RidgePoint {
    pub radius: f64,
    pub coded: Vec<f64>,
    pub actual: Vec<f64>,
    pub predicted: f64,
}

/// Ridge analysis: the points of maximum (ascent) and minimum (descent) predicted
/// response on spheres of growing radius around the centre.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ridge {
    pub ascent: Vec<RidgePoint>,
    pub descent: Vec<RidgePoint>,
}

/// Ridge analysis on radii `max_radius·i/steps`, i = 0…steps (coded units).
/// Solves x(μ) = −½ (B − μI)⁻¹ b with μ above the largest (ascent) or below the
/// smallest (descent) eigenvalue, bisecting μ so that |x| equals the radius.
pub fn ridge_analysis(fit: &FitResult, max_radius: f64, steps: usize) -> Result<Ridge, DoeError> {
    let can = fit.canonical.as_ref().ok_or_else(|| {
        DoeError::InvalidModel("ridge analysis needs a second-order model".into())
    })?;
    let k = fit.factors.len();
    let lam = &can.eigenvalues;
    let v = &can.eigenvectors;
    // b in the eigenbasis.
    let bt: Vec<f64> = (0..k)
        .map(|i| (0..k).map(|r| v[r][i] * can.b[r]).sum())
        .collect();
    let point = |mu: f64| -> Vec<f64> {
        let z: Vec<f64> = (0..k).map(|i| -0.5 * bt[i] / (lam[i] - mu)).collect();
        (0..k)
            .map(|r| (0..k).map(|i| v[r][i] * z[i]).sum())
            .collect()
    };
    let norm = |x: &[f64]| x.iter().map(|a| a * a).sum::<f64>().sqrt();
    let span =
        lam.iter().fold(1.0f64, |m, l| m.max(l.abs())) + can.b.iter().map(|x| x.abs()).sum::<f64>();
    let solve = |r: f64, ascent: bool| -> Vec<f64> {
        if r == 0.0 {
            return vec![0.0; k];
        }
        let edge = if ascent { lam[0] } else { lam[k - 1] };
        let dir = if ascent { 1.0 } else { -1.0 };
        // |x(μ)| decreases as μ moves away from the edge eigenvalue.
        let (mut near, mut far) = (1e-12 * span, 1e6 * span);
        for _ in 0..200 {
            let mid = (near * far).sqrt();
            let x = point(edge + dir * mid);
            if norm(&x) > r {
                near = mid;
            } else {
                far = mid;
            }
        }
        let x = point(edge + dir * far);
        let nx = norm(&x);
        if nx > 0.0 {
            x.iter().map(|a| a * r / nx).collect()
        } else {
            x
        }
    };
    let mut ascent = Vec::new();
    let mut descent = Vec::new();
    for i in 0..=steps {
        let r = max_radius * i as f64 / steps.max(1) as f64;
        for (asc, out) in [(true, &mut ascent), (false, &mut descent)] {
            let x = solve(r, asc);
            out.push(RidgePoint {
                radius: r,
                actual: fit.to_actual(&x),
                predicted: fit.predict_coded(&x),
                coded: x,
            });
        }
    }
    Ok(Ridge { ascent, descent })
}
