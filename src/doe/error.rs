//! The one error type at the `doe` boundary.

use thiserror::Error;

/// Everything that can go wrong in `doe`; each message says what and where.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DoeError {
    #[error("invalid factor '{name}': {reason}")]
    InvalidFactor { name: String, reason: String },
    #[error(
        "factor '{name}' is constant (every run has {value}); it cannot be coded or estimated"
    )]
    ConstantFactor { name: String, value: f64 },
    #[error("invalid design request: {0}")]
    InvalidDesign(String),
    #[error("invalid model: {0}")]
    InvalidModel(String),
    #[error("model is not hierarchical: term {term} needs {missing}")]
    NotHierarchical { term: String, missing: String },
    #[error("too few distinct points for the model: {terms} terms need at least {terms} distinct factor combinations, the data have {distinct}")]
    TooFewDistinctPoints { terms: usize, distinct: usize },
    #[error(
        "too few runs: {terms} model terms leave no residual degrees of freedom with {runs} runs"
    )]
    TooFewRuns { terms: usize, runs: usize },
    #[error("model is rank deficient: term(s) {} aliased with earlier terms (not estimable from these runs)", .0.join(", "))]
    Aliased(Vec<String>),
    #[error("inconsistent data: {0}")]
    Data(String),
    #[error("{0}")]
    Numerical(String),
    #[error("response '{name}' is constant: all {runs} runs gave {value} (to rounding), so it has no variance to analyse and no ANOVA or fit exists for it")]
    ConstantResponse {
        name: String,
        value: f64,
        runs: usize,
    },
    #[error("invalid goal: {0}")]
    InvalidGoal(String),
}
