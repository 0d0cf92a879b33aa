//! Studies: a scenario template, factors mapped onto dotted paths of it, a
//! design, the responses to record and the goals. Pure (no I/O, no async): it
//! turns a study into validated design points and turns the points' results into
//! an analysis and an optimum, so the service and `remora study run` share it.
//!
//! It is the one place that knows both `dem` (scenario specs) and `doe`
//! (designs); neither of those knows the other.

use crate::dem::scenarios::limits::JobLimits;
use crate::dem::scenarios::{Fidelity, ScenarioError, ScenarioSpec};
use crate::doe::{self, optimize::Goal, AnalysisOptions, Design, DoeError, Factor, ModelSpec};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;

/// Most centre points a study may ask for.
pub const MAX_CENTER_POINTS: usize = 50;
/// Most factors a study may have (the BBD tables stop at 7; CCD/3^k grow fast).
pub const MAX_FACTORS: usize = 7;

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

impl StudySpec {
    pub fn doe_factors(&self) -> Vec<Factor> {
        self.factors
            .iter()
            .map(|f| Factor {
                name: f.name.trim().to_string(),
                unit: f.unit.trim().to_string(),
                low: f.low,
                high: f.high,
            })
            .collect()
    }

    /// [`StudySpec::plan`], with every design point checked against a queue's
    /// per-job `limits` (the confirmation run is checked when it is queued):
    /// an error names the factor level or template field to change and the
    /// design point.
    pub fn plan_within(&self, limits: &JobLimits) -> Result<Plan, FieldError> {
        let plan = self.plan()?;
        for (p, run) in plan.points.iter().zip(&plan.design.runs) {
            if let Err(e) = limits.check(&p.spec) {
                let f = self.point_error(&e, &run.actual, true);
                return Err(FieldError::new(
                    f.path,
                    format!("design point {} (std order): {}", p.std_order, f.reason),
                ));
            }
        }
        Ok(plan)
    }

    /// Validates everything that can be checked before running and builds the
    /// design points. Every error names its field.
    pub fn plan(&self) -> Result<Plan, FieldError> {
        if self.name.trim().is_empty() {
            return Err(FieldError::new("name", "must not be empty"));
        }
        if self.factors.is_empty() {
            return Err(FieldError::new("factors", "at least one factor is needed"));
        }
        if self.factors.len() > MAX_FACTORS {
            return Err(FieldError::new(
                "factors",
                format!("at most {MAX_FACTORS} factors"),
            ));
        }
        let factors = self.doe_factors();
        for (i, (f, sf)) in factors.iter().zip(&self.factors).enumerate() {
            if let Err(e) = f.validate() {
                let field = if f.name.is_empty() {
                    "name"
                } else if !f.low.is_finite() {
                    "low"
                } else {
                    "high"
                };
                return Err(FieldError::new(
                    format!("factors[{i}].{field}"),
                    e.to_string(),
                ));
            }
            if sf.parameter.trim().is_empty() || sf.parameter.split('.').any(str::is_empty) {
                return Err(FieldError::new(
                    format!("factors[{i}].parameter"),
                    "must be a dotted path such as `ribs.strip_depth_mm`",
                ));
            }
            if sf.parameter == "kind" || sf.parameter == "fidelity" {
                return Err(FieldError::new(
                    format!("factors[{i}].parameter"),
                    format!("`{}` is not a numeric parameter", sf.parameter),
                ));
            }
            for (j, other) in self.factors[..i].iter().enumerate() {
                if other.name.trim() == f.name {
                    return Err(FieldError::new(
                        format!("factors[{i}].name"),
                        format!("duplicates factors[{j}].name"),
                    ));
                }
                if other.parameter == sf.parameter {
                    return Err(FieldError::new(
                        format!("factors[{i}].parameter"),
                        format!("duplicates factors[{j}].parameter"),
                    ));
                }
            }
        }
        if self.responses.is_empty() {
            return Err(FieldError::new(
                "responses",
                "at least one response (a scalar of the scenario result) is needed",
            ));
        }
        for (i, r) in self.responses.iter().enumerate() {
            if r.trim().is_empty() {
                return Err(FieldError::new(
                    format!("responses[{i}]"),
                    "must not be empty",
                ));
            }
            if self.responses[..i].contains(r) {
                return Err(FieldError::new(format!("responses[{i}]"), "listed twice"));
            }
        }
        for (i, g) in self.goals.iter().enumerate() {
            let at = |f: &str| format!("goals[{i}].{f}");
            if !self.responses.contains(&g.response) {
                return Err(FieldError::new(
                    at("response"),
                    format!("`{}` is not one of the responses", g.response),
                ));
            }
            if self.goals[..i].iter().any(|o| o.response == g.response) {
                return Err(FieldError::new(at("response"), "has a goal already"));
            }
            for (name, v) in [("low", g.low), ("high", g.high), ("target", g.target)] {
                if v.is_some_and(|v| !v.is_finite()) {
                    return Err(FieldError::new(at(name), "must be a finite number"));
                }
            }
            if let (Some(l), Some(h)) = (g.low, g.high) {
                if l >= h {
                    return Err(FieldError::new(at("low"), "must be below high"));
                }
            }
            if g.goal == Goal::Target && g.target.is_none() {
                return Err(FieldError::new(
                    at("target"),
                    "a target goal needs a target",
                ));
            }
            if !(1..=5).contains(&g.importance) {
                return Err(FieldError::new(at("importance"), "must be 1 to 5"));
            }
            for (name, w) in [("weight_low", g.weight_low), ("weight_high", g.weight_high)] {
                if !(w.is_finite() && w > 0.0) {
                    return Err(FieldError::new(at(name), "must be a finite number > 0"));
                }
            }
        }
        let design = self.build_design(&factors)?;
        self.check_model(&design)?;
        let template = self.template()?;
        // a response must be a scalar the scenario can give, or every run
        // would finish before the study could say so
        if let Ok(spec) = scenario_from_value(&template) {
            let names = spec.scalar_names();
            for (i, r) in self.responses.iter().enumerate() {
                if !names.contains(&r.as_str()) {
                    return Err(FieldError::new(
                        format!("responses[{i}]"),
                        format!(
                            "`{r}` is not a scalar of the {} scenario; it gives: {}",
                            template["kind"].as_str().unwrap_or("?"),
                            names.join(", ")
                        ),
                    ));
                }
            }
        }
        let mut points = Vec::with_capacity(design.runs.len());
        for run in &design.runs {
            let mut scenario = template.clone();
            let mut values = BTreeMap::new();
            for (i, (sf, &v)) in self.factors.iter().zip(&run.actual).enumerate() {
                set_number(&mut scenario, &sf.parameter, v)
                    .map_err(|m| FieldError::new(format!("factors[{i}].parameter"), m))?;
                values.insert(factors[i].name.clone(), v);
            }
            self.put_run_seed(&mut scenario, run.std_order as u64);
            let spec = self.check_point(&scenario, &run.actual)?;
            points.push(Point {
                std_order: run.std_order,
                run_order: run.run_order,
                block: run.block,
                factors: values,
                particles: spec.particle_count(),
                spec,
                scenario,
            });
        }
        Ok(Plan { design, points })
    }

