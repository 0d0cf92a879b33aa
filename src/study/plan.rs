//! Validating a study and planning its design points: every check names the field
//! to change, and a point's error names the factor level behind it.

use super::{
    scenario_field_error, scenario_from_value, set_number, DesignType, FieldError, Plan, Point,
    StudySpec, CONFIRMATION_SEED_INDEX, MAX_CENTER_POINTS, MAX_FACTORS,
};
use crate::dem::scenarios::limits::JobLimits;
use crate::dem::scenarios::{ScenarioError, ScenarioSpec};
use crate::doe::{self, optimize::Goal, Design, DoeError, Factor};
use serde_json::Value;
use std::collections::BTreeMap;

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
        // a comparison the study asks for must be one it can run
        self.check_comparison()?;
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
    ///
    /// [`DesignSpec::replicate_seeds`]: super::DesignSpec::replicate_seeds
    pub fn run_seed(&self, index: u64) -> Option<u64> {
        if !self.design.replicate_seeds || self.factors.iter().any(|f| f.parameter == "seed") {
            return None;
        }
        Some(self.replicate_seed(index))
    }

    /// The seed drawn for index `index` from the study's seed, whatever
    /// `replicate_seeds` says (the comparison's replicates always draw their own).
    pub(super) fn replicate_seed(&self, index: u64) -> u64 {
        let base = self
            .design
            .seed
            .or_else(|| self.scenario.get("seed").and_then(Value::as_u64))
            .unwrap_or(1);
        let mut rng = crate::dem::scenarios::factory::Rng::new(
            base ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15),
        );
        rng.next_u64() >> 32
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
