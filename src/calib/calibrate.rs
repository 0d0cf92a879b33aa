//! Calibration of named parameters against recordings: an ask/tell loop, so
//! the CLI runs the asked DEM runs on rayon and the service as jobs.
//!
//! 1. **Free parameters** (`NAME=LOW:HIGH`), each with a prior: uniform on
//!    the range, or log-normal around a median with a coefficient of
//!    variation (then truncated to the range). A range over more than a
//!    factor 3 of positive values is explored on a log scale.
//! 2. **A space-filling first wave**: a maximin Latin hypercube over the
//!    free parameters (the unit cube of their scales); every distinct
//!    scenario of the recordings (replicates share one) runs once per point.
//! 3. **Observables**, per recording: each channel's negative log-likelihood
//!    (the channel on the recorded axis, time offset and noise model fitted:
//!    [`compare`]) and each recorded scalar the scenario simulates.
//! 4. **An emulator per observable** ([`Gp`]): its nugget is the run-to-run
//!    scatter of the DEM (reported as the simulation's noise), its latent
//!    variance the emulator's own uncertainty. The deviance of a parameter
//!    point is `2·Σ NLL_channel + Σ (y − m)²/v + ln v` over the scalars, with
//!    `v` the scalar's replicate variance (recordings of one scenario) plus
//!    the simulation's noise plus the emulator's variance, plus the prior's
//!    `z²`.
//! 5. **Refinement waves** (history matching): points where the deviance
//!    may still be within reach of the best (its lower bound under the
//!    emulator's uncertainty below the best plus χ²_d(0.99)), where the
//!    emulator is least sure, kept apart from the runs there are. Stops when
//!    the emulator's uncertainty inside that region is under one deviance
//!    unit (`converged`) or the budget is spent.
//! 6. **Intervals**: 90 % profile-likelihood intervals on the emulator,
//!    widened by its uncertainty (a point counts while its deviance's lower
//!    bound, mean − 1.645 SD, is within χ²_1(0.9) = 2.706 of the best). A
//!    parameter whose interval is as wide as its prior's is reported as not
//!    informed by the recordings. A last run at the estimate confirms it and
//!    gives each recording's fit and noise.

use crate::calib::compare::compare_parts;
use crate::calib::gp::Gp;
use crate::calib::noise::{estimate_with, MeanTerms, NoiseModel};
use crate::calib::params;
use crate::calib::recordings::{Axis, Recording, Sigma};
use crate::calib::SetupError;
use crate::dem::scenarios::{ScenarioSpec, Series, SimResult};
use crate::doe::optimize::nelder_mead;
use crate::rng::Rng;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;

/// χ²_1 at 0.9: the profile-likelihood threshold of a 90 % interval.
const CHI2_1_90: f64 = 2.705_543_454_095_404;
/// z at 0.95: the emulator's uncertainty taken one-sided at 95 %.
const Z_95: f64 = 1.644_853_626_951_472;
/// The emulator is trusted when its deviance SD inside the plausible region
/// is under this.
const CONVERGED_SD: f64 = 1.0;

/// A channel's noise held across the points is correlated over at most this
/// fraction of the recorded span (a load cell's noise is short-correlated).
const NOISE_MAX_TAU_FRACTION: f64 = 0.02;

/// χ²_d at 0.99 (the region refinement waves search), d = 1..=8.
fn chi2_99(d: usize) -> f64 {
    const T: [f64; 8] = [6.635, 9.210, 11.345, 13.277, 15.086, 16.812, 18.475, 20.090];
    T[(d.clamp(1, 8)) - 1]
}

/// A parameter's prior.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Prior {
    /// Uniform on the free range.
    Uniform,
    /// Log-normal: the median and the coefficient of variation, truncated
    /// to the free range.
    Lognormal { median: f64, cv: f64 },
}

/// A free parameter: its name (the `params` syntax), range and prior.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FreeParam {
    pub name: String,
    pub low: f64,
    pub high: f64,
    pub prior: Prior,
    /// Explored on the log of its value.
    pub log_scale: bool,
}

fn parse_number(what: &str, s: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("{what}: `{s}` is not a number"))?;
    if !v.is_finite() {
        return Err(format!("{what}: `{s}` is not finite"));
    }
    Ok(v)
}

impl FreeParam {
    /// Reads `NAME=LOW:HIGH`.
    pub fn parse(s: &str) -> Result<FreeParam, String> {
        let (name, range) = s
            .split_once('=')
            .ok_or_else(|| format!("--free `{s}`: write NAME=LOW:HIGH"))?;
        let (lo, hi) = range
            .split_once(':')
            .ok_or_else(|| format!("--free `{s}`: write NAME=LOW:HIGH"))?;
        let what = format!("--free {}", name.trim());
        let (low, high) = (parse_number(&what, lo)?, parse_number(&what, hi)?);
        if low >= high {
            return Err(format!("{what}: LOW {low} must be below HIGH {high}"));
        }
        params::Param::parse(name)?;
        Ok(FreeParam {
            name: name.trim().to_string(),
            low,
            high,
            prior: Prior::Uniform,
            log_scale: low > 0.0 && high / low >= 3.0,
        })
    }

    /// Reads a prior: `uniform`, or `lognormal:MEDIAN:CV` (the median
    /// inside the range, CV > 0; the range must be positive).
    pub fn set_prior(&mut self, s: &str) -> Result<(), String> {
        let what = format!("--prior {}", self.name);
        let parts: Vec<&str> = s.split(':').collect();
        match parts.as_slice() {
            ["uniform"] => self.prior = Prior::Uniform,
            ["lognormal", m, cv] => {
                let (median, cv) = (parse_number(&what, m)?, parse_number(&what, cv)?);
                if self.low <= 0.0 {
                    return Err(format!(
                        "{what}: a log-normal prior needs a positive range (LOW is {})",
                        self.low
                    ));
                }
                if !(median > self.low && median < self.high) {
                    return Err(format!(
                        "{what}: the median {median} is outside the free range {}:{}",
                        self.low, self.high
                    ));
                }
                if cv <= 0.0 {
                    return Err(format!("{what}: the CV must be positive (got {cv})"));
                }
                self.prior = Prior::Lognormal { median, cv };
                self.log_scale = true;
            }
            _ => {
                return Err(format!(
                    "{what}: `{s}`: write uniform or lognormal:MEDIAN:CV"
                ))
            }
        }
        Ok(())
    }

    /// The value at unit coordinate `u` ∈ [0, 1].
    pub fn value(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        if self.log_scale {
            (self.low.ln() + u * (self.high / self.low).ln()).exp()
        } else {
            self.low + u * (self.high - self.low)
        }
    }

    /// The unit coordinate of `v`.
    pub fn unit(&self, v: f64) -> f64 {
        if self.log_scale {
            (v / self.low).ln() / (self.high / self.low).ln()
        } else {
            (v - self.low) / (self.high - self.low)
        }
    }

    /// −2 ln prior density, up to a constant, at the value `v`.
    fn penalty(&self, v: f64) -> f64 {
        match self.prior {
            Prior::Uniform => 0.0,
            Prior::Lognormal { median, cv } => {
                let s = (1.0 + cv * cv).ln().sqrt();
                ((v / median).ln() / s).powi(2)
            }
        }
    }

    /// The prior's central 90 % interval (inside the range).
    pub fn prior_interval90(&self) -> [f64; 2] {
        match self.prior {
            Prior::Uniform => {
                let w = self.high - self.low;
                [self.low + 0.05 * w, self.high - 0.05 * w]
            }
            Prior::Lognormal { median, cv } => {
                let s = (1.0 + cv * cv).ln().sqrt();
                [
                    (median * (-Z_95 * s).exp()).max(self.low),
                    (median * (Z_95 * s).exp()).min(self.high),
                ]
            }
        }
    }

    fn prior_value(&self) -> Value {
        match self.prior {
            Prior::Uniform => {
                serde_json::json!({"kind": "uniform", "range": [self.low, self.high]})
            }
            Prior::Lognormal { median, cv } => serde_json::json!({
                "kind": "lognormal", "median": median, "cv": cv, "range": [self.low, self.high]
            }),
        }
    }
}

/// What a calibration compares: a channel's likelihood or a scalar.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Observable {
    Channel {
        recording: usize,
        channel: String,
    },
    Scalar {
        recording: usize,
        name: String,
        value: f64,
    },
}

/// Recordings that share one scenario: one DEM run serves them all.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Group {
    pub scenario: Value,
    pub recordings: Vec<usize>,
}

/// A recording's fit at one parameter point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordingFit {
    pub id: String,
    /// RMS of the first channel's residuals (of the scalars' when it has no channel).
    pub rmse: f64,
    /// The channels' negative log-likelihood (0 without channels).
    pub nll: f64,
    /// The first channel's noise model (None without one).
    pub noise: Option<NoiseSummary>,
}

/// A channel's noise, as nuisance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NoiseSummary {
    pub white: f64,
    pub ar1: f64,
    pub ar1_rho: f64,
    pub drift: f64,
    pub tare: f64,
    pub offset_s: f64,
}

