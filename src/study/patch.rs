//! Writing factor levels into a scenario template at dotted paths, and scenario
//! errors as the fields they concern.

use super::FieldError;
use crate::dem::scenarios::{ScenarioError, ScenarioSpec};
use serde_json::Value;

/// Writes the number `v` at the dotted `path` of a JSON spec (objects made
/// on the way; a whole number as an integer, so integer parameters take it):
/// the one patcher behind study factors and `simulate --sweep`. Refuses to
/// replace a value that is not a number.
pub fn set_number(root: &mut Value, path: &str, v: f64) -> Result<(), String> {
    *set_path(root, path)? = number(v);
    Ok(())
}

/// A level as JSON: a whole number as an integer (so integer parameters such
/// as `series_points` take it), anything else as a float.
pub(super) fn number(v: f64) -> Value {
    if v.fract() == 0.0 && v.abs() < 9.0e15 {
        return Value::from(v as i64);
    }
    serde_json::Number::from_f64(v)
        .map(Value::Number)
        .unwrap_or(Value::Null)
}

/// The slot at a dotted path, creating missing objects on the way; refuses to
/// replace a non-numeric value.
fn set_path<'a>(root: &'a mut Value, path: &str) -> Result<&'a mut Value, String> {
    let mut cur = root;
    let segs: Vec<&str> = path.split('.').collect();
    for (k, seg) in segs.iter().enumerate() {
        let Some(obj) = cur.as_object_mut() else {
            return Err(format!(
                "`{}` is not an object in the spec",
                segs[..k].join(".")
            ));
        };
        let last = k + 1 == segs.len();
        let slot = obj.entry(seg.to_string()).or_insert_with(|| {
            if last {
                Value::Null
            } else {
                Value::Object(Default::default())
            }
        });
        if last && !(slot.is_number() || slot.is_null()) {
            return Err(format!(
                "`{path}` holds {} in the spec, not a number",
                kind_of(slot)
            ));
        }
        cur = slot;
    }
    Ok(cur)
}

fn kind_of(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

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
