//! Writing factor levels into a scenario template (by parameter name: a dotted
//! key or a `pair.`/`material.` field, `calib::params`), and scenario errors as
//! the fields they concern.

use super::FieldError;
use crate::dem::scenarios::{ScenarioError, ScenarioSpec};
use serde_json::Value;

pub(super) use crate::calib::params::number;
pub use crate::calib::params::set_number;

/// Parses a scenario spec from a JSON value (same errors as `ScenarioSpec::from_json`).
pub fn scenario_from_value(v: &Value) -> Result<ScenarioSpec, ScenarioError> {
    ScenarioSpec::from_value(v.clone())
}

/// Maps a scenario error onto a field under `prefix` (`scenario.speed_m_s`).
pub fn scenario_field_error(prefix: &str, e: &ScenarioError) -> FieldError {
    let msg = e.to_string();
    if let Some(f) = e.field_error() {
        if !f.path.is_empty() {
            return FieldError::new(format!("{prefix}.{}", f.path), f.reason.clone());
        }
    }
    if let Some(rest) = msg.split("unknown field `").nth(1) {
        if let Some(f) = rest.split('`').next() {
            return FieldError::new(format!("{prefix}.{f}"), msg);
        }
    }
    FieldError::new(prefix, msg)
}
