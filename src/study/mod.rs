//! Studies: a scenario template, factors mapped onto dotted paths of it, a
//! design, the responses to record and the goals. Pure (no I/O, no async): it
//! turns a study into validated design points and turns the points' results into
//! an analysis and an optimum, so the service and `remora study run` share it.
//!
//! It is the one place that knows both `dem` (scenario specs) and `doe`
//! (designs); neither of those knows the other.

mod analysis;
mod comparison;
mod patch;
mod plan;
mod spec;

pub use analysis::{
    analysis_options, analyze_response, indistinct_levels, optimum, response_column,
    IndistinctLevels, OptimumOutcome, ResponseAnalysis, SkippedGoal, SolutionView,
};
pub use comparison::{
    compare_arms, Arm, BaselineSpec, ComparisonPlan, ComparisonSpec, COMPARISON_LEVEL,
};
pub use patch::{scenario_field_error, scenario_from_value, set_number};
pub use plan::scenario_at;
pub use spec::{DesignSpec, DesignType, GoalSpec, Plan, Point, StudyFactor, StudySpec};

/// Most centre points a study may ask for.
pub const MAX_CENTER_POINTS: usize = 50;
/// Most factors a study may have (the BBD tables stop at 7; CCD/3^k grow fast).
pub const MAX_FACTORS: usize = 7;

/// Bad input, with the path it concerns (`factors[1].high`): the one error
/// type of the libraries.
pub use crate::error::FieldError;

/// The seed index of a study's confirmation run: past any design's runs.
pub const CONFIRMATION_SEED_INDEX: u64 = 1 << 32;

/// Parses JSON into `T`; the error names the path where it failed.
pub fn parse_json<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, FieldError> {
    // a UTF-8 byte-order mark, as some editors write, is not content
    let bytes = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes);
    let de = &mut serde_json::Deserializer::from_slice(bytes);
    match serde_path_to_error::deserialize::<_, T>(de) {
        Ok(v) => Ok(v),
        Err(e) => {
            let path = e.path().to_string();
            let inner = e.into_inner();
            let text = String::from_utf8_lossy(bytes);
            let detail = crate::dem::scenarios::json_error(&text, &inner);
            let field = if path == "." || path.is_empty() {
                // a syntax error before any field, or a missing top-level field
                missing_field(&inner.to_string()).unwrap_or_else(|| "body".into())
            } else {
                path
            };
            Err(FieldError::new(field, detail))
        }
    }
}

fn missing_field(msg: &str) -> Option<String> {
    let rest = msg.strip_prefix("missing field `")?;
    Some(rest.split('`').next()?.to_string())
}

#[cfg(test)]
mod tests;
