//! Backward elimination on partial (Type III) F tests with an alpha to exit,
//! keeping hierarchy: a term may leave only while no remaining term contains it.

use crate::doe::error::DoeError;
use crate::doe::fit::{fit_terms, Observations};
use crate::doe::model::Term;
use serde::{Deserialize, Serialize};

/// One elimination step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReductionStep {
    pub removed: String,
    pub p_value: f64,
    /// p-values of the terms that were eligible at this step (name, p).
    pub eligible: Vec<(String, f64)>,
}

/// The elimination path and the final term set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reduction {
    pub alpha_out: f64,
    pub steps: Vec<ReductionStep>,
    /// Final terms (without the intercept).
    pub final_terms: Vec<String>,
}

impl Reduction {
    /// The final terms parsed back for `k` factors, intercept first.
    pub fn final_terms_parsed(&self, k: usize) -> Result<Vec<Term>, DoeError> {
        let mut v = vec![Term::intercept(k)];
        for n in &self.final_terms {
            v.push(Term::parse(n, k)?);
        }
        Ok(v)
    }
}

/// Backward elimination from `terms` (intercept first). At each step the eligible
/// term with the largest p is removed while that p exceeds `alpha_out`.
pub fn backward_elimination(
    obs: &Observations,
    terms: &[Term],
    alpha_out: f64,
) -> Result<Reduction, DoeError> {
    if !(alpha_out > 0.0 && alpha_out < 1.0) {
        return Err(DoeError::InvalidModel(format!(
            "alpha to exit must be in (0, 1), got {alpha_out}"
        )));
    }
    let mut current = terms.to_vec();
    let mut steps = Vec::new();
    loop {
        let fit = fit_terms(obs, &current)?;
        let mut eligible = Vec::new();
        for (j, t) in current.iter().enumerate().skip(1) {
            if current.iter().any(|o| t.contained_in(o)) {
                continue;
            }
            eligible.push((j, t.name(), fit.coefficients[j].p_value));
        }
        let worst = eligible
            .iter()
            .filter(|e| e.2.is_finite())
            .max_by(|a, b| a.2.total_cmp(&b.2))
            .cloned();
        match worst {
            Some((j, name, p)) if p > alpha_out => {
                steps.push(ReductionStep {
                    removed: name,
                    p_value: p,
                    eligible: eligible.into_iter().map(|(_, n, p)| (n, p)).collect(),
                });
                current.remove(j);
            }
            _ => break,
        }
    }
    Ok(Reduction {
        alpha_out,
        steps,
        final_terms: current.iter().skip(1).map(|t| t.name()).collect(),
    })
}