/// A parameter point and what its runs gave.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Point {
    pub u: Vec<f64>,
    pub values_at: Vec<f64>,
    pub wave: usize,
    /// The last run, at the estimate.
    pub confirm: bool,
    /// Per group: its run has been told.
    pub done: Vec<bool>,
    /// Per observable: a scalar's simulated value (a channel's NLL under
    /// its own noise fit, for information).
    pub observed: Vec<Option<f64>>,
    /// Per observable: a channel's residuals on the recorded axis
    /// (recorded − simulated at the fitted offset).
    #[serde(default)]
    pub residuals: Vec<Option<Vec<f64>>>,
    /// Per recording.
    pub fits: Vec<Option<RecordingFit>>,
    /// Why a run of this point failed (its values are left out).
    pub failed: Option<String>,
}

/// A run's result in parts: its kind, scalars and series.
pub type ResultParts<'a> = (
    &'a str,
    &'a BTreeMap<String, f64>,
    &'a BTreeMap<String, Series>,
);

/// A DEM run the loop asks for.
#[derive(Debug, Clone)]
pub struct RunRequest {
    pub point: usize,
    pub group: usize,
    pub wave: usize,
    pub spec: ScenarioSpec,
    /// `name=value` of each free parameter.
    pub label: String,
    /// The shared settled bed this run continues (`spec` differs from the
    /// bed's spec only where a branch may); `None`: it settles its own.
    pub bed: Option<BedRequest>,
}

/// A settled bed several runs branch from: settle `spec` once (with
/// [`ScenarioSpec::settle`]) and hand the bed to every run naming `key`.
#[derive(Debug, Clone)]
pub struct BedRequest {
    /// `bed.GROUP.K`, the same for every run on this bed.
    pub key: String,
    /// The group's scenario at the reference point (every free parameter
    /// at its prior's median) with the bed's seed.
    pub spec: ScenarioSpec,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    Exploring,
    Confirming,
    Done,
}

/// The loop's whole state (serialisable: a calibration resumes from it).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Calibration {
    pub free: Vec<FreeParam>,
    pub groups: Vec<Group>,
    pub observables: Vec<Observable>,
    /// Replicate variance of each scalar observable (0 without replicates).
    pub replicate_var: Vec<f64>,
    pub budget_runs: usize,
    pub seed: u64,
    pub points: Vec<Point>,
    pub stage: Stage,
    pub converged: bool,
    /// What the set-up decided that a user should know.
    pub notes: Vec<String>,
    /// Settled beds per scenario the exploring runs branch from (0, the
    /// default: every run settles its own bed).
    #[serde(default)]
    pub beds: usize,
    #[serde(skip)]
    recordings: Vec<Recording>,
}

/// The most shared settled beds per scenario.
pub const MAX_BEDS: usize = 50;

/// The adhesion flow's free parameters: γ paste–paste and paste–substrate
/// for each substrate the recordings name (a pull-off without one: steel),
/// each from a quarter to four times its Table 1 value.
pub fn adhesion_free(recs: &[Recording]) -> Vec<String> {
    use crate::dem::materials::{MaterialSet, PASTE};
    let set = MaterialSet::paper_table_1();
    let mut subs: Vec<String> = vec![PASTE.to_string()];
    for r in recs {
        if let Some(s) = r.scenario.get("substrate").and_then(|v| v.as_str()) {
            if !subs.iter().any(|x| x == s) {
                subs.push(s.to_string());
            }
        } else if r.kind() == "pulloff" && !subs.iter().any(|x| x == "galvanized_steel") {
            subs.push("galvanized_steel".into());
        }
    }
    subs.iter()
        .filter_map(|b| {
            let i = set.interaction(PASTE, b).ok()?;
            let g = i.jkr_surface_energy_j_m2;
            Some(format!(
                "pair.{PASTE}/{b}.jkr_surface_energy_j_m2={}:{}",
                g / 4.0,
                g * 4.0
            ))
        })
        .collect()
}

/// Free parameters from `NAME=LOW:HIGH` texts and their priors from
/// `NAME=lognormal:MEDIAN:CV` (or `NAME=uniform`) texts.
pub fn free_params_from(names: &[String], priors: &[String]) -> Result<Vec<FreeParam>, String> {
    let mut free: Vec<FreeParam> = names
        .iter()
        .map(|s| FreeParam::parse(s))
        .collect::<Result<_, _>>()?;
    for p in priors {
        let (name, spec) = p
            .split_once('=')
            .ok_or_else(|| format!("--prior `{p}`: write NAME=lognormal:MEDIAN:CV"))?;
        let f = free
            .iter_mut()
            .find(|f| f.name == name.trim())
            .ok_or_else(|| format!("--prior {name}: not a free parameter (name it with --free)"))?;
        f.set_prior(spec.trim())?;
    }
    Ok(free)
}

/// How many distinct scenarios the recordings were measured under (what
/// the default budget counts).
pub fn distinct_scenarios(recs: &[Recording]) -> usize {
    let mut seen: Vec<Value> = Vec::new();
    for r in recs {
        let v = serde_json::to_value(r.spec()).unwrap_or_default();
        if !seen.contains(&v) {
            seen.push(v);
        }
    }
    seen.len().max(1)
}

/// The default budget: 6 + 8 points per free parameter, each running every scenario.
pub fn default_budget(free: usize, scenarios: usize) -> usize {
    (6 + 8 * free) * scenarios
}

impl Calibration {
    /// Sets up a calibration; refuses a parameter a scenario does not have, a
    /// range its scenario refuses, recordings with nothing to compare, or a
    /// budget too small for a first wave and a confirmation.
    pub fn new(
        free: Vec<FreeParam>,
        recordings: Vec<Recording>,
        budget_runs: usize,
        seed: u64,
    ) -> Result<Calibration, SetupError> {
        let free_err = |m: String| SetupError::new("free", m);
        if free.is_empty() {
            return Err(free_err(
                "no free parameter: name one with --free NAME=LOW:HIGH".into(),
            ));
        }
        if free.len() > 8 {
            return Err(free_err(format!(
                "{} free parameters: at most 8 (a DEM budget does not fill more)",
                free.len()
            )));
        }
        if recordings.is_empty() {
            return Err(SetupError::new(
                "recordings",
                "no recordings to calibrate against",
            ));
        }
        for (i, f) in free.iter().enumerate() {
            if free[..i].iter().any(|g| g.name == f.name) {
                return Err(free_err(format!("--free {}: named twice", f.name)));
            }
        }
        let mut groups: Vec<Group> = Vec::new();
        for (i, r) in recordings.iter().enumerate() {
            let canon = serde_json::to_value(r.spec())
                .map_err(|e| SetupError::new("recordings", e.to_string()))?;
            match groups.iter_mut().find(|g| g.scenario == canon) {
                Some(g) => g.recordings.push(i),
                None => groups.push(Group {
                    scenario: canon,
                    recordings: vec![i],
                }),
            }
        }
        for g in &groups {
            let id = &recordings[g.recordings[0]].id;
            for f in &free {
                params::check_name(&g.scenario, &f.name)
                    .map_err(|e| free_err(format!("{id}: {e}")))?;
                for v in [f.low, f.high] {
                    let mut s = g.scenario.clone();
                    params::set_number(&mut s, &f.name, v)
                        .and_then(|_| ScenarioSpec::from_value(s).map_err(|e| e.to_string()))
                        .map_err(|e| {
                            free_err(format!(
                                "--free {}={v}: {id}'s scenario refuses it: {e}",
                                f.name
                            ))
                        })?;
                }
            }
        }
        let mut observables = Vec::new();
        let mut notes = Vec::new();
        for (i, r) in recordings.iter().enumerate() {
            for name in r.channels.keys() {
                observables.push(Observable::Channel {
                    recording: i,
                    channel: name.clone(),
                });
            }
            let simulated = r.spec().scalar_names();
            for (name, v) in &r.scalars {
                if let Some(ch) = read_off(name).filter(|c| r.channels.contains_key(*c)) {
                    notes.push(format!(
                        "{}: `{name}` is read off the recorded `{ch}`, which is compared whole: not counted twice",
                        r.id
                    ));
                    continue;
                }
                if simulated.contains(&name.as_str()) {
                    observables.push(Observable::Scalar {
                        recording: i,
                        name: name.clone(),
                        value: *v,
                    });
                }
            }
        }
        if groups.iter().any(|g| g.scenario.get("seed").is_some())
            && !free.iter().any(|f| f.name == "seed")
        {
            notes.push(
                "each parameter point runs with its own DEM seed: the run-to-run scatter is the packing's, and no estimate rests on one placement"
                    .into(),
            );
        }
        if observables.is_empty() {
            return Err(SetupError::new(
                "recordings",
                "the recordings have no channel and no scalar their scenarios simulate",
            ));
        }
        let replicate_var: Vec<f64> = observables
            .iter()
            .map(|o| replicate_variance(o, &groups, &recordings))
            .collect();
        for (o, v) in observables.iter().zip(&replicate_var) {
            if let Observable::Scalar {
                recording, name, ..
            } = o
            {
                if *v == 0.0 {
                    notes.push(format!(
                        "{}: `{name}` has no replicate recording of its scenario, so its lab scatter is unknown: its term counts the simulation's run-to-run scatter only",
                        recordings[*recording].id
                    ));
                }
            }
        }
        let points_max = budget_runs / groups.len();
        let need = free.len() + 4;
        if points_max < need {
            return Err(SetupError::new(
                "budget_runs",
                format!(
                    "--budget-runs {budget_runs}: too small for {} free parameter(s) over {} scenario(s): at least {}",
                    free.len(),
                    groups.len(),
                    need * groups.len()
                ),
            ));
        }
        Ok(Calibration {
            free,
            groups,
            observables,
            replicate_var,
            budget_runs,
            seed,
            points: Vec::new(),
            stage: Stage::Exploring,
            converged: false,
            notes,
            beds: 0,
            recordings,
        })
    }

