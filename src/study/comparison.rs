//! The optimum against a baseline (the paper's closing test, §3.3: the
//! optimised bionic tape against the original flat one over replicate
//! samples): the two arms' scenarios, each replicate with a seed of its own,
//! and the statistics of the two sample sets per response, as `remora compare`
//! gives them for two files.

use super::patch::{scenario_field_error, set_number};
use super::{FieldError, StudySpec, CONFIRMATION_SEED_INDEX};
use crate::dem::scenarios::ScenarioSpec;
use crate::doe::compare::{compare, summarize};
use crate::doe::optimize::Goal;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::collections::BTreeMap;

/// The confidence level of the comparison's intervals unless the study names one.
pub const COMPARISON_LEVEL: f64 = 0.95;
/// Replicates per arm unless the study names a number.
const DEFAULT_REPLICATES: usize = 5;
/// Most replicates per arm.
const MAX_REPLICATES: usize = 100;

/// `comparison` of a study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComparisonSpec {
    /// Runs per arm, each with its own placement seed; 0 turns the step off.
    #[serde(default = "default_replicates")]
    pub replicates: usize,
    /// What the optimum is compared with (default: the scenario's own
    /// baseline, for rib_drop the flat tape).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub baseline: Option<BaselineSpec>,
    /// Confidence level of the intervals (default 0.95).
    #[serde(default = "default_level")]
    pub level: f64,
}

fn default_replicates() -> usize {
    DEFAULT_REPLICATES
}
fn default_level() -> f64 {
    COMPARISON_LEVEL
}

/// The baseline arm: the optimum's scenario with `set`'s numbers written at
/// their dotted paths (the factors stay at the optimum unless `set` names them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaselineSpec {
    #[serde(default = "default_name")]
    pub name: String,
    pub set: BTreeMap<String, f64>,
}

fn default_name() -> String {
    "baseline".into()
}

/// One arm of the comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Arm {
    Optimum,
    Baseline,
}

impl Arm {
    pub fn as_str(self) -> &'static str {
        match self {
            Arm::Optimum => "optimum",
            Arm::Baseline => "baseline",
        }
    }
    pub fn parse(s: &str) -> Option<Arm> {
        match s {
            "optimum" => Some(Arm::Optimum),
            "baseline" => Some(Arm::Baseline),
            _ => None,
        }
    }
    /// The seed index of replicate `k` of this arm: past the confirmation run's.
    fn seed_index(self, k: usize) -> u64 {
        let arm = match self {
            Arm::Optimum => 1,
            Arm::Baseline => 1 << 16,
        };
        CONFIRMATION_SEED_INDEX + arm + k as u64
    }
}

/// The comparison a study runs, its defaults resolved.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ComparisonPlan {
    pub replicates: usize,
    pub level: f64,
    pub baseline: BaselineSpec,
}

/// The flat tape: no pleats, no lamellae.
fn flat_tape() -> BaselineSpec {
    BaselineSpec {
        name: "flat tape (no ribs)".into(),
        set: BTreeMap::from([
            ("ribs.longitudinal_frequency".to_string(), 0.0),
            ("ribs.transverse_frequency".to_string(), 0.0),
        ]),
    }
}

impl StudySpec {
    /// The scenario's own baseline: the flat tape for a rib_drop on generated ribs.
    fn default_baseline(&self) -> Result<BaselineSpec, String> {
        let kind = self
            .scenario
            .get("kind")
            .and_then(Value::as_str)
            .unwrap_or("?");
        let stl = self
            .scenario
            .get("surface")
            .is_some_and(|s| s.get("type").and_then(Value::as_str) == Some("stl"));
        match kind {
            "rib_drop" if !stl => Ok(flat_tape()),
            "rib_drop" => Err("the tape is a user's STL, so there is no flat tape to default to: name a baseline in comparison.baseline".into()),
            k => Err(format!(
                "the {k} scenario has no default baseline (rib_drop's is the flat tape): name one in comparison.baseline"
            )),
        }
    }