    fn build_design(&self, factors: &[Factor]) -> Result<Design, FieldError> {
        let d = &self.design;
        if d.center_points > MAX_CENTER_POINTS {
            return Err(FieldError::new(
                "design.center_points",
                format!("at most {MAX_CENTER_POINTS}"),
            ));
        }
        if d.blocks && d.kind != DesignType::Bbd {
            return Err(FieldError::new(
                "design.blocks",
                "only BBDs have blocks here",
            ));
        }
        if d.alpha.is_some() && d.kind != DesignType::Ccd {
            return Err(FieldError::new("design.alpha", "only CCDs have an alpha"));
        }
        let built = match d.kind {
            DesignType::Bbd => doe::design::box_behnken(factors, d.center_points, d.blocks),
            DesignType::Factorial => doe::design::three_level_factorial(factors, d.center_points),
            DesignType::Ccd => {
                let (variant, alpha) = parse_alpha(d.alpha.as_deref().unwrap_or("rotatable"))
                    .map_err(|m| FieldError::new("design.alpha", m))?;
                doe::design::central_composite(factors, variant, alpha, d.center_points, false)
            }
        };
        let mut design = built.map_err(|e| match e {
            DoeError::InvalidFactor { .. } => FieldError::new("factors", e.to_string()),
            _ => FieldError::new("design.type", e.to_string()),
        })?;
        if let Some(seed) = d.seed {
            design.randomize(seed);
        }
        Ok(design)
    }

    /// The design must have enough distinct points and runs for the model.
    fn check_model(&self, design: &Design) -> Result<(), FieldError> {
        let terms = self
            .design
            .model
            .terms(design.factors.len())
            .map_err(|e| FieldError::new("design.model", e.to_string()))?;
        let mut distinct: Vec<&Vec<f64>> = Vec::new();
        for r in &design.runs {
            if !distinct.contains(&&r.coded) {
                distinct.push(&r.coded);
            }
        }
        let p = terms.len() + design.blocks.saturating_sub(1);
        if distinct.len() < terms.len() {
            return Err(FieldError::new(
                "design.model",
                DoeError::TooFewDistinctPoints {
                    terms: terms.len(),
                    distinct: distinct.len(),
                }
                .to_string(),
            ));
        }
        if design.runs.len() <= p {
            return Err(FieldError::new(
                "design.model",
                DoeError::TooFewRuns {
                    terms: p,
                    runs: design.runs.len(),
                }
                .to_string(),
            ));
        }
        Ok(())
    }