    /// Why the runs cannot branch from shared settled beds (`None`: they can):
    /// a scenario without a settled bed, or a free parameter that changes
    /// the bed itself (the particle radius, the fill, the seed).
    pub fn branch_refusal(&self) -> Option<String> {
        for g in &self.groups {
            let id = &self.recordings[g.recordings[0]].id;
            let spec = ScenarioSpec::from_value(g.scenario.clone()).expect("checked when set up");
            let free = spec.branch_paths();
            if free.is_empty() {
                return Some(format!(
                    "{id}: a `{}` run has no settled bed to share",
                    spec.kind()
                ));
            }
            let reference = self.reference_scenario(g, 0);
            for f in &self.free {
                for v in [f.low, f.high] {
                    let mut s = g.scenario.clone();
                    params::set_number(&mut s, &f.name, v).expect("checked when set up");
                    if s.get("seed").is_some() && f.name != "seed" {
                        s["seed"] = reference["seed"].clone();
                    }
                    let s = canonical(s);
                    if let Some(path) =
                        crate::dem::checkpoint::first_difference(&reference, &s, free)
                    {
                        return Some(format!(
                            "{id}: {} changes `{path}`, which is set before the bed settles",
                            f.name
                        ));
                    }
                }
            }
        }
        None
    }

    /// Branch the exploring runs from `n` settled beds per scenario (0: each
    /// run settles its own). Refused, saying why, when a scenario cannot
    /// branch (see [`branch_refusal`](Self::branch_refusal)) or runs were
    /// already asked for.
    pub fn set_beds(&mut self, n: usize) -> Result<(), SetupError> {
        let err = |m: String| SetupError::new("beds", m);
        if !self.points.is_empty() && n != self.beds {
            return Err(err(
                "beds: the calibration has already asked for runs".into()
            ));
        }
        if n > MAX_BEDS {
            return Err(err(format!("beds {n}: at most {MAX_BEDS}")));
        }
        if n > 0 {
            if let Some(why) = self.branch_refusal() {
                return Err(err(format!("beds: cannot share settled beds: {why}")));
            }
        }
        self.beds = n;
        self.notes.retain(|n| !n.starts_with(BEDS_NOTE));
        if n > 0 {
            self.notes.push(format!(
                "{BEDS_NOTE}{n} settled bed(s) per scenario, each settled once with every free parameter at its prior's median and its own seed; each exploring point branches from one of them (point i from bed i mod {n}), so it skips the settle, and the run-to-run scatter is the packing's over {n} beds; the confirmation run settles a bed of its own under the estimate, so its fit checks the branching"
            ));
        }
        Ok(())
    }

    /// The group's scenario at the reference point (every free parameter at
    /// its prior's median) with bed `k`'s seed, defaults filled in.
    fn reference_scenario(&self, g: &Group, k: usize) -> Value {
        let mut s = g.scenario.clone();
        for f in &self.free {
            params::set_number(&mut s, &f.name, f.value(0.5)).expect("checked when set up");
        }
        if s.get("seed").is_some() {
            s["seed"] = Value::from(bed_seed(self.seed, k));
        }
        canonical(s)
    }

    /// A calibration resumed from its saved state and its recordings.
    pub fn resume(mut state: Calibration, recordings: Vec<Recording>) -> Calibration {
        state.recordings = recordings;
        state
    }

    pub fn recordings(&self) -> &[Recording] {
        &self.recordings
    }

    pub fn is_done(&self) -> bool {
        self.stage == Stage::Done
    }

    /// DEM runs told so far.
    pub fn dem_runs(&self) -> usize {
        self.points
            .iter()
            .map(|p| p.done.iter().filter(|d| **d).count())
            .sum()
    }

    fn points_max(&self) -> usize {
        self.budget_runs / self.groups.len()
    }

    /// The runs to do next: those of the current wave not yet told, or a new
    /// wave planned from what has been told. Empty when the calibration is done.
    pub fn ask(&mut self) -> Vec<RunRequest> {
        loop {
            if self.stage == Stage::Done {
                return Vec::new();
            }
            let pending = self.pending();
            if !pending.is_empty() {
                return pending;
            }
            self.plan();
        }
    }

    fn pending(&self) -> Vec<RunRequest> {
        let mut out = Vec::new();
        for (pi, p) in self.points.iter().enumerate() {
            if p.failed.is_some() {
                continue;
            }
            for (gi, g) in self.groups.iter().enumerate() {
                if p.done[gi] {
                    continue;
                }
                let mut s = g.scenario.clone();
                for (f, v) in self.free.iter().zip(&p.values_at) {
                    params::set_number(&mut s, &f.name, *v).expect("checked when set up");
                }
                let bed = (self.beds > 0 && !p.confirm).then(|| pi % self.beds);
                if s.get("seed").is_some() && !self.free.iter().any(|f| f.name == "seed") {
                    s["seed"] = Value::from(match bed {
                        Some(k) => bed_seed(self.seed, k),
                        None => point_seed(self.seed, pi),
                    });
                }
                let spec = ScenarioSpec::from_value(s).expect("checked when set up");
                let bed = bed.map(|k| BedRequest {
                    key: format!("bed.{gi}.{k}"),
                    spec: ScenarioSpec::from_value(self.reference_scenario(g, k))
                        .expect("checked when set up"),
                });
                let label = self
                    .free
                    .iter()
                    .zip(&p.values_at)
                    .map(|(f, v)| format!("{}={v:.4e}", f.name))
                    .collect::<Vec<_>>()
                    .join(" ");
                out.push(RunRequest {
                    point: pi,
                    group: gi,
                    wave: p.wave,
                    spec,
                    label,
                    bed,
                });
            }
        }
        out
    }

    fn add_point(&mut self, u: Vec<f64>, wave: usize, confirm: bool) {
        let values_at = self.free.iter().zip(&u).map(|(f, u)| f.value(*u)).collect();
        self.points.push(Point {
            u,
            values_at,
            wave,
            confirm,
            done: vec![false; self.groups.len()],
            observed: vec![None; self.observables.len()],
            residuals: vec![None; self.observables.len()],
            fits: vec![None; self.recordings_len()],
            failed: None,
        });
    }

    fn recordings_len(&self) -> usize {
        self.groups.iter().map(|g| g.recordings.len()).sum()
    }

    fn plan(&mut self) {
        let d = self.free.len();
        let wave = self.points.iter().map(|p| p.wave + 1).max().unwrap_or(0);
        if self.stage == Stage::Confirming {
            self.stage = Stage::Done;
            return;
        }
        let max = self.points_max();
        if self.points.is_empty() {
            let n1 = (d + 3).max(max.div_ceil(2)).min(max - 1);
            let mut rng = Rng::new(self.seed);
            for u in maximin_lhs(n1, d, &mut rng) {
                self.add_point(u, 0, false);
            }
            return;
        }
        let em = self.emulator();
        let left = max.saturating_sub(self.points.len() + 1);
        let region = em.as_ref().map(|e| e.plausible_sd(self, wave));
        self.converged = region.is_some_and(|sd| sd < CONVERGED_SD);
        let picked = match &em {
            Some(e) if left > 0 && !self.converged => e.refine(self, left.min(d + 1), wave),
            _ => Vec::new(),
        };
        if picked.is_empty() {
            // the budget is spent, the emulator trusted, or nothing is left
            // to refine: one run at the estimate
            let u = match &em {
                Some(e) => {
                    let (b, _) = e.best(self);
                    e.polish(self, &b).0
                }
                None => vec![0.5; d],
            };
            self.add_point(u, wave, true);
            self.stage = Stage::Confirming;
        } else {
            for u in picked {
                self.add_point(u, wave, false);
            }
        }
    }

    /// Hands the result of an asked run back (or why it failed: the point is
    /// then left out, its other runs dropped).
    pub fn tell(
        &mut self,
        point: usize,
        group: usize,
        result: Result<&SimResult, String>,
    ) -> Result<(), String> {
        self.tell_parts(
            point,
            group,
            result.map(|r| (r.kind.as_str(), &r.scalars, &r.series)),
        )
    }

