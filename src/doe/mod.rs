//! Design and analysis of experiments: designs, model matrices, least squares,
//! ANOVA, response-surface analysis and optimisation. A pure library: no I/O.
//!
//! Entry points the CLI and the service call:
//! - designs: [`design::box_behnken`], [`design::central_composite`],
//!   [`design::three_level_factorial`], [`design::Design::randomize`];
//! - analysis: [`analyze`] (fit + fit summary + optional reduction + Box–Cox + ridge)
//!   on [`Observations`], or [`analyze_design`] on a [`Design`] and its responses,
//!   or the parts: [`fit::fit`], [`summary::fit_summary`], [`reduce::backward_elimination`],
//!   [`boxcox::box_cox`], [`canonical::ridge_analysis`];
//! - optimisation: [`optimize::optimize`], [`optimize::confirm`];
//! - stability comparison: [`compare::compare`].

pub mod boxcox;
pub mod canonical;
pub mod compare;
pub mod design;
pub mod dist;
pub mod error;
pub mod factor;
pub mod fit;
mod linalg;
pub mod model;
pub mod noise;
pub mod optimize;
pub mod reduce;
pub mod summary;

pub use design::{Design, DesignKind, Run};
pub use error::DoeError;
pub use factor::Factor;
pub use fit::{FitResult, Observations};
pub use model::{ModelSpec, Term};

use serde::{Deserialize, Serialize};

/// What [`analyze`] should compute besides the fit itself.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct AnalysisOptions {
    /// The model to fit (default: full quadratic).
    pub model: ModelSpec,
    /// Backward elimination with this alpha to exit (hierarchy kept), if given.
    pub reduce_alpha: Option<f64>,
    /// Compute Design-Expert's fit summary (sequential SS, lack of fit, statistics per model).
    pub fit_summary: bool,
    /// Compute the Box–Cox suggestion (needs a positive response).
    pub box_cox: bool,
}

impl Default for AnalysisOptions {
    fn default() -> Self {
        AnalysisOptions {
            model: ModelSpec::Quadratic,
            reduce_alpha: None,
            fit_summary: true,
            box_cox: true,
        }
    }
}

/// Everything [`analyze`] computes: the final fit (after reduction if asked) and the extras.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Analysis {
    /// The fit of the final model (the reduced one when `reduce_alpha` was given).
    pub fit: FitResult,
    /// The elimination steps, when reduction was asked for.
    pub reduction: Option<reduce::Reduction>,
    /// Design-Expert's fit summary, when asked for and computable.
    pub fit_summary: Option<summary::FitSummary>,
    /// Box–Cox suggestion, when asked for and the response is positive.
    pub box_cox: Option<boxcox::BoxCox>,
    /// Ridge analysis, when the stationary point lies outside the coded cube (or does not exist).
    pub ridge: Option<canonical::Ridge>,
    /// The response's range over the design against its replicate noise.
    #[serde(default)]
    pub noise: Option<noise::NoiseCheck>,
}

/// The JSON contract of an analysis (`remora fit --json`, the service's
/// `/analysis`): the fit's fields at the top level (in their order), then the
/// extras, then `constant: false` (a constant response has no analysis; callers
/// report it as `constant: true` with its value, see [`DoeError::ConstantResponse`]).
#[derive(Serialize)]
pub struct AnalysisJson<'a> {
    #[serde(flatten)]
    pub fit: &'a FitResult,
    pub fit_summary: &'a Option<summary::FitSummary>,
    pub reduction: &'a Option<reduce::Reduction>,
    pub box_cox: &'a Option<boxcox::BoxCox>,
    pub ridge: &'a Option<canonical::Ridge>,
    pub noise: &'a Option<noise::NoiseCheck>,
    pub constant: bool,
    pub estimable: bool,
}

impl Analysis {
    /// The analysis in its JSON shape ([`AnalysisJson`]).
    pub fn json(&self) -> AnalysisJson<'_> {
        AnalysisJson {
            fit: &self.fit,
            fit_summary: &self.fit_summary,
            reduction: &self.reduction,
            box_cox: &self.box_cox,
            ridge: &self.ridge,
            noise: &self.noise,
            constant: false,
            estimable: true,
        }
    }
}