    /// The template with the study's fidelity written in, validated as a scenario.
    fn template(&self) -> Result<Value, FieldError> {
        let mut t = self.scenario.clone();
        let Some(obj) = t.as_object_mut() else {
            return Err(FieldError::new(
                "scenario",
                "must be a scenario spec object with a `kind`",
            ));
        };
        if !obj.contains_key("kind") {
            return Err(FieldError::new("scenario.kind", "missing (e.g. `pulloff`)"));
        }
        obj.insert(
            "fidelity".into(),
            serde_json::to_value(self.fidelity).unwrap_or_default(),
        );
        let spec: ScenarioSpec =
            scenario_from_value(&t).map_err(|e| scenario_field_error("scenario", &e))?;
        spec.validate()
            .map_err(|e| scenario_field_error("scenario", &e))?;
        Ok(t)
    }

    /// The seed the run with standard order `index` places its paste with
    /// (see [`DesignSpec::replicate_seeds`]): SplitMix64 of the study's seed
    /// (`design.seed`, else the template's `seed`, else 1) and `index`, kept
    /// to 32 bits so every JSON reader holds it exactly. `None` when the study
    /// keeps the template's seed, or a factor drives `seed` itself.
    pub fn run_seed(&self, index: u64) -> Option<u64> {
        if !self.design.replicate_seeds || self.factors.iter().any(|f| f.parameter == "seed") {
            return None;
        }
        let base = self
            .design
            .seed
            .or_else(|| self.scenario.get("seed").and_then(Value::as_u64))
            .unwrap_or(1);
        let mut rng = crate::dem::scenarios::factory::Rng::new(
            base ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15),
        );
        Some(rng.next_u64() >> 32)
    }

    /// Writes the run's own seed into its scenario (when the study draws one).
    fn put_run_seed(&self, scenario: &mut Value, index: u64) {
        if let (Some(seed), Some(obj)) = (self.run_seed(index), scenario.as_object_mut()) {
            obj.insert("seed".into(), Value::from(seed));
        }
    }

    /// The point's scenario parsed and validated, or the factor it went wrong on.
    fn check_point(&self, scenario: &Value, levels: &[f64]) -> Result<ScenarioSpec, FieldError> {
        scenario_from_value(scenario).map_err(|e| self.point_error(&e, levels, false))
    }

    /// A design point's error (at factor `levels`) as the field to change: the
    /// factor whose level it is, else (for a limit, `on_template`) the
    /// template's field.
    fn point_error(&self, err: &ScenarioError, levels: &[f64], on_template: bool) -> FieldError {
        let msg = err.to_string();
        // an integer parameter at a level that is not a whole number
        if [
            "expected usize",
            "expected u64",
            "expected u32",
            "expected i64",
            "expected u16",
        ]
        .iter()
        .any(|x| msg.contains(x))
        {
            if let Some((i, sf)) = self
                .factors
                .iter()
                .enumerate()
                .find(|(i, _)| levels[*i].fract() != 0.0)
            {
                return FieldError::new(
                    format!("factors[{i}].parameter"),
                    format!(
                        "`{}` takes whole numbers, but the design puts it at {} (choose levels and a design whose points are whole numbers, e.g. a BBD with an even range)",
                        sf.parameter, levels[i]
                    ),
                );
            }
        }
        for (i, sf) in self.factors.iter().enumerate() {
            // an unknown key on the path (serde names the first one it meets)
            if sf
                .parameter
                .split('.')
                .any(|seg| msg.contains(&format!("unknown field `{seg}`")))
            {
                return FieldError::new(
                    format!("factors[{i}].parameter"),
                    format!(
                        "`{}` is not a parameter of the scenario: {msg}",
                        sf.parameter
                    ),
                );
            }
        }
        for (i, sf) in self.factors.iter().enumerate() {
            let last = sf.parameter.rsplit('.').next().unwrap_or(&sf.parameter);
            // a value error names its path; serde's parse errors only name the
            // value they met
            let named = err
                .field_error()
                .is_some_and(|f| f.path == sf.parameter || f.path == last)
                || msg.starts_with(&format!("spec: invalid value: {last}"));
            if named {
                let v = levels[i];
                // coded levels come back through floating point
                let near = |x: f64| (v - x).abs() <= 1e-9 * (sf.high - sf.low).abs().max(x.abs());
                let which = if near(sf.low) {
                    "low"
                } else if near(sf.high) {
                    "high"
                } else {
                    "parameter"
                };
                let reason = err.field_error().map_or(msg.clone(), |f| f.reason.clone());
                return FieldError::new(
                    format!("factors[{i}].{which}"),
                    format!(
                        "level {} of `{}` is out of range: {reason}",
                        crate::doe::fmt_level(v),
                        sf.parameter
                    ),
                );
            }
        }
        if on_template {
            return scenario_field_error("scenario", err);
        }
        FieldError::new(
            "factors",
            format!("a design point is not a valid scenario: {msg}"),
        )
    }
}

