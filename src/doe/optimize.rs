//! Numerical optimisation of fitted responses with Derringer–Suich desirability:
//! a goal per response (minimise, maximise, target, in range, none) with weights
//! and importance, many Nelder–Mead starts inside the region (cube, or sphere for
//! rotatable designs), ranked solutions with predictions, CI and PI; and the
//! check of confirmation runs against the prediction interval.

use crate::doe::error::DoeError;
use crate::doe::fit::FitResult;
use crate::rng::Rng;
use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use serde::{Deserialize, Serialize};

/// What a response should do.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Goal {
    Maximize,
    Minimize,
    Target,
    InRange,
    None,
}

impl Goal {
    pub fn parse(s: &str) -> Result<Goal, DoeError> {
        Ok(match s.trim().to_ascii_lowercase().as_str() {
            "max" | "maximize" | "maximise" => Goal::Maximize,
            "min" | "minimize" | "minimise" => Goal::Minimize,
            "target" | "target_is" => Goal::Target,
            "range" | "in_range" | "inrange" | "in range" => Goal::InRange,
            "none" => Goal::None,
            other => {
                return Err(DoeError::InvalidGoal(format!(
                    "unknown goal '{other}' (maximize, minimize, target, range, none)"
                )))
            }
        })
    }
}

/// The goal of one response. Limits default to the observed minimum and maximum.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResponseGoal {
    pub response: String,
    pub goal: Goal,
    pub low: Option<f64>,
    pub high: Option<f64>,
    /// Required for [`Goal::Target`].
    pub target: Option<f64>,
    /// Weight (shape exponent) below the target / for maximise; default 1.
    pub weight_low: f64,
    /// Weight above the target / for minimise; default 1.
    pub weight_high: f64,
    /// Importance 1–5 (default 3): exponent in the overall desirability.
    pub importance: u32,
}

impl ResponseGoal {
    pub fn new(response: &str, goal: Goal) -> ResponseGoal {
        ResponseGoal {
            response: response.to_string(),
            goal,
            low: None,
            high: None,
            target: None,
            weight_low: 1.0,
            weight_high: 1.0,
            importance: 3,
        }
    }
}

/// A goal with its limits resolved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResolvedGoal {
    pub response: String,
    pub goal: Goal,
    pub low: f64,
    pub high: f64,
    pub target: f64,
    pub weight_low: f64,
    pub weight_high: f64,
    pub importance: u32,
}

impl ResolvedGoal {
    /// Derringer–Suich desirability of value `y`, in [0, 1].
    pub fn desirability(&self, y: f64) -> f64 {
        let (l, h) = (self.low, self.high);
        match self.goal {
            Goal::None => 1.0,
            Goal::InRange => f64::from(u8::from(y >= l && y <= h)),
            Goal::Maximize => {
                if y <= l {
                    0.0
                } else if y >= h {
                    1.0
                } else {
                    ((y - l) / (h - l)).powf(self.weight_low)
                }
            }
            Goal::Minimize => {
                if y >= h {
                    0.0
                } else if y <= l {
                    1.0
                } else {
                    ((h - y) / (h - l)).powf(self.weight_high)
                }
            }
            Goal::Target => {
                let t = self.target;
                if y < l || y > h {
                    0.0
                } else if y <= t {
                    if t == l {
                        1.0
                    } else {
                        ((y - l) / (t - l)).powf(self.weight_low)
                    }
                } else if t == h {
                    1.0
                } else {
                    ((h - y) / (h - t)).powf(self.weight_high)
                }
            }
        }
    }

    /// How far `y` is from where its desirability becomes positive (0 when it is), scaled by the range.
    fn shortfall(&self, y: f64) -> f64 {
        let span = (self.high - self.low).abs().max(1e-300);
        let d = match self.goal {
            Goal::None => 0.0,
            Goal::Maximize => (self.low - y).max(0.0),
            Goal::Minimize => (y - self.high).max(0.0),
            Goal::Target | Goal::InRange => (self.low - y).max(0.0) + (y - self.high).max(0.0),
        };
        d / span
            + if d == 0.0 && self.desirability(y) == 0.0 {
                1e-9
            } else {
                0.0
            }
    }
}