/// Observations from a design and the responses of its runs (in the design's
/// standard order, `runs[i]` ↔ `responses[i]`): the factors keep the design's coding
/// and a blocked design's blocks become block labels.
pub fn observations_from_design(
    design: &Design,
    response_name: &str,
    responses: &[f64],
) -> Result<Observations, DoeError> {
    let obs = Observations::new(
        design.factors.clone(),
        design.runs.iter().map(|r| r.actual.clone()).collect(),
        response_name,
        responses.to_vec(),
    )?;
    if design.blocks > 1 {
        obs.with_blocks(design.runs.iter().map(|r| r.block.to_string()).collect())
    } else {
        Ok(obs)
    }
}

/// [`analyze`] for the responses of a design's runs (see [`observations_from_design`]).
pub fn analyze_design(
    design: &Design,
    response_name: &str,
    responses: &[f64],
    opts: &AnalysisOptions,
) -> Result<Analysis, DoeError> {
    analyze(
        &observations_from_design(design, response_name, responses)?,
        opts,
    )
}

/// Fits `model` to the observations and computes the requested extras.
///
/// `obs` holds the factors (their low/high define the coding), the runs in actual
/// units and the response.
///
/// A response that does not vary (see [`noise::constant_value`]) has no ANOVA:
/// it is refused with [`DoeError::ConstantResponse`], which carries its value.
pub fn analyze(obs: &Observations, opts: &AnalysisOptions) -> Result<Analysis, DoeError> {
    // squares of values past 1e150 overflow: every statistic would be NaN
    if let Some(big) = obs.response.iter().find(|v| v.abs() > 1e150) {
        return Err(DoeError::Data(format!(
            "response '{}' has a value of {big:e}: its square overflows, so no sum of squares \
             exists; rescale it (other units)",
            obs.response_name
        )));
    }
    if let Some(value) = noise::constant_value(&obs.response) {
        return Err(DoeError::ConstantResponse {
            name: obs.response_name.clone(),
            value,
            runs: obs.response.len(),
        });
    }
    let terms = opts.model.terms(obs.factors.len())?;
    let (fit, reduction) = match opts.reduce_alpha {
        Some(alpha) => {
            let red = reduce::backward_elimination(obs, &terms, alpha)?;
            let fit = fit::fit_terms(obs, &red.final_terms_parsed(obs.factors.len())?)?;
            (fit, Some(red))
        }
        None => (fit::fit_terms(obs, &terms)?, None),
    };
    let fit_summary = if opts.fit_summary {
        summary::fit_summary(obs).ok()
    } else {
        None
    };
    let box_cox = if opts.box_cox {
        boxcox::box_cox(obs, &fit.model_terms()).ok()
    } else {
        None
    };
    let ridge = match &fit.canonical {
        Some(c) if !c.inside_cube => canonical::ridge_analysis(&fit, 1.0, 10).ok(),
        _ => None,
    };
    Ok(Analysis {
        fit,
        reduction,
        fit_summary,
        box_cox,
        ridge,
        noise: Some(noise::noise_check(obs)),
    })
}

/// A factor level as written in the runs CSV: 12 significant digits, so a
/// level computed as 0.49999999999999994 reads 0.5 (the design's precision).
pub fn fmt_level(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return v.to_string();
    }
    let digits = 11 - v.abs().log10().floor() as i32;
    let p = 10f64.powi(digits.clamp(0, 300));
    let r = (v * p).round() / p;
    if r.is_finite() {
        r.to_string()
    } else {
        v.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::fmt_level;

    #[test]
    fn levels_are_written_at_the_designs_precision() {
        assert_eq!(fmt_level(0.49999999999999994), "0.5");
        assert_eq!(fmt_level(10.000000000000002), "10");
        assert_eq!(fmt_level(-1.0 / 3.0), "-0.333333333333");
        assert_eq!(fmt_level(2e-5), "0.00002");
        assert_eq!(fmt_level(0.0), "0");
        assert_eq!(fmt_level(14.0), "14");
    }
}