    /// [`tell`](Self::tell) on a result's kind, scalars and series.
    pub fn tell_parts(
        &mut self,
        point: usize,
        group: usize,
        result: Result<ResultParts<'_>, String>,
    ) -> Result<(), String> {
        let p = self
            .points
            .get(point)
            .ok_or_else(|| format!("no point {point} was asked for"))?;
        if group >= self.groups.len() || p.done[group] {
            return Err(format!("point {point}: run {group} was not asked for"));
        }
        let res = match result {
            Ok(r) => r,
            Err(why) => {
                let p = &mut self.points[point];
                p.done[group] = true;
                p.failed = Some(why);
                return Ok(());
            }
        };
        let recs = self.groups[group].recordings.clone();
        let mut fits = Vec::new();
        let mut obs = Vec::new();
        let mut res_out = Vec::new();
        for ri in recs {
            let rec = &self.recordings[ri];
            let c =
                compare_parts(rec, res.0, res.1, res.2).map_err(|e| format!("{}: {e}", rec.id))?;
            for (oi, o) in self.observables.iter().enumerate() {
                match o {
                    Observable::Channel { recording, channel } if *recording == ri => {
                        let ch = c.channels.iter().find(|x| &x.channel == channel);
                        obs.push((oi, ch.map(|x| x.nll)));
                        if let Some(x) = ch {
                            let recorded = &rec.channels[channel].values;
                            let r: Vec<f64> = recorded
                                .iter()
                                .zip(&x.simulated)
                                .map(|(a, b)| a - b)
                                .collect();
                            res_out.push((oi, r));
                        }
                    }
                    Observable::Scalar {
                        recording, name, ..
                    } if *recording == ri => {
                        obs.push((oi, res.1.get(name).copied()));
                    }
                    _ => {}
                }
            }
            let nll: f64 = c.channels.iter().map(|x| x.nll).sum();
            let (rmse, noise) = match c.channels.first() {
                Some(ch) => (
                    ch.rmse,
                    ch.noise.map(|n| NoiseSummary {
                        white: n.model.sigma_white,
                        ar1: n.model.sigma_ar,
                        ar1_rho: n.ar1_rho,
                        drift: n.model.drift_per_s,
                        tare: n.model.tare,
                        offset_s: ch.offset_s,
                    }),
                ),
                None => {
                    let r: Vec<f64> = c.scalars.iter().filter_map(|s| s.residual).collect();
                    let ms = r.iter().map(|v| v * v).sum::<f64>() / r.len().max(1) as f64;
                    (ms.sqrt(), None)
                }
            };
            fits.push((
                ri,
                RecordingFit {
                    id: rec.id.clone(),
                    rmse,
                    nll,
                    noise,
                },
            ));
        }
        let p = &mut self.points[point];
        for (oi, v) in obs {
            match v {
                Some(v) if v.is_finite() => p.observed[oi] = Some(v),
                _ => p.failed = Some(format!("the run gave no finite value for observable {oi}")),
            }
        }
        for (ri, f) in fits {
            p.fits[ri] = Some(f);
        }
        for (oi, r) in res_out {
            p.residuals[oi] = Some(r);
        }
        p.done[group] = true;
        Ok(())
    }

    /// The emulators of every observable from the points told so far.
    fn emulator(&self) -> Option<Emulator> {
        let good: Vec<&Point> = self
            .points
            .iter()
            .filter(|p| p.failed.is_none() && p.done.iter().all(|d| *d))
            .collect();
        if good.len() < 3 {
            return None;
        }
        let x: Vec<Vec<f64>> = good.iter().map(|p| p.u.clone()).collect();
        let mut obs = Vec::new();
        let mut noise = Vec::new();
        for (oi, o) in self.observables.iter().enumerate() {
            match o {
                Observable::Channel { recording, channel } => {
                    let (sig, terms, model) = self.channel_noise(oi, &good)?;
                    noise.push(model);
                    let res: Vec<&Vec<f64>> = good
                        .iter()
                        .map(|p| p.residuals[oi].as_ref())
                        .collect::<Option<_>>()?;
                    let axis = &self.recordings.get(*recording)?.channels[channel].x;
                    obs.push(ObsEmu::Channel(ChannelEmu::fit(
                        axis, sig, terms, &res, &x,
                    )?));
                }
                Observable::Scalar { .. } => {
                    noise.push(None);
                    let y: Vec<f64> = good
                        .iter()
                        .map(|p| p.observed[oi].unwrap_or(f64::NAN))
                        .collect();
                    obs.push(ObsEmu::Scalar(Gp::fit(&x, &y)?));
                }
            }
        }
        Some(Emulator { obs, noise })
    }

    /// A channel's noise, held fixed across the parameter points: fitted to
    /// the residuals of the run that matches best (least squares after tare
    /// and drift), then once more to the run most likely under that fit,
    /// its correlation time at most 2 % of the recorded span. A run's
    /// likelihood is then that of independent errors of the model's whole
    /// variance, inflated by n / n_eff (so correlated readings count as the
    /// effective number they are), tare and drift fitted.
    /// Refitting the noise at every point would let a correlated noise
    /// absorb a misfit (a smooth wrong curve is "likely" red noise); fixed,
    /// a misfit costs likelihood.
    /// Under 8 points: white noise of the stated sigma, else of the best
    /// run's RMS.
    fn channel_noise(
        &self,
        oi: usize,
        good: &[&Point],
    ) -> Option<(Vec<f64>, MeanTerms, Option<NoiseModel>)> {
        let Observable::Channel { recording, channel } = &self.observables[oi] else {
            return None;
        };
        let ch = &self.recordings.get(*recording)?.channels[channel];
        let terms = MeanTerms {
            tare: true,
            drift: ch.axis == Axis::Time,
        };
        let res: Vec<&Vec<f64>> = good
            .iter()
            .filter_map(|p| p.residuals[oi].as_ref())
            .collect();
        let ss = |r: &[f64]| {
            let n = r.len() as f64;
            let m = r.iter().sum::<f64>() / n;
            r.iter().map(|v| (v - m).powi(2)).sum::<f64>()
        };
        let best = res.iter().min_by(|a, b| ss(a).total_cmp(&ss(b)))?;
        let x = &ch.x;
        let max_tau = Some(NOISE_MAX_TAU_FRACTION * (x[x.len() - 1] - x[0]));
        let estimate = |r: &[f64]| estimate_with(x, r, terms, max_tau);
        if x.len() >= 8 {
            if let Ok(f0) = estimate(best) {
                let m0 = f0.model;
                let next = res
                    .iter()
                    .min_by(|a, b| {
                        m0.profile_nll(x, a, terms)
                            .total_cmp(&m0.profile_nll(x, b, terms))
                    })
                    .and_then(|r| estimate(r).ok())
                    .map_or(m0, |f| f.model);
                // white, of the model's whole variance, counted as its
                // effective sample size: a sharp step of the residual (a
                // break at another displacement) costs its size, not one
                // huge innovation of the correlated filter
                let var = next.sigma_white.powi(2) + next.sigma_ar.powi(2);
                let kappa = (x.len() as f64 / next.effective_n(x)).max(1.0);
                let sig = vec![(var * kappa).sqrt().max(f64::MIN_POSITIVE); x.len()];
                return Some((sig, terms, Some(next)));
            }
        }
        let sig: Vec<f64> = match &ch.sigma {
            Some(Sigma::Constant(s)) => vec![*s; x.len()],
            Some(Sigma::PerPoint(s)) => s.clone(),
            None => {
                let rms = (ss(best) / best.len() as f64).sqrt().max(f64::MIN_POSITIVE);
                vec![rms; x.len()]
            }
        };
        Some((sig, terms, None))
    }