    /// The comparison the study runs once its optimum is known: `Ok(None)`
    /// with the reason when it runs none (turned off, no goals, no baseline
    /// for an unnamed one); an error names the field a study that asks for one
    /// has wrong.
    pub fn comparison_plan(&self) -> Result<Result<ComparisonPlan, String>, FieldError> {
        let asked = self.comparison.is_some();
        let c = self.comparison.clone().unwrap_or(ComparisonSpec {
            replicates: DEFAULT_REPLICATES,
            baseline: None,
            level: COMPARISON_LEVEL,
        });
        if c.replicates == 0 {
            return Ok(Err("turned off (comparison.replicates is 0)".into()));
        }
        if c.replicates < 2 || c.replicates > MAX_REPLICATES {
            return Err(FieldError::new(
                "comparison.replicates",
                format!("must be 0 (off) or 2 to {MAX_REPLICATES}: each arm's spread needs at least two runs"),
            ));
        }
        if !(c.level > 0.0 && c.level < 1.0) {
            return Err(FieldError::new(
                "comparison.level",
                "must lie strictly between 0 and 1 (e.g. 0.95)",
            ));
        }
        let refuse = |field: &str, why: String| {
            if asked {
                Err(FieldError::new(field, why))
            } else {
                Ok(Err(why))
            }
        };
        if self.goals.is_empty() {
            return refuse(
                "comparison",
                "the comparison runs at the optimum, and the study has no goals to find one".into(),
            );
        }
        if self.factors.iter().any(|f| f.parameter == "seed") {
            return refuse(
                "comparison",
                "a factor sets `seed`, so the replicates could not draw seeds of their own".into(),
            );
        }
        let baseline = match c.baseline {
            Some(b) => b,
            None => match self.default_baseline() {
                Ok(b) => b,
                Err(why) => return refuse("comparison.baseline", why),
            },
        };
        if baseline.name.trim().is_empty() {
            return Err(FieldError::new(
                "comparison.baseline.name",
                "must not be empty",
            ));
        }
        if baseline.set.is_empty() {
            return Err(FieldError::new(
                "comparison.baseline.set",
                "names no parameter: the baseline would be the optimum itself",
            ));
        }
        for (path, v) in &baseline.set {
            let at = format!("comparison.baseline.set.{path}");
            if path.trim().is_empty() || path.split('.').any(str::is_empty) {
                return Err(FieldError::new(
                    at,
                    "must be a dotted path such as `ribs.transverse_frequency`",
                ));
            }
            if ["kind", "fidelity", "seed"].contains(&path.as_str()) {
                return Err(FieldError::new(
                    at,
                    format!("`{path}` is set by the study, not by the baseline"),
                ));
            }
            if !v.is_finite() {
                return Err(FieldError::new(at, "must be a finite number"));
            }
        }
        Ok(Ok(ComparisonPlan {
            replicates: c.replicates,
            level: c.level,
            baseline,
        }))
    }

    /// [`StudySpec::comparison_plan`] when the study is posted, with its
    /// baseline built as a scenario at the design's centre: a baseline that is
    /// not a valid scenario is refused then, naming the path it sets.
    pub(super) fn check_comparison(&self) -> Result<(), FieldError> {
        if let Ok(plan) = self.comparison_plan()? {
            let centre: Vec<f64> = self
                .factors
                .iter()
                .map(|f| 0.5 * (f.low + f.high))
                .collect();
            self.arm_scenario(&plan, &centre, Arm::Baseline, 0)?;
        }
        Ok(())
    }

    /// Replicate `k`'s scenario of `arm` at the optimum `actual` (factor values
    /// in actual units), with its own seed, parsed and validated.
    pub fn arm_scenario(
        &self,
        plan: &ComparisonPlan,
        actual: &[f64],
        arm: Arm,
        k: usize,
    ) -> Result<(Value, ScenarioSpec), FieldError> {
        let (mut t, _) = super::scenario_at(self, actual)?;
        if arm == Arm::Baseline {
            for (path, &v) in &plan.baseline.set {
                set_number(&mut t, path, v)
                    .map_err(|m| FieldError::new(format!("comparison.baseline.set.{path}"), m))?;
            }
        }
        if let Some(obj) = t.as_object_mut() {
            obj.insert(
                "seed".into(),
                Value::from(self.replicate_seed(arm.seed_index(k))),
            );
        }
        let parsed = ScenarioSpec::from_value(t.clone())
            .and_then(|s| s.validate().map(|_| s))
            .map_err(|e| {
                let f = scenario_field_error("scenario", &e);
                let named = f
                    .path
                    .strip_prefix("scenario.")
                    .filter(|p| plan.baseline.set.contains_key(*p));
                match (arm, named) {
                    (Arm::Baseline, Some(p)) => FieldError::new(
                        format!("comparison.baseline.set.{p}"),
                        format!("the baseline is not a valid scenario: {}", f.reason),
                    ),
                    (Arm::Baseline, None) => FieldError::new(
                        "comparison.baseline.set",
                        format!(
                            "the baseline is not a valid scenario: {}: {}",
                            f.path, f.reason
                        ),
                    ),
                    (Arm::Optimum, _) => f,
                }
            })?;
        Ok((t, parsed))
    }
}

