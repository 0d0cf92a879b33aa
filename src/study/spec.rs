//! The study as posted: its factors, design, goals and the design points it plans.

use crate::dem::scenarios::{Fidelity, ScenarioSpec};
use crate::doe::{self, optimize::Goal, Design, ModelSpec};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;

/// A study as posted (`POST /api/v1/studies`, `remora study run FILE`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudySpec {
    pub name: String,
    /// Free text (e.g. which scenario kind the template needs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    pub factors: Vec<StudyFactor>,
    pub design: DesignSpec,
    /// The scenario template: any `ScenarioSpec` JSON (`kind` selects the scenario).
    pub scenario: Value,
    /// Names of `SimResult.scalars` to record and fit.
    pub responses: Vec<String>,
    #[serde(default)]
    pub goals: Vec<GoalSpec>,
    /// Written into the template's `fidelity` field of every point.
    #[serde(default)]
    pub fidelity: Fidelity,
    /// The optimum against a baseline over replicate seeds (the paper's
    /// bionic-versus-original test, §3.3); absent: 5 replicates against the
    /// scenario's default baseline (rib_drop: the flat tape), when it has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub comparison: Option<super::comparison::ComparisonSpec>,
}

/// A factor and the template parameter it sets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyFactor {
    pub name: String,
    #[serde(default)]
    pub unit: String,
    pub low: f64,
    pub high: f64,
    /// Dotted path into the scenario template, e.g. `ribs.strip_depth_mm`.
    pub parameter: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DesignType {
    Bbd,
    Ccd,
    Factorial,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignSpec {
    #[serde(rename = "type")]
    pub kind: DesignType,
    #[serde(default = "default_center")]
    pub center_points: usize,
    /// Randomises the run order (the standard order is kept as `std_order`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// The model the design must support and the analysis fits (default quadratic).
    #[serde(default = "default_model")]
    pub model: ModelSpec,
    /// CCD only: `rotatable` (default), `face`, `inscribed` or a number.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha: Option<String>,
    /// BBD only: the published orthogonal blocks (4–7 factors).
    #[serde(default)]
    pub blocks: bool,
    /// Each run draws its own placement seed (written into its scenario's
    /// `seed`) from the study's seed and its standard order, so replicated
    /// points (centre points) measure the DEM's placement noise and give the
    /// lack-of-fit test its pure error. `false` runs every point with the
    /// template's `seed` (replicates are then copies of one run).
    #[serde(default = "yes")]
    pub replicate_seeds: bool,
}

fn yes() -> bool {
    true
}

fn default_center() -> usize {
    3
}
fn default_model() -> ModelSpec {
    ModelSpec::Quadratic
}

/// A goal for one response (`doe::optimize::ResponseGoal` with defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalSpec {
    pub response: String,
    pub goal: Goal,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub low: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub high: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<f64>,
    #[serde(default = "one")]
    pub weight_low: f64,
    #[serde(default = "one")]
    pub weight_high: f64,
    #[serde(default = "three")]
    pub importance: u32,
}

fn one() -> f64 {
    1.0
}
fn three() -> u32 {
    3
}

impl GoalSpec {
    /// A goal with the defaults a posted one gets (weights 1, importance 3).
    pub fn new(response: &str, goal: Goal) -> GoalSpec {
        let d = doe::optimize::ResponseGoal::new(response, goal);
        GoalSpec {
            response: d.response,
            goal: d.goal,
            low: None,
            high: None,
            target: None,
            weight_low: d.weight_low,
            weight_high: d.weight_high,
            importance: d.importance,
        }
    }

    pub fn to_doe(&self) -> doe::optimize::ResponseGoal {
        doe::optimize::ResponseGoal {
            response: self.response.clone(),
            goal: self.goal,
            low: self.low,
            high: self.high,
            target: self.target,
            weight_low: self.weight_low,
            weight_high: self.weight_high,
            importance: self.importance,
        }
    }
}

/// One design point, ready to store and run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Point {
    pub std_order: usize,
    pub run_order: usize,
    pub block: usize,
    /// Factor values in actual units, by factor name.
    pub factors: BTreeMap<String, f64>,
    /// The template with the values written in (validated).
    pub scenario: Value,
    /// The same, parsed: what the point runs.
    pub spec: ScenarioSpec,
    /// Particles it will simulate (for per-job limits), when the spec tells.
    pub particles: Option<u64>,
}

/// A validated study: its design and points.
#[derive(Debug, Clone)]
pub struct Plan {
    pub design: Design,
    pub points: Vec<Point>,
}