    /// The calibration's result: estimates with 90 % intervals, each
    /// recording's fit at the estimate (the confirmation run), the runs used.
    pub fn report(&self) -> Result<Report, String> {
        let em = self
            .emulator()
            .ok_or("fewer than 3 parameter points ran without failing: no emulator")?;
        let d = self.free.len();
        let start = em
            .samples(self, 0xC0FFEE)
            .into_iter()
            .min_by(|a, b| a.1 .0.total_cmp(&b.1 .0))
            .map(|x| x.0)
            .expect("samples are never empty");
        let (u_best, best) = em.polish(self, &start);
        let mut lo = vec![0.0; d];
        let mut hi = vec![1.0; d];
        for j in 0..d {
            (lo[j], hi[j]) = em.profile_interval(self, &u_best, j, best + CHI2_1_90);
        }
        let mut parameters = Vec::new();
        for (j, f) in self.free.iter().enumerate() {
            let (a, b) = (f.value(lo[j]), f.value(hi[j]));
            let [pa, pb] = f.prior_interval90();
            let informed = (f.unit(b) - f.unit(a)) < 0.9 * (f.unit(pb) - f.unit(pa));
            parameters.push(ParameterReport {
                name: f.name.clone(),
                estimate: f.value(u_best[j]),
                interval90: [a, b],
                prior: f.prior_value(),
                informed,
                note: (!informed).then(|| {
                    "not informed by these recordings: the interval keeps the prior's width"
                        .to_string()
                }),
            });
        }
        let at = self
            .points
            .iter()
            .rev()
            .find(|p| p.confirm && p.failed.is_none() && p.done.iter().all(|d| *d))
            .or_else(|| {
                self.points
                    .iter()
                    .filter(|p| p.failed.is_none() && p.done.iter().all(|d| *d))
                    .min_by(|a, b| {
                        em.deviance(self, &a.u)
                            .0
                            .total_cmp(&em.deviance(self, &b.u).0)
                    })
            });
        let recordings = at
            .map(|p| p.fits.iter().flatten().cloned().collect())
            .unwrap_or_default();
        let simulation_noise = self
            .observables
            .iter()
            .enumerate()
            .zip(&self.replicate_var)
            .zip(&em.noise)
            .map(|(((k, o), rep), noise)| ObservableReport {
                observable: self.observable_label(o),
                simulation_sd: em.scatter_sd(k),
                replicate_sd: rep.sqrt(),
                noise: *noise,
            })
            .collect();
        let points = self
            .points
            .iter()
            .map(|p| PointReport {
                values: p.values_at.clone(),
                wave: p.wave,
                confirm: p.confirm,
                deviance: (p.failed.is_none() && p.done.iter().all(|d| *d))
                    .then(|| em.deviance(self, &p.u).0),
                failed: p.failed.clone(),
            })
            .collect();
        Ok(Report {
            parameters,
            recordings,
            observables: simulation_noise,
            points,
            dem_runs: self.dem_runs(),
            beds: self.beds,
            bed_settles: if self.beds > 0 {
                self.beds * self.groups.len()
            } else {
                0
            },
            converged: self.converged,
            best_deviance: best,
            notes: self.notes.clone(),
        })
    }

    /// The confirmation point (the last one asked), if there is one.
    pub fn confirm_point(&self) -> Option<usize> {
        self.points.iter().rposition(|p| p.confirm)
    }

    /// Each recording against the run of its scenario (`(group, result)`
    /// pairs, the confirmation's), as the report draws them.
    pub fn comparisons(&self, runs: &[(usize, SimResult)]) -> Vec<super::compare::Comparison> {
        let mut out = Vec::new();
        for (g, res) in runs {
            for ri in self.groups.get(*g).map_or(&[][..], |g| &g.recordings[..]) {
                if let Ok(c) = super::compare::compare(&self.recordings[*ri], res) {
                    out.push(c);
                }
            }
        }
        out
    }

    /// Every recorded channel as (recording id, channel, axis, values).
    pub fn recorded_channels(&self) -> Vec<(String, String, Vec<f64>, Vec<f64>)> {
        self.recordings
            .iter()
            .flat_map(|r| {
                r.channels
                    .iter()
                    .map(|(k, c)| (r.id.clone(), k.clone(), c.x.clone(), c.values.clone()))
            })
            .collect()
    }

    fn observable_label(&self, o: &Observable) -> String {
        match o {
            Observable::Channel { recording, channel } => {
                format!("{}.{channel} (nll)", self.recordings[*recording].id)
            }
            Observable::Scalar {
                recording, name, ..
            } => format!("{}.{name}", self.recordings[*recording].id),
        }
    }
}

/// The negative log-likelihood of residuals `r` at `x` as independent
/// normal errors of SD `sig`, tare (and drift, as `terms` asks) fitted by
/// weighted least squares.
fn white_nll(x: &[f64], r: &[f64], sig: &[f64], terms: MeanTerms) -> f64 {
    let w: Vec<f64> = sig.iter().map(|s| 1.0 / (s * s)).collect();
    let sw: f64 = w.iter().sum();
    let mx = if terms.drift {
        x.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>() / sw
    } else {
        0.0
    };
    let mr = r.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>() / sw;
    let slope = if terms.drift {
        let sxx: f64 = x.iter().zip(&w).map(|(a, b)| b * (a - mx).powi(2)).sum();
        let sxr: f64 = x
            .iter()
            .zip(r)
            .zip(&w)
            .map(|((a, v), b)| b * (a - mx) * (v - mr))
            .sum();
        if sxx > 0.0 {
            sxr / sxx
        } else {
            0.0
        }
    } else {
        0.0
    };
    let ss: f64 = x
        .iter()
        .zip(r)
        .zip(&w)
        .map(|((a, v), b)| b * (v - mr - slope * (a - mx)).powi(2))
        .sum();
    0.5 * ss + sig.iter().map(|s| s.ln()).sum::<f64>()
}

/// The DEM seed of a parameter point's runs: each point its own packing, so
/// the emulator's nugget measures the scatter from packing to packing, and
/// no estimate rests on one placement's luck.
pub fn point_seed(seed: u64, point: usize) -> u64 {
    seed.wrapping_mul(1_000_003).wrapping_add(point as u64 + 1) % (1 << 52)
}

/// The DEM seed of shared settled bed `k` (apart from every point's).
pub fn bed_seed(seed: u64, k: usize) -> u64 {
    point_seed(seed ^ 0xBED5_0F5E_77ED, k)
}

/// A scenario as it runs (defaults filled in), so two specs compare field
/// by field.
fn canonical(s: Value) -> Value {
    ScenarioSpec::from_value(s)
        .ok()
        .and_then(|s| serde_json::to_value(s).ok())
        .unwrap_or(Value::Null)
}

const BEDS_NOTE: &str = "shared beds: ";

/// The channel a scalar is read off (the peak of the force, the last of
/// the residual mass), when a recording holds both.
fn read_off(scalar: &str) -> Option<&'static str> {
    match scalar {
        "peak_force_n" => Some("force_n"),
        "residual_mass_g" | "dropped_mass_g" => Some("residual_mass_g"),
        _ => None,
    }
}

fn replicate_variance(o: &Observable, groups: &[Group], recs: &[Recording]) -> f64 {
    let Observable::Scalar {
        recording, name, ..
    } = o
    else {
        return 0.0;
    };
    let g = groups
        .iter()
        .find(|g| g.recordings.contains(recording))
        .expect("every recording is in a group");
    let v: Vec<f64> = g
        .recordings
        .iter()
        .filter_map(|i| recs[*i].scalars.get(name).copied())
        .collect();
    if v.len() < 2 {
        return 0.0;
    }
    let m = v.iter().sum::<f64>() / v.len() as f64;
    v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64
}

/// The emulators of a calibration's observables.
struct Emulator {
    obs: Vec<ObsEmu>,
    /// Each channel's noise, held fixed across the points (None: white, or a scalar).
    noise: Vec<Option<NoiseModel>>,
}

/// One observable's emulator.
enum ObsEmu {
    Channel(ChannelEmu),
    Scalar(Gp),
}

/// A channel's residual curve emulated: its principal components over the
/// runs, a GP per component score. The deviance of a parameter point is
/// then computed on the predicted curve, so a misfit that grows linearly
/// with a parameter gives the quadratic deviance of a least-squares fit (a
/// GP of the likelihood itself cannot follow a minimum that sharp).
struct ChannelEmu {
    x: Vec<f64>,
    /// The held noise's SD per point, the DEM's run-to-run scatter added.
    sig: Vec<f64>,
    terms: MeanTerms,
    mean: Vec<f64>,
    /// Orthonormal components.
    comps: Vec<Vec<f64>>,
    gps: Vec<Gp>,
    /// The DEM's run-to-run variance per point (the score GPs' nuggets).
    scatter_var: f64,
}

impl ChannelEmu {
    fn fit(
        axis: &[f64],
        sig: Vec<f64>,
        terms: MeanTerms,
        res: &[&Vec<f64>],
        u: &[Vec<f64>],
    ) -> Option<ChannelEmu> {
        let (m, n) = (res.len(), axis.len());
        if res.iter().any(|r| r.len() != n) {
            return None;
        }
        let mean: Vec<f64> = (0..n)
            .map(|i| res.iter().map(|r| r[i]).sum::<f64>() / m as f64)
            .collect();
        let c: Vec<Vec<f64>> = res
            .iter()
            .map(|r| r.iter().zip(&mean).map(|(a, b)| a - b).collect())
            .collect();
        // the Gram matrix of the runs: its eigenvectors give the components
        let gram = nalgebra::DMatrix::from_fn(m, m, |i, j| {
            c[i].iter().zip(&c[j]).map(|(a, b)| a * b).sum::<f64>()
        });
        let eig = nalgebra::SymmetricEigen::new(gram);
        let mut order: Vec<usize> = (0..m).collect();
        order.sort_by(|a, b| eig.eigenvalues[*b].total_cmp(&eig.eigenvalues[*a]));
        let total: f64 = eig.eigenvalues.iter().map(|v| v.max(0.0)).sum();
        let mut comps = Vec::new();
        let mut gps = Vec::new();
        let mut kept = 0.0;
        for &k in order.iter().take((m - 1).clamp(1, 10)) {
            let lam = eig.eigenvalues[k];
            if total <= 0.0 || lam <= 1e-12 * total || kept >= (1.0 - 1e-6) * total {
                break;
            }
            kept += lam;
            let v = eig.eigenvectors.column(k);
            let phi: Vec<f64> = (0..n)
                .map(|i| (0..m).map(|j| v[j] * c[j][i]).sum::<f64>() / lam.sqrt())
                .collect();
            let scores: Vec<f64> = (0..m).map(|j| v[j] * lam.sqrt()).collect();
            gps.push(Gp::fit(u, &scores)?);
            comps.push(phi);
        }
        let scatter_var = gps.iter().map(Gp::nugget_var).sum::<f64>() / n as f64;
        let sig = sig.iter().map(|s| (s * s + scatter_var).sqrt()).collect();
        Some(ChannelEmu {
            x: axis.to_vec(),
            sig,
            terms,
            mean,
            comps,
            gps,
            scatter_var,
        })
    }