/// The comparison's statistics per response, from the two arms' scalars
/// (baseline = sample a, optimum = sample b, as `remora compare a b`):
/// each arm's summary, the [`crate::doe::compare::Comparison`], and the
/// improvement of the optimum in % of the baseline's mean with its interval
/// (sign by the response's goal: a smaller mean is better for `minimize`),
/// or why there is none.
pub fn compare_arms(
    spec: &StudySpec,
    level: f64,
    baseline: &[BTreeMap<String, f64>],
    optimum: &[BTreeMap<String, f64>],
) -> BTreeMap<String, Value> {
    let mut out = BTreeMap::new();
    for r in &spec.responses {
        let goal = spec.goals.iter().find(|g| &g.response == r).map(|g| g.goal);
        let take = |runs: &[BTreeMap<String, f64>]| -> Option<Vec<f64>> {
            runs.iter().map(|m| m.get(r).copied()).collect()
        };
        let mut v = json!({"goal": goal});
        let (Some(a), Some(b)) = (take(baseline), take(optimum)) else {
            v["reason"] = json!(format!("a run did not give `{r}`"));
            out.insert(r.clone(), v);
            continue;
        };
        let (Ok(sa), Ok(sb)) = (summarize(&a), summarize(&b)) else {
            v["reason"] = json!("each arm needs at least two finite values");
            out.insert(r.clone(), v);
            continue;
        };
        v["baseline"] = serde_json::to_value(&sa).unwrap_or_default();
        v["optimum"] = serde_json::to_value(&sb).unwrap_or_default();
        if sa.std_dev == 0.0 && sb.std_dev == 0.0 {
            v["reason"] = json!(format!(
                "every replicate of both arms gave the same value ({} and {}): no spread to compare",
                sa.mean, sb.mean
            ));
            out.insert(r.clone(), v);
            continue;
        }
        let Ok(mut c) = compare(&a, &b) else {
            v["reason"] = json!("the samples cannot be compared");
            out.insert(r.clone(), v);
            continue;
        };
        c.mean_change = crate::doe::compare::mean_change(&c.a, &c.b, level);
        let m = &c.mean_change;
        let sign = match goal {
            Some(Goal::Minimize) => Some(-1.0),
            Some(Goal::Maximize) => Some(1.0),
            _ => None,
        };
        match (sign, m.change_percent, m.change_percent_ci) {
            (Some(s), Some(p), ci) => {
                v["improvement_percent"] = json!(s * p);
                v["improvement_ci"] = json!(ci.map(|[l, h]| {
                    let (x, y) = (s * l, s * h);
                    [x.min(y), x.max(y)]
                }));
                let [dl, dh] = m.difference_ci;
                v["significant"] = json!(dl > 0.0 || dh < 0.0);
                if ci.is_none() {
                    v["reason"] = json!("the baseline's mean is inside its own noise: the improvement in % has no bounded interval");
                }
            }
            (Some(_), None, _) => {
                v["reason"] = json!("the baseline's mean is 0: no improvement in %");
            }
            (None, _, _) => {
                v["reason"] = json!(match goal {
                    None => "the response has no goal: no direction to call an improvement",
                    Some(_) => "a target or range goal has no direction to call an improvement",
                });
            }
        }
        v["comparison"] = serde_json::to_value(&c).unwrap_or_default();
        out.insert(r.clone(), v);
    }
    out
}
