//! The scenarios' error type and its helpers: field paths of nested errors, the
//! JSON error with its line, and the range checks the kinds share.

use super::super::world::SimError;
use crate::error::FieldError;

/// The field path of an error raised at `path` whose message starts with a
/// path of its own (a family's `TryFrom` names its parameter:
/// `tangential.relaxation_time_s: must be ...`): one path, the shared segment
/// once (`contact_model.tangential` + `tangential.relaxation_time_s` is
/// `contact_model.tangential.relaxation_time_s`).
pub(super) fn join_error_path(path: &str, message: &str) -> (String, String) {
    let is_path = |q: &str| {
        !q.is_empty()
            && q.chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '[' | ']'))
    };
    match message.split_once(": ") {
        Some((q, reason)) if is_path(q) => {
            let last = path.rsplit('.').next().unwrap_or("");
            let first = q.split(['.', '[']).next().unwrap_or("");
            let joined = if path.is_empty() {
                q.to_string()
            } else if last == first {
                format!("{path}{}", &q[first.len()..])
            } else {
                format!("{path}.{q}")
            };
            (joined, reason.to_string())
        }
        _ => (path.to_string(), message.to_string()),
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// Malformed JSON or an unknown/mistyped field (serde's message names it).
    #[error("spec: {0}")]
    Parse(String),
    /// A value out of range or inconsistent, with its path.
    #[error("{0}")]
    Invalid(FieldError),
    #[error(transparent)]
    Sim(#[from] SimError),
}

/// For `skip_serializing_if`: `creep_speedup` left at 1 is not written.
pub(crate) fn is_one(v: &f64) -> bool {
    *v == 1.0
}

pub(crate) fn one() -> f64 {
    1.0
}

/// For `skip_serializing_if`: a key left at 0 is not written.
pub(crate) fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// `Ok` for a finite number > 0, else an error naming `field`.
pub(crate) fn positive(field: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ScenarioError::field(
            field,
            format!("must be a finite number > 0 (got {v})"),
        ))
    }
}

impl ScenarioError {
    /// `field: reason`, unless the reason already names the field (or a
    /// field under it: `ribs.strip_depth_mm: ...`), whose path is then kept.
    pub fn field(field: &str, reason: impl std::fmt::Display) -> Self {
        let reason = reason.to_string();
        if let Some(rest) = reason.strip_prefix(field) {
            if let Some(r) = rest.strip_prefix(':') {
                return ScenarioError::Invalid(FieldError::new(field, r.trim_start()));
            }
            if rest.starts_with('.') {
                let e = FieldError::from_text(&reason);
                if e.path.starts_with(field) {
                    return ScenarioError::Invalid(e);
                }
            }
        }
        ScenarioError::Invalid(FieldError::new(field, reason))
    }

    /// The path and reason of a value error (none for a parse error, whose
    /// text is serde's).
    pub fn field_error(&self) -> Option<&FieldError> {
        match self {
            ScenarioError::Invalid(e) | ScenarioError::Sim(SimError::Invalid(e)) => Some(e),
            _ => None,
        }
    }
}

/// serde_json's message, plus what stands where a syntax error was found
/// (`NaN` is not JSON, nor a stray byte-order mark), so the user sees it.
pub fn json_error(text: &str, e: &serde_json::Error) -> String {
    let msg = e.to_string();
    if !matches!(
        e.classify(),
        serde_json::error::Category::Syntax | serde_json::error::Category::Eof
    ) || e.line() == 0
    {
        return msg;
    }
    let Some(line) = text.lines().nth(e.line() - 1) else {
        return msg;
    };
    let at: String = line
        .chars()
        .skip(e.column().saturating_sub(1))
        .take(12)
        .collect();
    let at = at.trim_end();
    if at.is_empty() {
        return msg;
    }
    let hint = if at.starts_with("NaN") || at.starts_with("Infinity") || at.starts_with("-Infinity")
    {
        " (not a JSON number: write a finite number)"
    } else if at.starts_with('\u{feff}') {
        " (a byte-order mark: save the file as UTF-8 without BOM)"
    } else {
        ""
    };
    format!("{msg}: found `{at}`{hint}")
}
