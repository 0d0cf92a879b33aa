//! Factors: a name, a unit and the low/high levels that define coding
//! between actual units and −1…+1.

use crate::doe::error::DoeError;
use serde::{Deserialize, Serialize};

/// Factor letters as Design-Expert assigns them (the letter I is skipped).
pub const LETTERS: &str = "ABCDEFGHJKLMNOPQRSTUVWXYZ";

/// The letter of factor `i` (0-based): A, B, C, …
pub fn letter(i: usize) -> char {
    LETTERS.as_bytes().get(i).map(|&b| b as char).unwrap_or('?')
}

/// One experimental factor. Coded −1 is `low`, +1 is `high`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Factor {
    pub name: String,
    #[serde(default)]
    pub unit: String,
    pub low: f64,
    pub high: f64,
}

impl Factor {
    /// A factor with levels `low < high`.
    pub fn new(name: &str, unit: &str, low: f64, high: f64) -> Result<Factor, DoeError> {
        let f = Factor {
            name: name.trim().to_string(),
            unit: unit.trim().to_string(),
            low,
            high,
        };
        f.validate()?;
        Ok(f)
    }

    /// Checks that the levels are finite and `low < high`.
    pub fn validate(&self) -> Result<(), DoeError> {
        if self.name.is_empty() {
            return Err(DoeError::InvalidFactor {
                name: self.name.clone(),
                reason: "empty name".into(),
            });
        }
        if !self.low.is_finite() || !self.high.is_finite() {
            return Err(DoeError::InvalidFactor {
                name: self.name.clone(),
                reason: "levels must be finite numbers".into(),
            });
        }
        if self.low >= self.high {
            return Err(DoeError::InvalidFactor {
                name: self.name.clone(),
                reason: format!("low ({}) must be below high ({})", self.low, self.high),
            });
        }
        Ok(())
    }

    /// Parses `Name[unit]=low:high` (the unit part is optional).
    pub fn parse(spec: &str) -> Result<Factor, DoeError> {
        let bad = |reason: &str| DoeError::InvalidFactor {
            name: spec.to_string(),
            reason: format!("{reason} (expected 'Name[unit]=low:high')"),
        };
        let (lhs, rhs) = spec.rsplit_once('=').ok_or_else(|| bad("no '='"))?;
        let (name, unit) = match lhs.find('[') {
            Some(i) => {
                let rest = &lhs[i + 1..];
                let j = rest.rfind(']').ok_or_else(|| bad("unclosed '['"))?;
                (&lhs[..i], &rest[..j])
            }
            None => (lhs, ""),
        };
        let (lo, hi) = rhs
            .split_once(':')
            .ok_or_else(|| bad("no ':' between low and high"))?;
        let lo: f64 = lo.trim().parse().map_err(|_| bad("low is not a number"))?;
        let hi: f64 = hi.trim().parse().map_err(|_| bad("high is not a number"))?;
        Factor::new(name, unit, lo, hi)
    }

    /// The centre level (coded 0).
    pub fn center(&self) -> f64 {
        0.5 * (self.low + self.high)
    }

    /// Half the range (one coded unit in actual units).
    pub fn half_range(&self) -> f64 {
        0.5 * (self.high - self.low)
    }

    /// Actual → coded.
    pub fn to_coded(&self, actual: f64) -> f64 {
        (actual - self.center()) / self.half_range()
    }

    /// Coded → actual.
    pub fn to_actual(&self, coded: f64) -> f64 {
        self.center() + coded * self.half_range()
    }

    /// A factor named `name` whose coding spans the observed values (min → −1, max → +1).
    pub fn from_data(name: &str, values: &[f64]) -> Result<Factor, DoeError> {
        let lo = values.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = values.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        if values.is_empty() {
            return Err(DoeError::Data(format!("factor '{name}' has no values")));
        }
        if lo == hi {
            return Err(DoeError::ConstantFactor {
                name: name.to_string(),
                value: lo,
            });
        }
        Factor::new(name, "", lo, hi)
    }
}