/// Where to search, in coded units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Region {
    /// The cube [−1, 1]^k.
    Cube,
    /// The ball of this radius around the centre (rotatable designs).
    Sphere { radius: f64 },
}

impl Region {
    fn project(&self, x: &mut [f64]) {
        match *self {
            Region::Cube => x.iter_mut().for_each(|v| *v = v.clamp(-1.0, 1.0)),
            Region::Sphere { radius } => {
                let n = x.iter().map(|v| v * v).sum::<f64>().sqrt();
                if n > radius {
                    x.iter_mut().for_each(|v| *v *= radius / n);
                }
            }
        }
    }
    fn sample(&self, k: usize, rng: &mut Rng) -> Vec<f64> {
        let mut x: Vec<f64> = (0..k).map(|_| 2.0 * rng.uniform() - 1.0).collect();
        if let Region::Sphere { radius } = *self {
            // Uniform in the ball: direction from rejection in the cube, radius ∝ u^{1/k}.
            loop {
                let n = x.iter().map(|v| v * v).sum::<f64>().sqrt();
                if n > 1e-12 && n <= 1.0 {
                    let r = radius * rng.uniform().powf(1.0 / k as f64);
                    x.iter_mut().for_each(|v| *v *= r / n);
                    break;
                }
                x = (0..k).map(|_| 2.0 * rng.uniform() - 1.0).collect();
            }
        }
        x
    }
}

/// Search settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OptimizeOptions {
    pub region: Region,
    /// Random starts on top of the 3^k grid (capped at 3^6 points) of starts.
    pub random_starts: usize,
    pub seed: u64,
    /// How many distinct solutions to return.
    pub max_solutions: usize,
    /// Confidence level of the intervals (0.95).
    pub level: f64,
}

impl Default for OptimizeOptions {
    fn default() -> Self {
        OptimizeOptions {
            region: Region::Cube,
            random_starts: 50,
            seed: 1,
            max_solutions: 10,
            level: 0.95,
        }
    }
}

/// One response at a solution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResponsePrediction {
    pub response: String,
    pub predicted: f64,
    pub se_mean: f64,
    pub ci_low: f64,
    pub ci_high: f64,
    pub pi_low: f64,
    pub pi_high: f64,
    pub desirability: f64,
}

/// A ranked solution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Solution {
    pub rank: usize,
    pub coded: Vec<f64>,
    pub actual: Vec<f64>,
    pub desirability: f64,
    pub responses: Vec<ResponsePrediction>,
}

/// The optimisation result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Optimization {
    pub factors: Vec<String>,
    pub goals: Vec<ResolvedGoal>,
    pub solutions: Vec<Solution>,
}

/// Resolves default limits from the observed responses of each fit.
pub fn resolve_goals(
    fits: &[FitResult],
    goals: &[ResponseGoal],
) -> Result<Vec<ResolvedGoal>, DoeError> {
    let mut out = Vec::new();
    for g in goals {
        let fit = fits
            .iter()
            .find(|f| f.response == g.response)
            .ok_or_else(|| {
                DoeError::InvalidGoal(format!("no fitted response named '{}'", g.response))
            })?;
        let obs: Vec<f64> = fit.diagnostics.iter().map(|d| d.actual).collect();
        let lo = g
            .low
            .unwrap_or_else(|| obs.iter().cloned().fold(f64::INFINITY, f64::min));
        let hi = g
            .high
            .unwrap_or_else(|| obs.iter().cloned().fold(f64::NEG_INFINITY, f64::max));
        if g.goal != Goal::None && lo >= hi {
            return Err(DoeError::InvalidGoal(format!(
                "'{}': low ({lo}) must be below high ({hi})",
                g.response
            )));
        }
        let target = match g.goal {
            Goal::Target => {
                let t = g.target.ok_or_else(|| {
                    DoeError::InvalidGoal(format!(
                        "'{}': goal target needs a target value",
                        g.response
                    ))
                })?;
                if t < lo || t > hi {
                    return Err(DoeError::InvalidGoal(format!(
                        "'{}': target {t} lies outside the limits {lo}..{hi}",
                        g.response
                    )));
                }
                t
            }
            _ => f64::NAN,
        };
        if !(1..=5).contains(&g.importance) {
            return Err(DoeError::InvalidGoal(format!(
                "'{}': importance must be 1 to 5",
                g.response
            )));
        }
        if !(g.weight_low > 0.0 && g.weight_high > 0.0) {
            return Err(DoeError::InvalidGoal(format!(
                "'{}': weights must be positive",
                g.response
            )));
        }
        out.push(ResolvedGoal {
            response: g.response.clone(),
            goal: g.goal,
            low: lo,
            high: hi,
            target,
            weight_low: g.weight_low,
            weight_high: g.weight_high,
            importance: g.importance,
        });
    }
    if out.iter().all(|g| g.goal == Goal::None) {
        return Err(DoeError::InvalidGoal(
            "at least one response needs a goal other than none".into(),
        ));
    }
    Ok(out)
}