fn parse_alpha(s: &str) -> Result<(doe::design::CcdVariant, Option<f64>), String> {
    use doe::design::CcdVariant;
    Ok(match s {
        "rotatable" => (CcdVariant::Circumscribed, None),
        "face" | "face_centred" | "face_centered" => (CcdVariant::FaceCentred, None),
        "inscribed" => (CcdVariant::Inscribed, None),
        other => match other.parse::<f64>() {
            Ok(a) if a.is_finite() && a > 0.0 => (CcdVariant::Circumscribed, Some(a)),
            _ => return Err("rotatable, face, inscribed or a number > 0".into()),
        },
    })
}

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
fn number(v: f64) -> Value {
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

/// Analysis options for a study's response (the study's model unless overridden).
pub fn analysis_options(model: ModelSpec, reduce_alpha: Option<f64>) -> AnalysisOptions {
    AnalysisOptions {
        model,
        reduce_alpha,
        fit_summary: true,
        box_cox: true,
    }
}

/// The responses of every design point, in the design's standard order. Errors
/// (as text) when a point has no value for the response.
pub fn response_column(
    design: &Design,
    results: &BTreeMap<usize, BTreeMap<String, f64>>,
    response: &str,
) -> Result<Vec<f64>, String> {
    design
        .runs
        .iter()
        .map(|r| {
            let scalars = results
                .get(&r.std_order)
                .ok_or_else(|| format!("run {} (std order) has no result", r.std_order))?;
            scalars.get(response).copied().ok_or_else(|| {
                format!(
                    "the results have no scalar `{response}` (they have: {})",
                    scalars.keys().cloned().collect::<Vec<_>>().join(", ")
                )
            })
        })
        .collect()
}

/// What one response of a finished study gives: its analysis, or why there is
/// none. One response without an analysis never costs the others theirs.
#[derive(Debug, Clone)]
pub enum ResponseAnalysis {
    Fitted(Box<doe::Analysis>),
    /// The response does not vary over the design (range zero or inside
    /// rounding): no ANOVA exists, and its goal cannot steer the optimum.
    Constant {
        response: String,
        value: f64,
        runs: usize,
        reason: String,
    },
    /// It varies, but the model cannot be fitted to it (aliased or singular
    /// terms, too few runs), or the results do not hold it.
    NotEstimable {
        response: String,
        reason: String,
    },
}

impl ResponseAnalysis {
    pub fn response(&self) -> &str {
        match self {
            ResponseAnalysis::Fitted(a) => &a.fit.response,
            ResponseAnalysis::Constant { response, .. }
            | ResponseAnalysis::NotEstimable { response, .. } => response,
        }
    }

    pub fn fitted(&self) -> Option<&doe::Analysis> {
        match self {
            ResponseAnalysis::Fitted(a) => Some(a),
            _ => None,
        }
    }

    /// Why there is no analysis (`None` when there is one).
    pub fn reason(&self) -> Option<&str> {
        match self {
            ResponseAnalysis::Fitted(_) => None,
            ResponseAnalysis::Constant { reason, .. }
            | ResponseAnalysis::NotEstimable { reason, .. } => Some(reason),
        }
    }

    /// The JSON: an analysis in the shape of `remora fit --json` (with
    /// `constant: false, estimable: true`), or `{response, constant, estimable,
    /// reason}` (and `value`, `runs` for a constant response).
    pub fn to_json(&self) -> Value {
        match self {
            ResponseAnalysis::Fitted(a) => serde_json::to_value(a.json()).unwrap_or(Value::Null),
            ResponseAnalysis::Constant {
                response,
                value,
                runs,
                reason,
            } => serde_json::json!({
                "response": response, "constant": true, "estimable": false,
                "value": number(*value), "runs": runs, "reason": reason,
            }),
            ResponseAnalysis::NotEstimable { response, reason } => serde_json::json!({
                "response": response, "constant": false, "estimable": false, "reason": reason,
            }),
        }
    }
}

/// Analyses one response of a finished study's runs. A constant response, a
/// model the runs cannot support and a scalar the results lack are outcomes,
/// not errors.
pub fn analyze_response(
    design: &Design,
    results: &BTreeMap<usize, BTreeMap<String, f64>>,
    response: &str,
    opts: &AnalysisOptions,
) -> ResponseAnalysis {
    let not_estimable = |reason: String| ResponseAnalysis::NotEstimable {
        response: response.to_string(),
        reason,
    };
    let ys = match response_column(design, results, response) {
        Ok(ys) => ys,
        Err(m) => return not_estimable(m),
    };
    match doe::analyze_design(design, response, &ys, opts) {
        Ok(a) => ResponseAnalysis::Fitted(Box::new(a)),
        Err(e @ DoeError::ConstantResponse { value, runs, .. }) => ResponseAnalysis::Constant {
            response: response.to_string(),
            value,
            runs,
            reason: e.to_string(),
        },
        Err(e) => not_estimable(format!("the model cannot be fitted: {e}")),
    }
}

/// A ranked optimum as the API reports it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolutionView {
    pub rank: usize,
    pub factors: BTreeMap<String, f64>,
    pub coded: BTreeMap<String, f64>,
    pub predicted: BTreeMap<String, f64>,
    pub desirability: f64,
    /// Per response: CI and PI of the prediction.
    pub intervals: Vec<doe::optimize::ResponsePrediction>,
}

/// A factor whose compared levels the runs cannot tell apart.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IndistinctLevels {
    pub factor: String,
    /// The level pairs (actual units) that gave identical results.
    pub levels: Vec<[f64; 2]>,
    /// Pairs of runs that differ only in this factor's level.
    pub pairs: usize,
    pub message: String,
}

