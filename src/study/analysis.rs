//! A finished study's results: each response's analysis, the factors whose levels
//! the runs cannot tell apart, and the optimum over the goals.

use super::patch::number;
use super::StudySpec;
use crate::doe::{self, optimize::Goal, AnalysisOptions, Design, DoeError, ModelSpec};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;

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
