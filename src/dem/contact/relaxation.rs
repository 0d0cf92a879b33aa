//! How a family whose one variant with a parameter takes a relaxation time
//! is written in JSON (the tangential family's `maxwell_creep`, the neck's
//! `viscous_creep`): a name, or `{"type": NAME, "relaxation_time_s": τ}`.

use serde::{Deserialize, Serialize};

#[derive(Serialize, Deserialize)]
#[serde(untagged)]
pub(crate) enum RelaxationRepr {
    Name(String),
    Tagged {
        #[serde(rename = "type")]
        kind: String,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        relaxation_time_s: Option<f64>,
    },
}

impl RelaxationRepr {
    pub(crate) fn name(kind: &str) -> Self {
        RelaxationRepr::Name(kind.into())
    }

    pub(crate) fn timed(kind: &str, tau: f64) -> Self {
        RelaxationRepr::Tagged {
            kind: kind.into(),
            relaxation_time_s: Some(tau),
        }
    }

    /// Reads it for `family`: Ok((name, None)) for one of `plain` (which take
    /// no parameter), Ok((timed, Some(τ))) for the variant `timed` with a
    /// finite τ > 0; otherwise the error names the family's key (`all`: its
    /// names as the error lists them).
    pub(crate) fn read(
        self,
        family: &str,
        plain: &[&str],
        timed: &str,
        all: &str,
    ) -> Result<(String, Option<f64>), String> {
        let (kind, tau) = match self {
            RelaxationRepr::Name(k) => (k, None),
            RelaxationRepr::Tagged {
                kind,
                relaxation_time_s,
            } => (kind, relaxation_time_s),
        };
        if plain.contains(&kind.as_str()) {
            return match tau {
                None => Ok((kind, None)),
                Some(_) => Err(format!("{family}: `{kind}` takes no relaxation_time_s")),
            };
        }
        if kind != timed {
            return Err(format!("{family}: unknown model `{kind}` ({all})"));
        }
        match tau {
            Some(t) if t.is_finite() && t > 0.0 => Ok((kind, Some(t))),
            Some(t) => Err(format!(
                "{family}.relaxation_time_s: must be a finite number > 0 (got {t})"
            )),
            None => Err(format!(
                "{family}: {timed} needs relaxation_time_s: {{\"type\": \"{timed}\", \"relaxation_time_s\": 0.5}}"
            )),
        }
    }

    /// The JSON schema of what [`read`](Self::read) takes.
    pub(crate) fn schema(plain: &[&str], timed: &str) -> schemars::Schema {
        schemars::json_schema!({
            "oneOf": [
                {"type": "string", "enum": plain},
                {
                    "type": "object",
                    "additionalProperties": false,
                    "required": ["type"],
                    "properties": {"type": {"type": "string", "enum": plain}}
                },
                {
                    "type": "object",
                    "additionalProperties": false,
                    "required": ["type", "relaxation_time_s"],
                    "properties": {
                        "type": {"const": timed},
                        "relaxation_time_s": {"type": "number", "exclusiveMinimum": 0}
                    }
                }
            ]
        })
    }
}
