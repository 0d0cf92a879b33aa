//! The one structured input error the libraries share: where (a dotted JSON
//! path into the input, `factors[1].high`, `walls[0].shape.radius`) and why.
//! The service maps it once to problem+json (`field` = the path) and the CLI
//! to its one-line error (`path: reason`).

use serde::Serialize;

#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct FieldError {
    /// Dotted path of the offending input (empty: the input as a whole).
    pub path: String,
    pub reason: String,
}

impl FieldError {
    pub fn new(path: impl Into<String>, reason: impl Into<String>) -> Self {
        FieldError {
            path: path.into(),
            reason: reason.into(),
        }
    }

    /// The same error seen from one level up: `radius` under `shape` is
    /// `shape.radius` (an index prefix joins without a dot: `walls[0]`).
    pub fn under(mut self, prefix: &str) -> Self {
        self.path = match (prefix.is_empty(), self.path.is_empty()) {
            (true, _) => self.path,
            (false, true) => prefix.to_string(),
            (false, false) if self.path.starts_with('[') => format!("{prefix}{}", self.path),
            (false, false) => format!("{prefix}.{}", self.path),
        };
        self
    }

    /// Reads `path: reason` text (what the older string errors of the
    /// sub-modules say); text without a leading path is a reason for `""`.
    pub fn from_text(text: &str) -> Self {
        match text.split_once(": ") {
            Some((p, r)) if !p.is_empty() && !p.contains(' ') => FieldError::new(p, r),
            _ => FieldError::new("", text),
        }
    }
}

impl std::fmt::Display for FieldError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.path.is_empty() {
            write!(f, "{}", self.reason)
        } else {
            write!(f, "{}: {}", self.path, self.reason)
        }
    }
}

impl std::error::Error for FieldError {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_compose_and_print_as_one_line() {
        let e = FieldError::new("radius", "must be > 0")
            .under("shape")
            .under("walls[0]");
        assert_eq!(e.path, "walls[0].shape.radius");
        assert_eq!(e.to_string(), "walls[0].shape.radius: must be > 0");
        let i = FieldError::new("[2]", "bad").under("factors");
        assert_eq!(i.path, "factors[2]");
        assert_eq!(FieldError::new("", "bad").under("spec").path, "spec");
        let t = FieldError::from_text("axis: must be a non-zero finite vector");
        assert_eq!(
            (t.path.as_str(), t.reason.as_str()),
            ("axis", "must be a non-zero finite vector")
        );
        let plain = FieldError::from_text("the pour column cannot hold it: 5 sites");
        assert_eq!(plain.path, "");
    }
}
