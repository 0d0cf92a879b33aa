//! The time step as a fraction of the Rayleigh time of the smallest/softest particle.

use super::materials::{rayleigh_time, Material};
use serde::{Deserialize, Serialize};

/// Default fraction of the Rayleigh time. LAMMPS and LIGGGHTS blow up at 0.2 with
/// Table 1's sticky contacts and are clean at 0.05; see README ("Stable time step")
/// for what this engine was measured to tolerate.
pub const DEFAULT_FRACTION: f64 = 0.1;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TimeStep {
    pub rayleigh_time_s: f64,
    pub fraction: f64,
    pub dt_s: f64,
}

impl TimeStep {
    /// Smallest Rayleigh time over the given (material, radius) particles × `fraction`.
    pub fn rayleigh<'a>(
        parts: impl IntoIterator<Item = (&'a Material, f64)>,
        fraction: f64,
    ) -> Option<TimeStep> {
        let tr = parts
            .into_iter()
            .map(|(m, r)| rayleigh_time(m, r))
            .fold(f64::INFINITY, f64::min);
        (tr.is_finite() && fraction > 0.0).then_some(TimeStep {
            rayleigh_time_s: tr,
            fraction,
            dt_s: tr * fraction,
        })
    }
}