    /// The deviance on the predicted residual curve and the SD the scores'
    /// uncertainty gives it (its linear and its quadratic part). Uncertainty never raises the
    /// deviance here: a region the runs have not reached is not ruled out
    /// for being unknown.
    fn deviance(&self, u: &[f64]) -> (f64, f64) {
        let preds: Vec<_> = self.gps.iter().map(|g| g.predict(u)).collect();
        let mut r = self.mean.clone();
        for (phi, p) in self.comps.iter().zip(&preds) {
            for (ri, f) in r.iter_mut().zip(phi) {
                *ri += p.mean * f;
            }
        }
        let d0 = 2.0 * white_nll(&self.x, &r, &self.sig, self.terms);
        // detrended predicted residual (the tare's weighted mean out), for the gradient
        let w: Vec<f64> = self.sig.iter().map(|s| 1.0 / (s * s)).collect();
        let sw: f64 = w.iter().sum();
        let mr = r.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>() / sw;
        let mut var = 0.0;
        for (phi, p) in self.comps.iter().zip(&preds) {
            // the quadratic part: Var(δᵀQδ) = 2 (v q)² for δ ~ N(0, v)
            let q: f64 = phi.iter().zip(&w).map(|(f, b)| f * f * b).sum();
            var += 2.0 * (p.var * q).powi(2);
            let g: f64 = 2.0
                * phi
                    .iter()
                    .zip(&r)
                    .zip(&w)
                    .map(|((f, ri), b)| f * (ri - mr) * b)
                    .sum::<f64>();
            var += p.var * g * g;
        }
        (d0, var.sqrt())
    }
}

impl Emulator {
    /// The deviance at `u` under the emulators, and its SD.
    fn deviance(&self, c: &Calibration, u: &[f64]) -> (f64, f64) {
        let mut m = 0.0;
        let mut var = 0.0;
        for ((o, e), rep) in c.observables.iter().zip(&self.obs).zip(&c.replicate_var) {
            match (o, e) {
                (Observable::Scalar { value, .. }, ObsEmu::Scalar(gp)) => {
                    let p = gp.predict(u);
                    let v = (rep + gp.nugget_var() + p.var).max(1e-300);
                    let r = value - p.mean;
                    m += r * r / v + v.ln();
                    var += (2.0 * r / v).powi(2) * p.var;
                }
                (_, ObsEmu::Channel(ch)) => {
                    let (dm, ds) = ch.deviance(u);
                    m += dm;
                    var += ds * ds;
                }
                _ => unreachable!("an observable's emulator is of its kind"),
            }
        }
        for (f, uj) in c.free.iter().zip(u) {
            m += f.penalty(f.value(*uj));
        }
        (m, var.sqrt())
    }

    /// The run-to-run scatter of an observable: a scalar's SD, a channel's
    /// RMS per point.
    fn scatter_sd(&self, k: usize) -> f64 {
        match &self.obs[k] {
            ObsEmu::Scalar(g) => g.nugget_var().sqrt(),
            ObsEmu::Channel(c) => c.scatter_var.sqrt(),
        }
    }

    /// The emulators' best point, polished by Nelder–Mead from `u0`.
    fn polish(&self, c: &Calibration, u0: &[f64]) -> (Vec<f64>, f64) {
        let clamp = |z: &[f64]| z.iter().map(|v| v.clamp(0.0, 1.0)).collect::<Vec<_>>();
        let cost = |z: &[f64]| self.deviance(c, &clamp(z)).0;
        let (z, v) = nelder_mead(&cost, u0, 0.02, 300);
        let here = cost(u0);
        if v < here {
            (clamp(&z), v)
        } else {
            (u0.to_vec(), here)
        }
    }

    /// The 90 % interval of parameter `j` (unit coordinates): where the
    /// profile of the deviance's lower bound (mean − 1.645 SD, minimised
    /// over the other parameters from the best point) is under `threshold`:
    /// its edges found outward from the best by doubling steps and
    /// bisection, a 41-point grid adding any region further out.
    fn profile_interval(
        &self,
        c: &Calibration,
        best: &[f64],
        j: usize,
        threshold: f64,
    ) -> (f64, f64) {
        let d = best.len();
        let lcb = |u: &[f64]| {
            let (m, s) = self.deviance(c, u);
            m - Z_95 * s
        };
        let profile = |uj: f64| -> f64 {
            if d == 1 {
                return lcb(&[uj]);
            }
            let others: Vec<f64> = (0..d).filter(|&k| k != j).map(|k| best[k]).collect();
            let full = |z: &[f64]| {
                let mut u = Vec::with_capacity(d);
                let mut it = z.iter();
                for k in 0..d {
                    u.push(if k == j {
                        uj
                    } else {
                        it.next().copied().unwrap_or(0.5).clamp(0.0, 1.0)
                    });
                }
                u
            };
            let cost = |z: &[f64]| lcb(&full(z));
            let (_, v) = nelder_mead(&cost, &others, 0.05, 150);
            v.min(cost(&others))
        };
        // from the best outward: steps doubling from 1e-4 until the profile
        // crosses, then bisection; a coarse grid adds any region further out
        let edge = |dir: f64| -> f64 {
            let b = best[j];
            let mut inside = b;
            let mut step = 1e-4;
            loop {
                let next = (b + dir * step).clamp(0.0, 1.0);
                if profile(next) > threshold {
                    let mut out = next;
                    for _ in 0..30 {
                        let mid = 0.5 * (inside + out);
                        if profile(mid) > threshold {
                            out = mid;
                        } else {
                            inside = mid;
                        }
                    }
                    return inside;
                }
                inside = next;
                if next <= 0.0 || next >= 1.0 {
                    return next;
                }
                step *= 2.0;
            }
        };
        let (mut lo, mut hi) = (edge(-1.0), edge(1.0));
        for i in 0..=40 {
            let g = i as f64 / 40.0;
            if (g < lo || g > hi) && profile(g) <= threshold {
                lo = lo.min(g);
                hi = hi.max(g);
            }
        }
        (lo, hi)
    }

    /// Points to evaluate the emulators at, each with its deviance (mean,
    /// SD), evaluated once: a fine grid in one dimension, random points and
    /// the runs' points in more.
    fn samples(&self, c: &Calibration, seed: u64) -> Vec<(Vec<f64>, (f64, f64))> {
        let d = c.free.len();
        let base: Vec<Vec<f64>> = if d == 1 {
            (0..=800).map(|i| vec![i as f64 / 800.0]).collect()
        } else {
            let mut rng = Rng::new(seed);
            (0..3000 * d)
                .map(|_| (0..d).map(|_| rng.uniform()).collect())
                .collect()
        };
        let eval = |u: Vec<f64>| {
            let dv = self.deviance(c, &u);
            (u, dv)
        };
        let mut out: Vec<(Vec<f64>, (f64, f64))> = base
            .into_iter()
            .chain(c.points.iter().map(|p| p.u.clone()))
            .map(eval)
            .collect();
        if d > 1 {
            // around the best of those: a cloud, and a sweep along each axis,
            // so a thin region and the ends of a flat direction are seen
            let best = out
                .iter()
                .min_by(|a, b| a.1 .0.total_cmp(&b.1 .0))
                .map(|x| x.0.clone())
                .expect("samples are never empty");
            let mut rng = Rng::new(seed ^ 0xB357);
            let mut more: Vec<Vec<f64>> = (0..1000 * d)
                .map(|_| {
                    best.iter()
                        .map(|b| (b + 0.03 * (rng.uniform() - 0.5)).clamp(0.0, 1.0))
                        .collect()
                })
                .collect();
            for j in 0..d {
                for i in 0..=200 {
                    let mut u = best.clone();
                    u[j] = i as f64 / 200.0;
                    more.push(u);
                }
            }
            out.extend(more.into_iter().map(eval));
        }
        out
    }

