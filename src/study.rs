//! Studies: a scenario template, factors mapped onto dotted paths of it, a
//! design, the responses to record and the goals. Pure (no I/O, no async): it
//! turns a study into validated design points and turns the points' results into
//! an analysis and an optimum, so the service and `remora study run` share it.
//!
//! It is the one place that knows both `dem` (scenario specs) and `doe`
//! (designs); neither of those knows the other.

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

/// Bad input, with the field it concerns (a JSON path like `factors[1].high`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FieldError {
    pub field: String,
    pub message: String,
}

impl FieldError {
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        FieldError {
            field: field.into(),
            message: message.into(),
        }
    }
}

impl std::fmt::Display for FieldError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.field, self.message)
    }
}

impl std::error::Error for FieldError {}

/// Parses JSON into `T`; the error names the path where it failed.
pub fn parse_json<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, FieldError> {
    let de = &mut serde_json::Deserializer::from_slice(bytes);
    match serde_path_to_error::deserialize::<_, T>(de) {
        Ok(v) => Ok(v),
        Err(e) => {
            let path = e.path().to_string();
            let inner = e.into_inner();
            let field = if path == "." || path.is_empty() {
                // a syntax error before any field, or a missing top-level field
                missing_field(&inner.to_string()).unwrap_or_else(|| "body".into())
            } else {
                path
            };
            Err(FieldError::new(field, inner.to_string()))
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
        let mut points = Vec::with_capacity(design.runs.len());
        for run in &design.runs {
            let mut scenario = template.clone();
            let mut values = BTreeMap::new();
            for (i, (sf, &v)) in self.factors.iter().zip(&run.actual).enumerate() {
                set_path(&mut scenario, &sf.parameter)
                    .map(|slot| *slot = number(v))
                    .map_err(|m| FieldError::new(format!("factors[{i}].parameter"), m))?;
                values.insert(factors[i].name.clone(), v);
            }
            self.check_point(&scenario, &run.actual)?;
            points.push(Point {
                std_order: run.std_order,
                run_order: run.run_order,
                block: run.block,
                factors: values,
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

    fn check_point(&self, scenario: &Value, levels: &[f64]) -> Result<(), FieldError> {
        let err = match scenario_from_value(scenario).and_then(|s| s.validate()) {
            Ok(()) => return Ok(()),
            Err(e) => e,
        };
        let msg = err.to_string();
        for (i, sf) in self.factors.iter().enumerate() {
            // an unknown key on the path (serde names the first one it meets)
            if sf
                .parameter
                .split('.')
                .any(|seg| msg.contains(&format!("unknown field `{seg}`")))
            {
                return Err(FieldError::new(
                    format!("factors[{i}].parameter"),
                    format!(
                        "`{}` is not a parameter of the scenario: {msg}",
                        sf.parameter
                    ),
                ));
            }
        }
        for (i, sf) in self.factors.iter().enumerate() {
            let last = sf.parameter.rsplit('.').next().unwrap_or(&sf.parameter);
            let named = msg.starts_with(&format!("{}:", sf.parameter))
                || msg.starts_with(&format!("{last}:"))
                || msg.starts_with(&format!("spec: invalid value: {last}"));
            if named {
                let v = levels[i];
                let which = if v == sf.low {
                    "low"
                } else if v == sf.high {
                    "high"
                } else {
                    "parameter"
                };
                return Err(FieldError::new(
                    format!("factors[{i}].{which}"),
                    format!("level {v} of `{}` is out of range: {msg}", sf.parameter),
                ));
            }
        }
        Err(FieldError::new(
            "factors",
            format!("a design point is not a valid scenario: {msg}"),
        ))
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

fn number(v: f64) -> Value {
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
                "`{}` is not an object in the scenario template",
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
                "`{path}` holds {} in the scenario template, not a number",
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
    ScenarioSpec::from_json(&v.to_string())
}

/// Maps a scenario error onto a field under `prefix` (`scenario.speed_m_s`).
pub fn scenario_field_error(prefix: &str, e: &ScenarioError) -> FieldError {
    let msg = e.to_string();
    if let ScenarioError::Invalid(s) = e {
        if let Some((f, _)) = s.split_once(':') {
            if !f.contains(' ') {
                return FieldError::new(format!("{prefix}.{f}"), msg);
            }
        }
    }
    if let Some(rest) = msg.split("unknown field `").nth(1) {
        if let Some(f) = rest.split('`').next() {
            return FieldError::new(format!("{prefix}.{f}"), msg);
        }
    }
    FieldError::new(prefix, msg)
}

/// The particle count of a scenario (for the per-job limit); `None` when
/// the spec cannot tell.
pub fn estimated_particles(spec: &ScenarioSpec) -> Option<u64> {
    spec.particle_count()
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

/// The JSON of an analysis, field for field the shape of `remora fit --json`:
/// the fit's fields at the top level, then the extras.
pub fn analysis_json(an: &doe::Analysis) -> String {
    #[derive(Serialize)]
    struct FitJson<'a> {
        #[serde(flatten)]
        fit: &'a doe::FitResult,
        fit_summary: &'a Option<doe::summary::FitSummary>,
        reduction: &'a Option<doe::reduce::Reduction>,
        box_cox: &'a Option<doe::boxcox::BoxCox>,
        ridge: &'a Option<doe::canonical::Ridge>,
    }
    serde_json::to_string(&FitJson {
        fit: &an.fit,
        fit_summary: &an.fit_summary,
        reduction: &an.reduction,
        box_cox: &an.box_cox,
        ridge: &an.ridge,
    })
    .unwrap_or_else(|_| "null".into())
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

/// Fits every response with a goal and maximises the overall desirability.
pub fn optimum(
    spec: &StudySpec,
    design: &Design,
    results: &BTreeMap<usize, BTreeMap<String, f64>>,
) -> Result<(Vec<doe::FitResult>, doe::optimize::Optimization), FieldError> {
    if spec.goals.is_empty() {
        return Err(FieldError::new(
            "goals",
            "the study has no goals to optimise",
        ));
    }
    let opts = analysis_options(spec.design.model.clone(), None);
    let mut fits = Vec::new();
    for g in &spec.goals {
        let ys = response_column(design, results, &g.response)
            .map_err(|m| FieldError::new("responses", m))?;
        let an = doe::analyze_design(design, &g.response, &ys, &opts)
            .map_err(|e| FieldError::new("design.model", e.to_string()))?;
        fits.push(an.fit);
    }
    let goals: Vec<_> = spec.goals.iter().map(GoalSpec::to_doe).collect();
    let oo = doe::optimize::OptimizeOptions {
        seed: spec.design.seed.unwrap_or(1),
        max_solutions: 5,
        ..Default::default()
    };
    let opt = doe::optimize::optimize(&fits, &goals, &oo)
        .map_err(|e| FieldError::new("goals", e.to_string()))?;
    Ok((fits, opt))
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

/// The template with the factor values of a point (in actual units) written in.
pub fn scenario_at(spec: &StudySpec, actual: &[f64]) -> Result<Value, FieldError> {
    let mut t = spec.template()?;
    for (i, (sf, &v)) in spec.factors.iter().zip(actual).enumerate() {
        set_path(&mut t, &sf.parameter)
            .map(|slot| *slot = number(v))
            .map_err(|m| FieldError::new(format!("factors[{i}].parameter"), m))?;
    }
    spec.check_point(&t, actual)?;
    Ok(t)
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
        assert_eq!(s.plan().unwrap_err().field, "factors[1].parameter");
        let mut s = study();
        s.factors[0].high = 5.0;
        assert_eq!(s.plan().unwrap_err().field, "factors[0].high");
        let mut s = study();
        s.design.model = ModelSpec::Cubic;
        s.design.center_points = 0;
        assert_eq!(s.plan().unwrap_err().field, "design.model");
        let e = parse_json::<StudySpec>(
            br#"{"name":"x","factors":[{"name":"a","low":1,"high":2,"parameter":"p","bogus":1}]}"#,
        )
        .unwrap_err();
        assert!(e.field.starts_with("factors[0]"), "{e:?}");
        let e = parse_json::<StudySpec>(br#"{"name":"x"}"#).unwrap_err();
        assert_eq!(e.field, "factors", "{e:?}");
    }
}