/// Factors whose compared levels the runs cannot tell apart: every pair of runs
/// that differ only in the factor's level gave, to rounding, the same value of
/// every response that varies over the design. Either the model's answer does
/// not depend on the factor (the JKR pull-off force does not depend on the
/// preload: a finding), or its level never reaches what the scenario measures
/// (a simulated window that hides it, a level rounded away: an artefact the fit
/// would report as "no effect"). The study cannot tell which; it names the
/// factor so the user can. A factor needs at least one such pair.
pub fn indistinct_levels(
    spec: &StudySpec,
    design: &Design,
    results: &BTreeMap<usize, BTreeMap<String, f64>>,
) -> Vec<IndistinctLevels> {
    let varying: Vec<&String> = spec
        .responses
        .iter()
        .filter(|r| {
            response_column(design, results, r)
                .is_ok_and(|ys| doe::noise::constant_value(&ys).is_none())
        })
        .collect();
    if varying.is_empty() {
        return Vec::new();
    }
    let same = |a: f64, b: f64| {
        (a - b).abs() <= doe::noise::CONSTANT_RELATIVE_RANGE * a.abs().max(b.abs())
    };
    let mut out = Vec::new();
    for (i, f) in spec.factors.iter().enumerate() {
        let mut pairs = 0;
        let mut levels: Vec<[f64; 2]> = Vec::new();
        let mut all_same = true;
        for (ia, a) in design.runs.iter().enumerate() {
            for b in &design.runs[ia + 1..] {
                let only_i = a
                    .coded
                    .iter()
                    .zip(&b.coded)
                    .enumerate()
                    .all(|(j, (x, y))| ((x - y).abs() > 1e-9) == (j == i));
                if !only_i {
                    continue;
                }
                let (Some(ra), Some(rb)) = (results.get(&a.std_order), results.get(&b.std_order))
                else {
                    continue;
                };
                pairs += 1;
                let lv = [a.actual[i].min(b.actual[i]), a.actual[i].max(b.actual[i])];
                if !levels.contains(&lv) {
                    levels.push(lv);
                }
                all_same &= varying.iter().all(|r| match (ra.get(*r), rb.get(*r)) {
                    (Some(&x), Some(&y)) => same(x, y),
                    _ => true,
                });
            }
        }
        if pairs > 0 && all_same {
            let name = f.name.trim();
            let lv = levels
                .iter()
                .map(|[x, y]| format!("{x} and {y}"))
                .collect::<Vec<_>>()
                .join(", ");
            out.push(IndistinctLevels {
                factor: name.to_string(),
                levels,
                pairs,
                message: format!(
                    "factor `{name}`: the {pairs} pair(s) of runs that differ only in its level \
                     ({lv}) gave identical {}: either the model's answer does not depend on \
                     `{}` (its effects are then exactly zero: a finding), or the level does not \
                     reach what the scenario measures (a simulated window that hides it, a \
                     level rounded away); check which before trusting the fit's verdict on \
                     `{name}`",
                    varying
                        .iter()
                        .map(|r| format!("`{r}`"))
                        .collect::<Vec<_>>()
                        .join(", "),
                    f.parameter
                ),
            });
        }
    }
    out
}

/// A goal the optimum leaves out, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SkippedGoal {
    pub response: String,
    pub reason: String,
}

/// The optimum of a finished study: the solutions over the goals that can take
/// part, the goals left out and why, and warnings on the rest.
#[derive(Debug, Clone)]
pub struct OptimumOutcome {
    /// The fits of the responses whose goals take part.
    pub fits: Vec<doe::FitResult>,
    /// `None` when no goal is left (then `reason` says why).
    pub optimization: Option<doe::optimize::Optimization>,
    pub skipped: Vec<SkippedGoal>,
    /// Factors whose levels the runs cannot tell apart ([`indistinct_levels`]).
    pub indistinct_levels: Vec<IndistinctLevels>,
    /// Each factor with indistinct levels, each skipped goal, and each response whose range is
    /// not above its replicate noise, in one sentence that names it.
    pub warnings: Vec<String>,
    /// Why there are no solutions.
    pub reason: Option<String>,
}