    /// The best point under the emulators' mean.
    fn best(&self, c: &Calibration) -> (Vec<f64>, f64) {
        self.samples(c, c.seed ^ 0x5EED)
            .into_iter()
            .min_by(|a, b| a.1 .0.total_cmp(&b.1 .0))
            .map(|(u, (m, _))| (u, m))
            .expect("samples are never empty")
    }

    /// The points that may still be within reach of the best, with their SD.
    fn plausible(&self, c: &Calibration, seed: u64) -> Vec<(Vec<f64>, f64)> {
        let samples = self.samples(c, seed);
        let best = samples.iter().map(|x| x.1 .0).fold(f64::INFINITY, f64::min);
        let t = chi2_99(c.free.len());
        samples
            .into_iter()
            .filter(|(_, (m, s))| m - Z_95 * s <= best + t)
            .map(|(u, (_, s))| (u, s))
            .collect()
    }

    /// The largest emulator SD of the deviance inside the plausible region.
    fn plausible_sd(&self, c: &Calibration, wave: usize) -> f64 {
        self.plausible(c, c.seed ^ wave as u64)
            .iter()
            .map(|p| p.1)
            .fold(0.0, f64::max)
    }

    /// `n` new points: the emulators' best first (unless a run is already
    /// there), then where the plausible region is least sure, kept apart.
    fn refine(&self, c: &Calibration, n: usize, wave: usize) -> Vec<Vec<f64>> {
        let d = c.free.len();
        let near = 0.04 * (d as f64).sqrt();
        let mut taken: Vec<Vec<f64>> = c.points.iter().map(|p| p.u.clone()).collect();
        let mut out = Vec::new();
        let dist = |a: &[f64], taken: &[Vec<f64>]| {
            taken
                .iter()
                .map(|b| {
                    a.iter()
                        .zip(b)
                        .map(|(x, y)| (x - y).powi(2))
                        .sum::<f64>()
                        .sqrt()
                })
                .fold(f64::INFINITY, f64::min)
        };
        let (b, _) = self.best(c);
        if dist(&b, &taken) > near {
            taken.push(b.clone());
            out.push(b);
        }
        let cand = self.plausible(c, c.seed ^ (wave as u64).wrapping_mul(0x9E37));
        while out.len() < n {
            let pick = cand
                .iter()
                .map(|(u, s)| {
                    let r = dist(u, &taken);
                    (u, s * (1.0 - (-(r / near).powi(2)).exp()) + 1e-9 * r)
                })
                .max_by(|a, b| a.1.total_cmp(&b.1));
            match pick {
                Some((u, _)) => {
                    taken.push(u.clone());
                    out.push(u.clone());
                }
                None => break,
            }
        }
        out
    }
}

/// `n` points of a Latin hypercube in `d` dimensions, the best of 50 by
/// their smallest pairwise distance.
fn maximin_lhs(n: usize, d: usize, rng: &mut Rng) -> Vec<Vec<f64>> {
    let mut best: Option<(Vec<Vec<f64>>, f64)> = None;
    for _ in 0..50 {
        let mut cols: Vec<Vec<f64>> = Vec::new();
        for _ in 0..d {
            let mut perm: Vec<usize> = (0..n).collect();
            for i in (1..n).rev() {
                let j = (rng.next_u64() % (i as u64 + 1)) as usize;
                perm.swap(i, j);
            }
            cols.push(
                perm.iter()
                    .map(|&k| (k as f64 + rng.uniform()) / n as f64)
                    .collect(),
            );
        }
        let pts: Vec<Vec<f64>> = (0..n)
            .map(|i| cols.iter().map(|c| c[i]).collect())
            .collect();
        let mut md = f64::INFINITY;
        for i in 0..n {
            for j in 0..i {
                let s: f64 = pts[i]
                    .iter()
                    .zip(&pts[j])
                    .map(|(a, b)| (a - b).powi(2))
                    .sum();
                md = md.min(s);
            }
        }
        if best.as_ref().is_none_or(|b| md > b.1) {
            best = Some((pts, md));
        }
    }
    best.map(|b| b.0).unwrap_or_default()
}

/// A calibration's result.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub parameters: Vec<ParameterReport>,
    /// Each recording's fit at the estimate (the confirmation run).
    pub recordings: Vec<RecordingFit>,
    /// Each observable's scatter: the DEM's run to run (the emulator's
    /// nugget) and the recordings' replicate to replicate.
    pub observables: Vec<ObservableReport>,
    pub points: Vec<PointReport>,
    pub dem_runs: usize,
    /// Settled beds per scenario the exploring runs branched from (0: none).
    pub beds: usize,
    /// Settles run for those beds (each a run's placement and settle only,
    /// not counted in `dem_runs`).
    pub bed_settles: usize,
    pub converged: bool,
    pub best_deviance: f64,
    pub notes: Vec<String>,
}

#[derive(Debug, Clone, Serialize)]
pub struct ParameterReport {
    pub name: String,
    pub estimate: f64,
    pub interval90: [f64; 2],
    pub prior: Value,
    /// False when the interval is as wide as the prior's 90 % interval.
    pub informed: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

#[derive(Debug, Clone, Serialize)]
pub struct ObservableReport {
    pub observable: String,
    /// The DEM's run-to-run scatter of the observable (the emulator's
    /// nugget; for a channel, of its likelihood).
    pub simulation_sd: f64,
    pub replicate_sd: f64,
    /// A channel's noise, held fixed across the parameter points.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise: Option<NoiseModel>,
}

#[derive(Debug, Clone, Serialize)]
pub struct PointReport {
    pub values: Vec<f64>,
    pub wave: usize,
    pub confirm: bool,
    pub deviance: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failed: Option<String>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    const GAMMA: &str = "pair.polymer/polymer.jkr_surface_energy_j_m2";

    fn gauss(rng: &mut Rng) -> f64 {
        (-2.0 * rng.uniform().max(1e-300).ln()).sqrt()
            * (2.0 * std::f64::consts::PI * rng.uniform()).cos()
    }

    /// A stand-in for the DEM: the peak force grows with γ, each run with a
    /// relative scatter `sim_sd`.
    fn toy_peak(gamma: f64, sim_sd: f64, rng: &mut Rng) -> f64 {
        0.02 * gamma * (1.0 + sim_sd * gauss(rng))
    }

    fn recording(id: &str, peak: f64) -> Recording {
        Recording::from_value(&json!({
            "format": "remora.recording/1", "id": id,
            "scenario": {"kind": "pulloff", "geometry": "plates"},
            "scalars": {"peak_force_n": peak}
        }))
        .unwrap()
    }

    /// Runs a calibration of γ (and `extra` free parameters the toy ignores)
    /// on `reps` recordings made at γ = `truth`.
    fn calibrate_toy(
        truth: f64,
        sim_sd: f64,
        lab_sd: f64,
        reps: usize,
        extra: &[&str],
        seed: u64,
    ) -> (Report, Calibration) {
        let mut rng = Rng::new(seed);
        let recs = (0..reps)
            .map(|k| {
                let peak = toy_peak(truth, sim_sd, &mut rng) + lab_sd * gauss(&mut rng);
                recording(&format!("r{k}"), peak)
            })
            .collect();
        let mut free = vec![FreeParam::parse(&format!("{GAMMA}=1:12")).unwrap()];
        free.extend(extra.iter().map(|e| FreeParam::parse(e).unwrap()));
        let budget = default_budget(free.len(), 1);
        let mut c = Calibration::new(free, recs, budget, seed).unwrap();
        let none = BTreeMap::new();
        loop {
            let asks = c.ask();
            if asks.is_empty() {
                break;
            }
            for a in asks {
                let v = serde_json::to_value(&a.spec).unwrap();
                let g = params::get_number(&v, GAMMA).unwrap();
                let mut scalars = BTreeMap::new();
                scalars.insert("peak_force_n".to_string(), toy_peak(g, sim_sd, &mut rng));
                c.tell_parts(a.point, a.group, Ok(("pulloff", &scalars, &none)))
                    .unwrap();
            }
        }
        (c.report().unwrap(), c)
    }

    #[test]
    fn free_parameters_and_priors_are_read_with_their_errors() {
        let mut f = FreeParam::parse("pair.polymer/polymer.jkr_surface_energy_j_m2=1:12").unwrap();
        assert!(f.log_scale);
        assert!((f.value(f.unit(4.57)) - 4.57).abs() < 1e-12);
        f.set_prior("lognormal:4.57:0.3").unwrap();
        let [a, b] = f.prior_interval90();
        let s = (1.0f64 + 0.09).ln().sqrt();
        assert!((a - 4.57 * (-Z_95 * s).exp()).abs() < 1e-12 && b > 4.57);
        for (bad, says) in [
            ("gamma", "NAME=LOW:HIGH"),
            ("particle_radius_mm=1.0:0.5", "must be below"),
            ("particle_radius_mm=a:2", "not a number"),
        ] {
            let e = FreeParam::parse(bad).unwrap_err();
            assert!(e.contains(says), "{bad}: {e}");
        }
        let e = f.set_prior("lognormal:40:0.3").unwrap_err();
        assert!(e.contains("outside the free range"), "{e}");
        let e = f.set_prior("normal:4:1").unwrap_err();
        assert!(e.contains("uniform or lognormal"), "{e}");
        let lin = FreeParam::parse("material.polymer.poisson_ratio=0.2:0.45").unwrap();
        assert!(!lin.log_scale);
    }