/// Overall desirability (∏ dᵢ^{rᵢ})^{1/Σrᵢ} over responses with a goal.
pub fn overall_desirability(goals: &[ResolvedGoal], ys: &[f64]) -> f64 {
    let mut logsum = 0.0;
    let mut wsum = 0.0;
    for (g, &y) in goals.iter().zip(ys) {
        if g.goal == Goal::None {
            continue;
        }
        let d = g.desirability(y);
        if d <= 0.0 {
            return 0.0;
        }
        logsum += g.importance as f64 * d.ln();
        wsum += g.importance as f64;
    }
    if wsum == 0.0 {
        1.0
    } else {
        (logsum / wsum).exp()
    }
}

/// The objective as an argmin problem.
struct Objective<'a>(&'a dyn Fn(&[f64]) -> f64);

impl CostFunction for Objective<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, x: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        Ok((self.0)(x))
    }
}

/// Nelder–Mead minimisation of `f` from `x0` (projection onto the region is
/// done inside `f`), argmin's solver with the standard coefficients
/// (reflection 1, expansion 2, contraction ½, shrink ½): the first simplex
/// steps `step` along each axis (towards the centre), and the search stops
/// when the spread of the simplex's values falls below 1e-14 or after
/// `iters` iterations.
pub(crate) fn nelder_mead(
    f: &dyn Fn(&[f64]) -> f64,
    x0: &[f64],
    step: f64,
    iters: usize,
) -> (Vec<f64>, f64) {
    let mut simplex: Vec<Vec<f64>> = vec![x0.to_vec()];
    for i in 0..x0.len() {
        let mut x = x0.to_vec();
        x[i] += if x[i] > 0.0 { -step } else { step };
        simplex.push(x);
    }
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(1e-14)
        .expect("a non-negative tolerance");
    let best = Executor::new(Objective(f), solver)
        .configure(|s| s.max_iters(iters as u64))
        .run()
        .ok()
        .and_then(|r| r.state().get_best_param().cloned());
    let x = best.unwrap_or_else(|| x0.to_vec());
    let v = f(&x);
    (x, v)
}