/// Fits every response with a goal and maximises the overall desirability over
/// the goals that can take part: a goal on a constant response, on a response
/// the model cannot be fitted to, or whose limits cannot be resolved is left
/// out with a warning that names it. When none is left the outcome has no
/// optimisation and says why.
pub fn optimum(
    spec: &StudySpec,
    design: &Design,
    results: &BTreeMap<usize, BTreeMap<String, f64>>,
) -> OptimumOutcome {
    let indistinct = indistinct_levels(spec, design, results);
    let mut out = OptimumOutcome {
        fits: Vec::new(),
        optimization: None,
        skipped: Vec::new(),
        warnings: indistinct.iter().map(|f| f.message.clone()).collect(),
        indistinct_levels: indistinct,
        reason: None,
    };
    if spec.goals.is_empty() {
        out.reason = Some("the study has no goals to optimise".into());
        return out;
    }
    let opts = analysis_options(spec.design.model.clone(), None);
    let mut goals = Vec::new();
    for g in &spec.goals {
        let an = analyze_response(design, results, &g.response, &opts);
        let skip = match an.fitted() {
            None => an.reason().map(str::to_string),
            Some(a) => {
                let goal = g.to_doe();
                let resolved = if goal.goal == Goal::None {
                    Ok(())
                } else {
                    doe::optimize::resolve_goals(
                        std::slice::from_ref(&a.fit),
                        std::slice::from_ref(&goal),
                    )
                    .map(|_| ())
                };
                match resolved {
                    Err(e) => Some(e.to_string()),
                    Ok(()) => {
                        if let Some(n) = a.noise.as_ref().filter(|n| n.noise_limited) {
                            out.warnings.push(format!(
                                "`{}` takes part in the optimum but {}",
                                g.response,
                                n.verdict.trim_start_matches("NOT ABOVE NOISE: ")
                            ));
                        }
                        out.fits.push(a.fit.clone());
                        goals.push(goal);
                        None
                    }
                }
            }
        };
        if let Some(reason) = skip {
            out.warnings.push(format!(
                "the goal on `{}` is left out of the desirability: {reason}",
                g.response
            ));
            out.skipped.push(SkippedGoal {
                response: g.response.clone(),
                reason,
            });
        }
    }
    if goals.is_empty() {
        out.reason = Some(format!(
            "no goal is left to optimise: the goal on {} was left out (see skipped_goals for why)",
            out.skipped
                .iter()
                .map(|s| format!("`{}`", s.response))
                .collect::<Vec<_>>()
                .join(", ")
        ));
        return out;
    }
    let oo = doe::optimize::OptimizeOptions {
        seed: spec.design.seed.unwrap_or(1),
        max_solutions: 5,
        ..Default::default()
    };
    match doe::optimize::optimize(&out.fits, &goals, &oo) {
        Ok(o) => out.optimization = Some(o),
        Err(e) => out.reason = Some(format!("the optimisation has no solution: {e}")),
    }
    out
}

impl SolutionView {
    pub fn from_solution(names: &[String], s: &doe::optimize::Solution) -> SolutionView {
        SolutionView {
            rank: s.rank,
            factors: names
                .iter()
                .cloned()
                .zip(s.actual.iter().copied())
                .collect(),
            coded: names.iter().cloned().zip(s.coded.iter().copied()).collect(),
            predicted: s
                .responses
                .iter()
                .map(|r| (r.response.clone(), r.predicted))
                .collect(),
            desirability: s.desirability,
            intervals: s.responses.clone(),
        }
    }
}