    #[test]
    fn a_parameter_the_scenario_lacks_and_a_small_budget_are_refused() {
        let free =
            vec![FreeParam::parse("pair.polymer/unobtainium.static_friction=0.1:1").unwrap()];
        let e = Calibration::new(free, vec![recording("r", 0.1)], 20, 1).unwrap_err();
        assert!(
            e.message.contains("unobtainium") && e.field == "free",
            "{e}"
        );
        let free = vec![FreeParam::parse(&format!("{GAMMA}=1:12")).unwrap()];
        let e = Calibration::new(free, vec![recording("r", 0.1)], 3, 1).unwrap_err();
        assert!(e.message.contains("--budget-runs 3"), "{e}");
        assert_eq!(e.field, "budget_runs");
    }

    #[test]
    fn the_truth_is_inside_the_interval_and_the_interval_widens_with_the_noise() {
        let truth = 4.57;
        let mut inside = 0;
        let mut width = [0.0, 0.0];
        for seed in 1..=10u64 {
            for (k, lab) in [0.002, 0.008].iter().enumerate() {
                let (r, c) = calibrate_toy(truth, 0.03, *lab, 3, &[], seed);
                let p = &r.parameters[0];
                if k == 0 && p.interval90[0] <= truth && truth <= p.interval90[1] {
                    inside += 1;
                }
                width[k] += (p.interval90[1] / p.interval90[0]).ln();
                assert!(r.dem_runs <= c.budget_runs);
                assert!(p.informed, "{p:?}");
            }
        }
        assert!(inside >= 9, "the truth inside in {inside} of 10");
        assert!(width[1] > 1.5 * width[0], "widths {width:?}");
    }

    #[test]
    fn a_parameter_the_recordings_do_not_inform_keeps_its_prior_width() {
        let (r, _) = calibrate_toy(
            4.57,
            0.03,
            0.002,
            3,
            &["pair.polymer/galvanized_steel.restitution=0.05:0.5"],
            7,
        );
        let (g, e) = (&r.parameters[0], &r.parameters[1]);
        assert!(
            g.informed && g.interval90[0] < 4.57 && 4.57 < g.interval90[1],
            "{g:?}"
        );
        assert!(!e.informed, "{e:?}");
        assert!(e.note.as_deref().unwrap().contains("not informed"));
        // a lognormal prior on it: the interval is the prior's 90 % interval
        let mut free = vec![
            FreeParam::parse(&format!("{GAMMA}=1:12")).unwrap(),
            FreeParam::parse("pair.polymer/galvanized_steel.restitution=0.01:0.5").unwrap(),
        ];
        free[1].set_prior("lognormal:0.05:0.5").unwrap();
        let prior = free[1].prior_interval90();
        let recs = vec![recording("a", 0.0914), recording("b", 0.0921)];
        let mut c = Calibration::new(free, recs, 30, 3).unwrap();
        let none = BTreeMap::new();
        let mut rng = Rng::new(5);
        while let asks @ [_, ..] = c.ask().as_slice() {
            for a in asks.iter().cloned() {
                let v = serde_json::to_value(&a.spec).unwrap();
                let g = params::get_number(&v, GAMMA).unwrap();
                let mut s = BTreeMap::new();
                s.insert("peak_force_n".to_string(), toy_peak(g, 0.03, &mut rng));
                c.tell_parts(a.point, a.group, Ok(("pulloff", &s, &none)))
                    .unwrap();
            }
        }
        let r = c.report().unwrap();
        let e = &r.parameters[1];
        assert!(!e.informed, "{e:?}");
        for k in 0..2 {
            assert!(
                (e.interval90[k] / prior[k]).ln().abs() < 0.15,
                "{:?} vs the prior's {prior:?}",
                e.interval90
            );
        }
    }

    #[test]
    fn a_calibration_resumes_from_its_saved_state() {
        let recs = vec![recording("a", 0.0914)];
        let free = vec![FreeParam::parse(&format!("{GAMMA}=1:12")).unwrap()];
        let mut c = Calibration::new(free, recs.clone(), 10, 2).unwrap();
        let asks = c.ask();
        let none = BTreeMap::new();
        let mut s = BTreeMap::new();
        s.insert("peak_force_n".to_string(), 0.05);
        c.tell_parts(asks[0].point, asks[0].group, Ok(("pulloff", &s, &none)))
            .unwrap();
        let saved = serde_json::to_string(&c).unwrap();
        let mut back = Calibration::resume(serde_json::from_str(&saved).unwrap(), recs);
        let again = back.ask();
        // the told run is not asked again, the others are
        assert_eq!(again.len(), asks.len() - 1);
        assert!(again.iter().all(|a| a.point != asks[0].point));
        // a run told twice is refused
        let e = back
            .tell_parts(asks[0].point, asks[0].group, Ok(("pulloff", &s, &none)))
            .unwrap_err();
        assert!(e.contains("not asked"), "{e}");
    }

    #[test]
    fn shared_beds_branch_each_exploring_point_and_not_the_confirmation() {
        let free = vec![FreeParam::parse(&format!("{GAMMA}=1:12")).unwrap()];
        let recs = vec![recording("r", 0.05)];
        let mut c = Calibration::new(free, recs, 12, 5).unwrap();
        assert_eq!(c.beds, 0, "off unless asked");
        c.set_beds(2).unwrap();
        assert!(c.notes.iter().any(|n| n.starts_with(BEDS_NOTE)));
        let asks = c.ask();
        assert!(asks.len() >= 4);
        let mut stand_in = Rng::new(1);
        for r in &asks {
            let bed = r.bed.as_ref().expect("an exploring run branches");
            assert_eq!(bed.key, format!("bed.0.{}", r.point % 2));
            // the run may start from that bed: only branchable paths differ
            let (a, b) = (
                serde_json::to_value(&bed.spec).unwrap(),
                serde_json::to_value(&r.spec).unwrap(),
            );
            assert_eq!(a["seed"], b["seed"]);
            assert_eq!(
                crate::dem::checkpoint::first_difference(&a, &b, r.spec.branch_paths()),
                None
            );
            // the bed is settled at the prior's median, not at the point
            assert_ne!(a["material_set"], b["material_set"]);
        }
        // both beds' seeds differ from each other and from every point's own
        assert_ne!(bed_seed(5, 0), bed_seed(5, 1));
        assert_ne!(bed_seed(5, 0), point_seed(5, 0));
        let none = BTreeMap::new();
        let mut guard = 0;
        while !c.is_done() && guard < 20 {
            guard += 1;
            for r in c.ask() {
                let g = c.points[r.point].values_at[0];
                let mut s = BTreeMap::new();
                s.insert("peak_force_n".to_string(), toy_peak(g, 0.05, &mut stand_in));
                if c.points[r.point].confirm {
                    assert!(r.bed.is_none(), "the confirmation settles its own bed");
                }
                c.tell_parts(r.point, r.group, Ok(("pulloff", &s, &none)))
                    .unwrap();
            }
        }
        let rep = c.report().unwrap();
        assert_eq!((rep.beds, rep.bed_settles), (2, 2));
        // the state keeps the beds (a resumed calibration branches the same)
        let back: Calibration = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
        assert_eq!(back.beds, 2);
        assert!(c.set_beds(3).unwrap_err().message.contains("already asked"));
    }

    #[test]
    fn shared_beds_are_refused_where_a_parameter_changes_the_bed() {
        let radius = vec![FreeParam::parse("particle_radius_mm=0.8:1.5").unwrap()];
        let mut c = Calibration::new(radius, vec![recording("r", 0.05)], 12, 5).unwrap();
        let e = c.set_beds(2).unwrap_err();
        assert!(e.message.contains("particle_radius_mm"), "{e}");
        assert_eq!(e.field, "beds");
        assert_eq!(c.beds, 0);
        c.set_beds(0).unwrap();
        // a pull-off between two particles has no settled bed at all
        let pair = Recording::from_value(&json!({
            "format": "remora.recording/1", "id": "pair",
            "scenario": {"kind": "pulloff", "geometry": "sphere_pair"},
            "scalars": {"peak_force_n": 0.01}
        }))
        .unwrap();
        let free = vec![FreeParam::parse(&format!("{GAMMA}=1:12")).unwrap()];
        let mut c = Calibration::new(free.clone(), vec![pair], 12, 5).unwrap();
        let e = c.set_beds(2).unwrap_err();
        assert!(e.message.contains("no settled bed"), "{e}");
        let mut c = Calibration::new(free, vec![recording("r", 0.05)], 12, 5).unwrap();
        assert!(c
            .set_beds(MAX_BEDS + 1)
            .unwrap_err()
            .message
            .contains("at most"));
    }
}