/// Maximises the overall desirability of `goals` over the fitted models `fits`
/// (which must share the same factors) and returns ranked distinct solutions.
pub fn optimize(
    fits: &[FitResult],
    goals: &[ResponseGoal],
    opts: &OptimizeOptions,
) -> Result<Optimization, DoeError> {
    let first = fits
        .first()
        .ok_or_else(|| DoeError::InvalidGoal("no fitted responses".into()))?;
    for f in fits {
        if f.factors
            .iter()
            .map(|x| &x.name)
            .ne(first.factors.iter().map(|x| &x.name))
        {
            return Err(DoeError::InvalidGoal(
                "all responses must be fitted on the same factors".into(),
            ));
        }
    }
    let goals = resolve_goals(fits, goals)?;
    let models: Vec<&FitResult> = goals
        .iter()
        .map(|g| {
            fits.iter()
                .find(|f| f.response == g.response)
                .expect("resolved")
        })
        .collect();
    let k = first.factors.len();
    let region = opts.region;
    let score = |x: &[f64]| -> (f64, f64) {
        let mut p = x.to_vec();
        region.project(&mut p);
        let ys: Vec<f64> = models.iter().map(|m| m.predict_coded(&p)).collect();
        let d = overall_desirability(&goals, &ys);
        let short: f64 = goals.iter().zip(&ys).map(|(g, &y)| g.shortfall(y)).sum();
        (d, short)
    };
    // Minimised objective: −D where D > 0, else the shortfall (pulls towards acceptable regions).
    let objective = |x: &[f64]| -> f64 {
        let (d, s) = score(x);
        if d > 0.0 {
            -d
        } else {
            s
        }
    };
    let mut starts: Vec<Vec<f64>> = Vec::new();
    let grid_k = k.min(6);
    for i in 0..3usize.pow(grid_k as u32) {
        let mut r = i;
        let mut x = vec![0.0; k];
        for v in x.iter_mut().take(grid_k) {
            *v = (r % 3) as f64 - 1.0;
            r /= 3;
        }
        region.project(&mut x);
        starts.push(x);
    }
    let mut rng = Rng::from_state(opts.seed);
    for _ in 0..opts.random_starts {
        starts.push(region.sample(k, &mut rng));
    }
    let mut found: Vec<(Vec<f64>, f64, f64)> = Vec::new();
    for s in &starts {
        let (mut x, _) = nelder_mead(&objective, s, 0.25, 2000);
        region.project(&mut x);
        let (d, sh) = score(&x);
        found.push((x, d, sh));
    }
    found.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.2.total_cmp(&b.2)));
    let mut distinct: Vec<(Vec<f64>, f64, f64)> = Vec::new();
    for c in found {
        if distinct.iter().all(|d| {
            d.0.iter()
                .zip(&c.0)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
                > 1e-3
        }) {
            distinct.push(c);
        }
        if distinct.len() >= opts.max_solutions.max(1) {
            break;
        }
    }
    let solutions = distinct
        .into_iter()
        .enumerate()
        .map(|(i, (x, d, _))| Solution {
            rank: i + 1,
            actual: first.to_actual(&x),
            desirability: d,
            responses: goals
                .iter()
                .zip(&models)
                .map(|(g, m)| {
                    let p = m.predict_interval(&x, opts.level);
                    ResponsePrediction {
                        response: g.response.clone(),
                        predicted: p.predicted,
                        se_mean: p.se_mean,
                        ci_low: p.ci_low,
                        ci_high: p.ci_high,
                        pi_low: p.pi_low,
                        pi_high: p.pi_high,
                        desirability: g.desirability(p.predicted),
                    }
                })
                .collect(),
            coded: x,
        })
        .collect();
    Ok(Optimization {
        factors: first.factors.iter().map(|f| f.name.clone()).collect(),
        goals,
        solutions,
    })
}

/// The verdict on confirmation runs at one point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Confirmation {
    pub response: String,
    pub n: usize,
    pub observed_mean: f64,
    pub predicted: f64,
    /// Prediction interval for the mean of `n` new runs.
    pub pi_low: f64,
    pub pi_high: f64,
    /// Whether the observed mean lies inside the prediction interval.
    pub inside: bool,
    /// Each run against the single-run prediction interval.
    pub runs_inside: Vec<bool>,
}

/// Checks confirmation runs at coded point `x` against the fit's prediction interval.
pub fn confirm(
    fit: &FitResult,
    x_coded: &[f64],
    observed: &[f64],
    level: f64,
) -> Result<Confirmation, DoeError> {
    if observed.is_empty() {
        return Err(DoeError::Data("no confirmation runs".into()));
    }
    if x_coded.len() != fit.factors.len() {
        return Err(DoeError::Data(format!(
            "the point has {} levels, expected {}",
            x_coded.len(),
            fit.factors.len()
        )));
    }
    let n = observed.len();
    let mean = observed.iter().sum::<f64>() / n as f64;
    let pm = fit.predict_interval_m(x_coded, level, n);
    let p1 = fit.predict_interval(x_coded, level);
    Ok(Confirmation {
        response: fit.response.clone(),
        n,
        observed_mean: mean,
        predicted: pm.predicted,
        pi_low: pm.pi_low,
        pi_high: pm.pi_high,
        inside: mean >= pm.pi_low && mean <= pm.pi_high,
        runs_inside: observed
            .iter()
            .map(|&y| y >= p1.pi_low && y <= p1.pi_high)
            .collect(),
    })
}