/// The template with the factor values of a point (in actual units) written
/// in, and the same parsed.
pub fn scenario_at(spec: &StudySpec, actual: &[f64]) -> Result<(Value, ScenarioSpec), FieldError> {
    let mut t = spec.template()?;
    for (i, (sf, &v)) in spec.factors.iter().zip(actual).enumerate() {
        set_number(&mut t, &sf.parameter, v)
            .map_err(|m| FieldError::new(format!("factors[{i}].parameter"), m))?;
    }
    // a seed of its own, after every design run's (standard orders 1..=n)
    spec.put_run_seed(&mut t, CONFIRMATION_SEED_INDEX);
    let parsed = spec.check_point(&t, actual)?;
    Ok((t, parsed))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn study() -> StudySpec {
        parse_json(
            br#"{"name":"t","factors":[
              {"name":"speed","unit":"m/s","low":0.001,"high":0.003,"parameter":"speed_m_s"},
              {"name":"radius","unit":"mm","low":0.5,"high":0.9,"parameter":"particle_radius_mm"},
              {"name":"preload","unit":"um","low":10,"high":30,"parameter":"preload_overlap_um"}],
              "design":{"type":"bbd","center_points":3,"seed":7},
              "scenario":{"kind":"pulloff"},
              "responses":["peak_force_n"],
              "goals":[{"response":"peak_force_n","goal":"maximize"}]}"#,
        )
        .unwrap()
    }

    fn seeds(s: &StudySpec) -> Vec<Option<u64>> {
        s.plan()
            .unwrap()
            .points
            .iter()
            .map(|p| p.scenario.get("seed").and_then(Value::as_u64))
            .collect()
    }

    #[test]
    fn every_run_draws_its_own_seed_from_the_study_seed_unless_told_not_to() {
        let s = study();
        let a = seeds(&s);
        assert_eq!(a.len(), 15);
        let mut distinct: Vec<u64> = a.iter().map(|v| v.unwrap()).collect();
        distinct.sort_unstable();
        distinct.dedup();
        assert_eq!(
            distinct.len(),
            15,
            "the centre points must not repeat one run"
        );
        // the parsed spec runs that seed too, and it fits a JSON number exactly
        let plan = s.plan().unwrap();
        for p in &plan.points {
            let seed = p.scenario["seed"].as_u64().unwrap();
            assert!(seed < 1 << 32);
            let ScenarioSpec::Pulloff(ps) = &p.spec else {
                panic!()
            };
            assert_eq!(ps.seed, seed);
        }
        // deterministic: the same study gives the same seeds, by standard order
        assert_eq!(seeds(&s), a);
        for (p, seed) in plan.points.iter().zip(&a) {
            assert_eq!(*seed, s.run_seed(p.std_order as u64));
        }
        // another study seed, other seeds
        let mut t = s.clone();
        t.design.seed = Some(8);
        assert_ne!(seeds(&t), a);
        // the confirmation run gets one of its own
        let (conf, _) = scenario_at(&s, &[0.002, 0.7, 20.0]).unwrap();
        assert!(!distinct.contains(&conf["seed"].as_u64().unwrap()));
        // replicate_seeds: false keeps the template's seed everywhere
        let mut k = s.clone();
        k.design.replicate_seeds = false;
        k.scenario["seed"] = Value::from(5);
        assert!(seeds(&k).iter().all(|v| *v == Some(5)));
        // a factor that drives the seed itself wins
        let mut f = s.clone();
        f.factors[2].parameter = "seed".into();
        f.factors[2].low = 1.0;
        f.factors[2].high = 3.0;
        assert!(f.run_seed(1).is_none());
    }

    #[test]
    fn replicate_seeds_is_on_by_default_and_can_be_turned_off_in_json() {
        assert!(study().design.replicate_seeds);
        let s: StudySpec = parse_json(
            br#"{"name":"t","factors":[{"name":"a","low":0,"high":1,"parameter":"speed_m_s"}],
              "design":{"type":"factorial","replicate_seeds":false},
              "scenario":{"kind":"pulloff"},"responses":["peak_force_n"]}"#,
        )
        .unwrap();
        assert!(!s.design.replicate_seeds);
    }

    #[test]
    fn responses_must_be_scalars_of_the_scenario() {
        let mut s = study();
        s.responses.push("thickness_cv".into());
        let e = s.plan().unwrap_err();
        assert_eq!(e.path, "responses[1]");
        assert!(e.reason.contains("peak_force_n"), "{e}");
    }

    #[test]
    fn integer_parameters_take_whole_levels_and_name_the_factor_otherwise() {
        let mut s = study();
        s.factors[0] = StudyFactor {
            name: "points".into(),
            unit: String::new(),
            low: 50.0,
            high: 150.0,
            parameter: "series_points".into(),
        };
        let p = s.plan().unwrap();
        assert!(p
            .points
            .iter()
            .any(|pt| pt.scenario["series_points"] == serde_json::json!(100)));
        s.factors[0].high = 151.0;
        let e = s.plan().unwrap_err();
        assert_eq!(e.path, "factors[0].parameter", "{e}");
        assert!(
            e.reason.contains("whole numbers") && e.reason.contains("100.5"),
            "{e}"
        );
    }

    #[test]
    fn a_byte_order_mark_is_skipped_and_nan_is_named() {
        let mut text = b"\xef\xbb\xbf".to_vec();
        text.extend_from_slice(serde_json::to_string(&study()).unwrap().as_bytes());
        assert_eq!(parse_json::<StudySpec>(&text).unwrap(), study());
        let e = parse_json::<StudySpec>(br#"{"name": NaN}"#).unwrap_err();
        assert!(e.reason.contains("found `NaN"), "{e}");
    }

    #[test]
    fn plan_writes_levels_at_paths() {
        let p = study().plan().unwrap();
        assert_eq!(p.points.len(), 15);
        let pt = &p.points[0];
        assert_eq!(pt.scenario["speed_m_s"], serde_json::json!(0.001));
        assert_eq!(pt.scenario["fidelity"], serde_json::json!("quick"));
    }

    #[test]
    fn errors_name_the_field() {
        let mut s = study();
        s.factors[1].parameter = "nope.deeper".into();
        assert_eq!(s.plan().unwrap_err().path, "factors[1].parameter");
        let mut s = study();
        s.factors[0].high = 5.0;
        assert_eq!(s.plan().unwrap_err().path, "factors[0].high");
        let mut s = study();
        s.design.model = ModelSpec::Cubic;
        s.design.center_points = 0;
        assert_eq!(s.plan().unwrap_err().path, "design.model");
        let e = parse_json::<StudySpec>(
            br#"{"name":"x","factors":[{"name":"a","low":1,"high":2,"parameter":"p","bogus":1}]}"#,
        )
        .unwrap_err();
        assert!(e.path.starts_with("factors[0]"), "{e:?}");
        let e = parse_json::<StudySpec>(br#"{"name":"x"}"#).unwrap_err();
        assert_eq!(e.path, "factors", "{e:?}");
    }

    /// Results of every design point: `flat` constant, `bowl` a quadratic with
    /// its minimum inside the cube at coded (0.5, 0.2, -0.3), `noisy` missing.
    fn results(plan: &Plan) -> BTreeMap<usize, BTreeMap<String, f64>> {
        plan.design
            .runs
            .iter()
            .map(|r| {
                let x = &r.coded;
                let bowl =
                    1.0 + (x[0] - 0.5).powi(2) + (x[1] - 0.2).powi(2) + 0.5 * (x[2] + 0.3).powi(2);
                let m = BTreeMap::from([("flat".to_string(), 12.5), ("bowl".to_string(), bowl)]);
                (r.std_order, m)
            })
            .collect()
    }

    fn two_goal_study(goals: &[(&str, Goal)]) -> StudySpec {
        let mut s = study();
        s.responses = vec!["flat".into(), "bowl".into(), "noisy".into()];
        s.goals = goals.iter().map(|(r, g)| GoalSpec::new(r, *g)).collect();
        s
    }

    #[test]
    fn a_constant_response_is_reported_and_left_out_of_the_optimum() {
        let s = two_goal_study(&[("flat", Goal::Minimize), ("bowl", Goal::Minimize)]);
        let plan = study().plan().unwrap();
        let res = results(&plan);
        let opts = analysis_options(ModelSpec::Quadratic, None);
        let flat = analyze_response(&plan.design, &res, "flat", &opts);
        assert!(
            matches!(flat, ResponseAnalysis::Constant { value, runs: 15, .. } if value == 12.5),
            "{flat:?}"
        );
        let j = flat.to_json();
        assert_eq!(j["constant"], true);
        assert_eq!(j["value"], 12.5);
        assert!(j["reason"].as_str().unwrap().contains("no ANOVA"), "{j}");
        let bowl = analyze_response(&plan.design, &res, "bowl", &opts);
        assert_eq!(bowl.to_json()["constant"], false);
        assert!(bowl.fitted().is_some());

        let o = optimum(&s, &plan.design, &res);
        assert_eq!(o.skipped.len(), 1);
        assert_eq!(o.skipped[0].response, "flat");
        assert!(o.warnings[0].contains("`flat`"), "{:?}", o.warnings);
        assert!(o.reason.is_none());
        let opt = o.optimization.unwrap();
        assert_eq!(opt.goals.len(), 1);
        // the bowl's minimum (1 at coded (0.5, 0.2, -0.3)) lies below every observed
        // value, so the best solution reaches full desirability there
        let best = &opt.solutions[0];
        let low = opt.goals[0].low;
        assert!(best.desirability > 0.999, "{best:?}");
        assert!(best.responses[0].predicted <= low + 1e-9, "{best:?}");
    }

    #[test]
    fn with_no_goal_left_the_optimum_says_why() {
        let s = two_goal_study(&[("flat", Goal::Maximize), ("noisy", Goal::Minimize)]);
        let plan = study().plan().unwrap();
        let res = results(&plan);
        let o = optimum(&s, &plan.design, &res);
        assert!(o.optimization.is_none());
        assert_eq!(o.skipped.len(), 2);
        // a response the results do not hold is not estimable, and says so
        assert!(
            o.skipped[1].reason.contains("no scalar `noisy`"),
            "{:?}",
            o.skipped
        );
        let why = o.reason.unwrap();
        assert!(why.contains("`flat`") && why.contains("`noisy`"), "{why}");
        let mut none = s.clone();
        none.goals.clear();
        assert!(optimum(&none, &plan.design, &res).reason.is_some());
    }

    #[test]
    fn a_model_the_runs_cannot_support_is_not_estimable_and_keeps_the_others() {
        let plan = study().plan().unwrap();
        let res = results(&plan);
        let cubic = analysis_options(ModelSpec::Cubic, None);
        let an = analyze_response(&plan.design, &res, "bowl", &cubic);
        match &an {
            ResponseAnalysis::NotEstimable { reason, .. } => {
                assert!(reason.contains("cannot be fitted"), "{reason}")
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(an.to_json()["estimable"], false);
    }

    #[test]
    fn a_factor_whose_levels_the_runs_cannot_tell_apart_is_named() {
        let mut s = two_goal_study(&[("noc", Goal::Minimize)]);
        s.responses = vec!["flat".into(), "noc".into()];
        let plan = study().plan().unwrap();
        let mut res = results(&plan);
        for r in &plan.design.runs {
            let x = &r.coded;
            // the third factor (preload) never reaches this response
            res.get_mut(&r.std_order)
                .unwrap()
                .insert("noc".into(), 2.0 + x[0] - (x[1] - 0.3).powi(2));
        }
        let found = indistinct_levels(&s, &plan.design, &res);
        assert_eq!(found.len(), 1, "{found:?}");
        assert_eq!(found[0].factor, "preload");
        assert_eq!(found[0].pairs, 4);
        assert_eq!(found[0].levels, vec![[10.0, 30.0]]);
        assert!(found[0].message.contains("`preload_overlap_um`"));
        let o = optimum(&s, &plan.design, &res);
        assert_eq!(o.indistinct_levels, found);
        assert!(o.warnings[0].starts_with("factor `preload`: the 4 pair(s)"));
        // a factor that does reach a response is not named
        s.responses.push("bowl".into());
        assert!(indistinct_levels(&s, &plan.design, &res).is_empty());
    }
}
