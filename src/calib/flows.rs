//! The paper's two replicate-comparison flows (seed §2.4.1, §3.1, Figure 10):
//!
//! - **radius**: the bulk density the model gives at each candidate particle
//!   radius against the measured bulk density, as a relative error with its
//!   90 % interval, and the radius to use: the largest (cheapest: fewest
//!   particles) whose error is shown within the tolerance (the paper's 5 %:
//!   its whole 90 % interval inside ± 5 %, an equivalence test), or the one
//!   with the smallest error when none is shown within it (the scatter of a
//!   cohesive packing often forbids it at a few replicates: more replicates
//!   narrow the intervals);
//! - **contacts**: the residual mass the model gives on each substrate
//!   against the measured one, the difference with its 90 % interval, and a
//!   verdict: `within_noise` (the interval holds zero), `outside`, or
//!   `unknown` (neither side has a scatter to judge by).
//!
//! Both run each distinct recorded scenario several times with different
//! seeds (replicates: a packing's luck is part of the model's scatter) and
//! compare means with Welch's intervals. Both are ask/tell loops, pure like
//! the rest of `calib`: [`Flow::ask`] gives the runs still to do,
//! [`Flow::tell`] takes a result, [`Flow::radius_report`] and
//! [`Flow::contacts_report`] read the decision off; the state serializes, so
//! a flow stopped part way resumes.

use super::calibrate::point_seed;
use super::params::set_number;
use super::recordings::{Recording, Sigma};
use super::SetupError;
use crate::dem::scenarios::{ScenarioSpec, SimResult};
use crate::doe::dist::t_quantile;
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// The paper's candidate radii (mm), §2.4.1.
pub const PAPER_RADII_MM: [f64; 5] = [0.6, 0.8, 1.0, 1.2, 1.5];
/// The paper's tolerance on the bulk-density error (5 %).
pub const PAPER_TOLERANCE: f64 = 0.05;
/// The one-sided normal quantile of a 90 % interval (a known scatter).
const Z95: f64 = 1.644_853_626_951_472_2;

/// Which flow.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FlowKind {
    Radius,
    Contacts,
}

impl FlowKind {
    /// The scalar the flow compares.
    pub fn observable(self) -> &'static str {
        match self {
            FlowKind::Radius => "bulk_density_kg_m3",
            FlowKind::Contacts => "residual_mass_g",
        }
    }
}

/// A sample's summary: its size, mean, standard deviation (the larger of
/// the sample's and the instrument's), and the mean's 90 % interval.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    pub n: usize,
    pub mean: f64,
    pub sd: f64,
    pub interval90: [f64; 2],
    /// The mean's standard error.
    pub se: f64,
    /// Degrees of freedom of the standard error (`null`: a known scatter,
    /// the instrument's, or none known).
    pub df: Option<f64>,
}

impl Sample {
    /// `values` with an instrument standard deviation `floor_sd` (0: none
    /// stated): the scatter is the sample's when there are two or more
    /// values, never under the instrument's.
    pub fn of(values: &[f64], floor_sd: f64) -> Sample {
        let n = values.len();
        let mean = values.iter().sum::<f64>() / n.max(1) as f64;
        let s2 = if n >= 2 {
            values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64
        } else {
            0.0
        };
        let floor2 = floor_sd * floor_sd;
        // The instrument's scatter is known (infinite df) when it dominates.
        let (var, df) = if floor2 >= s2 && floor2 > 0.0 {
            (floor2, None)
        } else if n >= 2 {
            (s2, Some((n - 1) as f64))
        } else {
            (0.0, None)
        };
        let var_mean = var / n.max(1) as f64;
        let q = df.map_or(Z95, |d| t_quantile(0.95, d));
        let h = q * var_mean.sqrt();
        Sample {
            n,
            mean,
            sd: var.sqrt(),
            interval90: [mean - h, mean + h],
            se: var_mean.sqrt(),
            df,
        }
    }
}

/// A difference of two means with its Welch 90 % interval.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Difference {
    pub estimate: f64,
    pub interval90: [f64; 2],
    /// Welch–Satterthwaite degrees of freedom (`null`: both scatters known,
    /// a normal interval).
    pub df: Option<f64>,
}

/// `a − b` (Welch); the interval is a point when neither has a scatter.
fn welch(a: &Sample, b: &Sample) -> Difference {
    let (va, vb) = (a.se * a.se, b.se * b.se);
    let v = va + vb;
    let part = |vx: f64, df: Option<f64>| df.map_or(0.0, |d| vx * vx / d);
    let den = part(va, a.df) + part(vb, b.df);
    let df = (den > 0.0).then(|| v * v / den);
    let q = df.map_or(Z95, |d| t_quantile(0.95, d));
    let h = q * v.sqrt();
    let d = a.mean - b.mean;
    Difference {
        estimate: d,
        interval90: [d - h, d + h],
        df,
    }
}

/// A group of recordings of one scenario (seed and, for the radius flow,
/// the particle radius aside: those are the model's, not the lab's).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlowGroup {
    /// The substrate (contacts) or the scenario's short label.
    pub label: String,
    pub recordings: Vec<String>,
    /// The scenario the runs start from (the recordings', overrides applied).
    pub scenario: Value,
    pub measured: Sample,
}

/// One DEM run of the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannedRun {
    pub group: usize,
    /// Index into the flow's levels (the candidate radii; one level for contacts).
    pub level: usize,
    pub replicate: usize,
    pub seed: u64,
}

/// What a run gave (only what the flow reads, so the state stays small).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunValue {
    pub value: Option<f64>,
    pub particles: u64,
    pub wall_s: f64,
    pub error: Option<String>,
}

/// A run to do.
#[derive(Debug, Clone)]
pub struct FlowRun {
    pub index: usize,
    pub spec: ScenarioSpec,
    pub label: String,
}

/// A replicate-comparison flow: the plan, the results told so far.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Flow {
    pub kind: FlowKind,
    pub groups: Vec<FlowGroup>,
    /// The candidate radii (mm) of the radius flow; empty for contacts.
    pub radii_mm: Vec<f64>,
    pub replicates: usize,
    pub seed: u64,
    /// The radius flow's tolerance on |error| (a fraction).
    pub tolerance: f64,
    /// Parameters set on every run (`NAME`, value): a calibrated γ, say.
    pub overrides: Vec<(String, f64)>,
    pub runs: Vec<PlannedRun>,
    pub results: Vec<Option<RunValue>>,
    pub notes: Vec<String>,
}

/// The recorded value of the observable: the scalar, else the last value
/// of the channel of the same name.
fn recorded_value(r: &Recording, name: &str) -> Option<f64> {
    r.scalars
        .get(name)
        .copied()
        .or_else(|| r.channels.get(name).and_then(|c| c.values.last().copied()))
}

/// The instrument's standard deviation of a recording's observable: the
/// channel's stated sigma (its last point's), else its white noise read off
/// the channel's first differences (a robust MAD, so a sag or a drop does
/// not count as noise); 0 when the recording has no such channel.
fn instrument_sd(r: &Recording, name: &str) -> f64 {
    let Some(c) = r.channels.get(name) else {
        return 0.0;
    };
    match &c.sigma {
        Some(Sigma::Constant(s)) => return *s,
        Some(Sigma::PerPoint(s)) => return s.last().copied().unwrap_or(0.0),
        None => {}
    }
    let mut d: Vec<f64> = c.values.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    if d.len() < 5 {
        return 0.0;
    }
    d.sort_by(f64::total_cmp);
    let med = d[d.len() / 2];
    // |N(0, 2σ²)|'s median is 0.6745·√2·σ.
    med / (0.674_489_750_196_081_7 * std::f64::consts::SQRT_2)
}

/// The scenario a group is keyed by: the recording's, with what the flow
/// sets itself taken out (the seed; the radius for the radius flow) and the
/// overrides applied, parsed so that defaults written or left out compare equal.
fn group_scenario(
    r: &Recording,
    kind: FlowKind,
    overrides: &[(String, f64)],
) -> Result<Value, SetupError> {
    let mut s = r.scenario.clone();
    if let Some(m) = s.as_object_mut() {
        m.remove("seed");
        if kind == FlowKind::Radius {
            m.remove("particle_radius_mm");
        }
    }
    for (name, v) in overrides {
        set_number(&mut s, name, *v)
            .map_err(|e| SetupError::new("set", format!("--set {name}: {}: {e}", r.id)))?;
    }
    // a scenario refused with values set is the values' fault
    let at = if overrides.is_empty() {
        "recordings"
    } else {
        "set"
    };
    let spec = ScenarioSpec::from_value(s.clone())
        .map_err(|e| SetupError::new(at, format!("{}: {e}", r.id)))?;
    let mut canon =
        serde_json::to_value(&spec).map_err(|e| SetupError::new("recordings", e.to_string()))?;
    if let Some(m) = canon.as_object_mut() {
        m.remove("seed");
        if kind == FlowKind::Radius {
            m.remove("particle_radius_mm");
        }
    }
    Ok(canon)
}

impl Flow {
    /// The radius flow over `radii_mm` (the paper's when empty), each run
    /// `replicates` times, `tolerance` on |error| (a fraction: 0.05).
    pub fn radius(
        recordings: &[Recording],
        radii_mm: &[f64],
        replicates: usize,
        seed: u64,
        tolerance: f64,
    ) -> Result<Flow, SetupError> {
        let mut radii: Vec<f64> = if radii_mm.is_empty() {
            PAPER_RADII_MM.to_vec()
        } else {
            radii_mm.to_vec()
        };
        if let Some(r) = radii.iter().find(|r| !(r.is_finite() && **r > 0.0)) {
            return Err(SetupError::new(
                "radii_mm",
                format!("--radii: {r} is not a positive radius (mm)"),
            ));
        }
        radii.sort_by(f64::total_cmp);
        radii.dedup();
        if !(tolerance.is_finite() && tolerance > 0.0 && tolerance < 1.0) {
            return Err(SetupError::new(
                "tolerance_pct",
                format!(
                    "--tolerance-pct: {} is not between 0 and 100",
                    100.0 * tolerance
                ),
            ));
        }
        for r in recordings {
            if r.kind() != "bulk_density" {
                return Err(SetupError::new(
                    "recordings",
                    format!(
                        "{}: a {} recording; the radius flow reads bulk-density recordings (scenario.kind \"bulk_density\")",
                        r.id,
                        r.kind()
                    ),
                ));
            }
        }
        Flow::new(
            FlowKind::Radius,
            recordings,
            radii,
            replicates,
            seed,
            tolerance,
            Vec::new(),
        )
    }

    /// The contacts flow: each recorded scenario run `replicates` times with
    /// `overrides` set (a calibrated parameter), residual mass compared per
    /// substrate.
    pub fn contacts(
        recordings: &[Recording],
        replicates: usize,
        seed: u64,
        overrides: Vec<(String, f64)>,
    ) -> Result<Flow, SetupError> {
        for r in recordings {
            if !ScenarioSpec::from_value(r.scenario.clone())
                .map(|s| s.scalar_names().contains(&"residual_mass_g"))
                .unwrap_or(false)
            {
                return Err(SetupError::new(
                    "recordings",
                    format!(
                        "{}: a {} recording; the contacts flow reads drip-test recordings (scenario.kind \"drip_droop\" or \"rib_drop\")",
                        r.id,
                        r.kind()
                    ),
                ));
            }
        }
        Flow::new(
            FlowKind::Contacts,
            recordings,
            Vec::new(),
            replicates,
            seed,
            0.0,
            overrides,
        )
    }

    fn new(
        kind: FlowKind,
        recordings: &[Recording],
        radii_mm: Vec<f64>,
        replicates: usize,
        seed: u64,
        tolerance: f64,
        overrides: Vec<(String, f64)>,
    ) -> Result<Flow, SetupError> {
        if recordings.is_empty() {
            return Err(SetupError::new("recordings", "no recordings"));
        }
        if replicates == 0 {
            return Err(SetupError::new("replicates", "--replicates: at least 1"));
        }
        let obs = kind.observable();
        let mut groups: Vec<FlowGroup> = Vec::new();
        let mut values: Vec<Vec<(f64, f64)>> = Vec::new();
        for r in recordings {
            let v = recorded_value(r, obs).ok_or_else(|| {
                SetupError::new(
                    "recordings",
                    format!(
                        "{}: no {obs} (scalars.{obs}, or a channel of that name) to compare",
                        r.id
                    ),
                )
            })?;
            let scen = group_scenario(r, kind, &overrides)?;
            let gi = match groups.iter().position(|g| g.scenario == scen) {
                Some(i) => i,
                None => {
                    let label = match kind {
                        FlowKind::Contacts => {
                            scen["substrate"].as_str().unwrap_or(r.kind()).to_string()
                        }
                        FlowKind::Radius => r.kind().to_string(),
                    };
                    groups.push(FlowGroup {
                        label,
                        recordings: Vec::new(),
                        scenario: scen,
                        measured: Sample::of(&[], 0.0),
                    });
                    values.push(Vec::new());
                    groups.len() - 1
                }
            };
            groups[gi].recordings.push(r.id.clone());
            values[gi].push((v, instrument_sd(r, obs)));
        }
        // Two scenarios of one substrate get the scenario's distinguishing
        // number so the rows can be told apart.
        let labels: Vec<String> = groups.iter().map(|g| g.label.clone()).collect();
        for (i, g) in groups.iter_mut().enumerate() {
            if labels.iter().filter(|l| **l == g.label).count() > 1 {
                g.label = format!("{} (scenario {})", g.label, i + 1);
            }
        }
        let mut notes = Vec::new();
        for (g, v) in groups.iter_mut().zip(&values) {
            let xs: Vec<f64> = v.iter().map(|p| p.0).collect();
            let floor = (v.iter().map(|p| p.1 * p.1).sum::<f64>() / v.len() as f64).sqrt();
            g.measured = Sample::of(&xs, floor);
            if g.measured.sd == 0.0 {
                notes.push(format!(
                    "{}: one recording and no channel to read its noise from; its measurement error is not in the intervals (record replicates)",
                    g.label
                ));
            }
        }
        if replicates == 1 {
            notes.push(
                "one replicate per run: the model's packing-to-packing scatter is not in the intervals (--replicates 3 or more)".into(),
            );
        }
        let levels = radii_mm.len().max(1);
        let mut runs = Vec::new();
        for gi in 0..groups.len() {
            for level in 0..levels {
                for replicate in 0..replicates {
                    let seed = point_seed(seed, runs.len());
                    runs.push(PlannedRun {
                        group: gi,
                        level,
                        replicate,
                        seed,
                    });
                }
            }
        }
        let flow = Flow {
            kind,
            groups,
            radii_mm,
            replicates,
            seed,
            tolerance,
            overrides,
            results: vec![None; runs.len()],
            runs,
            notes,
        };
        // a run the scenario refuses: a radius out of its range, or a value set
        let at = match kind {
            FlowKind::Radius => "radii_mm",
            FlowKind::Contacts => "set",
        };
        for i in 0..flow.runs.len() {
            flow.spec(i).map_err(|e| SetupError::new(at, e))?;
        }
        Ok(flow)
    }

    /// The spec of planned run `i`.
    fn spec(&self, i: usize) -> Result<ScenarioSpec, String> {
        let p = &self.runs[i];
        let g = &self.groups[p.group];
        let mut s = g.scenario.clone();
        s["seed"] = Value::from(p.seed);
        if self.kind == FlowKind::Radius {
            s["particle_radius_mm"] = super::params::number(self.radii_mm[p.level]);
        }
        ScenarioSpec::from_value(s).map_err(|e| format!("{}: {e}", self.run_label(i)))
    }

    fn run_label(&self, i: usize) -> String {
        let p = &self.runs[i];
        let g = &self.groups[p.group];
        match self.kind {
            FlowKind::Radius => format!(
                "{} r = {} mm, replicate {}",
                g.label,
                self.radii_mm[p.level],
                p.replicate + 1
            ),
            FlowKind::Contacts => format!("{} replicate {}", g.label, p.replicate + 1),
        }
    }

    /// The runs not told yet.
    pub fn ask(&self) -> Vec<FlowRun> {
        (0..self.runs.len())
            .filter(|&i| self.results[i].is_none())
            .map(|i| FlowRun {
                index: i,
                spec: self
                    .spec(i)
                    .expect("every planned spec was checked when planned"),
                label: self.run_label(i),
            })
            .collect()
    }

    /// A run's result (a failed run is kept as failed and left out of the means).
    pub fn tell(&mut self, index: usize, result: Result<&SimResult, String>) -> Result<(), String> {
        let slot = self
            .results
            .get_mut(index)
            .ok_or_else(|| format!("no planned run {index}"))?;
        let obs = self.kind.observable();
        *slot = Some(match result {
            Ok(r) => RunValue {
                value: r.scalars.get(obs).copied().filter(|v| v.is_finite()),
                particles: r.performance.particles as u64,
                wall_s: r.performance.wall_s,
                error: (!r.scalars.contains_key(obs)).then(|| format!("the run gave no {obs}")),
            },
            Err(e) => RunValue {
                value: None,
                particles: 0,
                wall_s: 0.0,
                error: Some(e),
            },
        });
        Ok(())
    }

    /// DEM runs told.
    pub fn dem_runs(&self) -> usize {
        self.results.iter().filter(|r| r.is_some()).count()
    }

    pub fn finished(&self) -> bool {
        self.results.iter().all(|r| r.is_some())
    }

    /// The results of (group, level): the values, their runs' mean particle
    /// count and wall time, the failures.
    fn cell(&self, group: usize, level: usize) -> (Vec<f64>, f64, f64, Vec<String>) {
        let mut vals = Vec::new();
        let (mut parts, mut wall, mut n) = (0.0, 0.0, 0.0);
        let mut failed = Vec::new();
        for (p, r) in self.runs.iter().zip(&self.results) {
            if p.group != group || p.level != level {
                continue;
            }
            let Some(r) = r else { continue };
            match (r.value, &r.error) {
                (Some(v), None) => {
                    vals.push(v);
                    parts += r.particles as f64;
                    wall += r.wall_s;
                    n += 1.0;
                }
                (_, e) => failed.push(e.clone().unwrap_or_else(|| "no value".into())),
            }
        }
        let n = f64::max(n, 1.0);
        (vals, parts / n, wall / n, failed)
    }

    /// The radius flow's decision.
    pub fn radius_report(&self) -> Result<RadiusReport, String> {
        if self.kind != FlowKind::Radius {
            return Err("not a radius flow".into());
        }
        let mut rows = Vec::new();
        let mut notes = self.notes.clone();
        for (level, &radius) in self.radii_mm.iter().enumerate() {
            let mut per_group = Vec::new();
            let (mut parts, mut wall) = (0.0, 0.0);
            let mut ok = true;
            for (gi, g) in self.groups.iter().enumerate() {
                let (vals, p, w, failed) = self.cell(gi, level);
                parts += p;
                wall += w;
                for f in &failed {
                    notes.push(format!("{} at {radius} mm: a run failed: {f}", g.label));
                }
                if vals.is_empty() {
                    ok = false;
                    continue;
                }
                let sim = Sample::of(&vals, 0.0);
                // The relative error sim/meas − 1, its interval by the delta
                // method on Welch's difference.
                let m = g.measured.mean;
                let d = welch(&sim, &g.measured);
                let rel = d.estimate / m;
                let se = (sim.se.powi(2) / (m * m)
                    + sim.mean.powi(2) * g.measured.se.powi(2) / m.powi(4))
                .sqrt();
                let q = d.df.map_or(Z95, |df| t_quantile(0.95, df));
                per_group.push(RadiusGroupRow {
                    group: g.label.clone(),
                    simulated: sim,
                    error_pct: 100.0 * rel,
                    interval90_pct: [100.0 * (rel - q * se), 100.0 * (rel + q * se)],
                });
            }
            // The worst scenario speaks for the radius.
            let worst = per_group
                .iter()
                .max_by(|a, b| a.error_pct.abs().total_cmp(&b.error_pct.abs()))
                .cloned();
            rows.push(RadiusRow {
                radius_mm: radius,
                error_pct: worst.as_ref().map(|w| w.error_pct),
                interval90_pct: worst.as_ref().map(|w| w.interval90_pct),
                error_within_tolerance: ok
                    && worst
                        .as_ref()
                        .is_some_and(|w| w.error_pct.abs() <= 100.0 * self.tolerance),
                acceptable: ok
                    && per_group.iter().all(|w| {
                        let t = 100.0 * self.tolerance;
                        -t <= w.interval90_pct[0] && w.interval90_pct[1] <= t
                    }),
                particles: parts.round() as u64,
                wall_s_per_run: wall,
                groups: per_group,
            });
        }
        let tol = 100.0 * self.tolerance;
        let describe = |r: &RadiusRow| {
            let e = r.error_pct.unwrap_or(f64::NAN);
            let i = r.interval90_pct.unwrap_or([f64::NAN; 2]);
            format!(
                "{} mm: error {e:+.1} % (90 % interval {:+.1} to {:+.1} %), {} particles, {:.1} s a run",
                r.radius_mm, i[0], i[1], r.particles, r.wall_s_per_run
            )
        };
        let (chosen, reason) = if let Some(r) = rows.iter().rev().find(|r| r.acceptable) {
            let others: Vec<String> = rows
                .iter()
                .filter(|o| o.acceptable && o.radius_mm < r.radius_mm)
                .map(|o| format!("{} mm", o.radius_mm))
                .collect();
            (
                Some(r.radius_mm),
                format!(
                    "{}: its 90 % interval inside ±{tol} %{}",
                    describe(r),
                    if others.is_empty() {
                        ", the only radius shown within it".to_string()
                    } else {
                        format!(
                            "; the largest radius shown within it, so the cheapest ({} also, with more particles)",
                            others.join(", ")
                        )
                    }
                ),
            )
        } else if let Some(r) = rows
            .iter()
            .filter(|r| r.error_pct.is_some())
            .min_by(|a, b| {
                a.error_pct
                    .unwrap_or(f64::INFINITY)
                    .abs()
                    .total_cmp(&b.error_pct.unwrap_or(f64::INFINITY).abs())
            })
        {
            (
                Some(r.radius_mm),
                format!(
                    "no radius is shown within ±{tol} % (no 90 % interval inside it{}); the smallest error: {}",
                    if rows.iter().any(|r| r.error_within_tolerance) {
                        ": the scatter from packing to packing is too wide at these replicates, more replicates narrow it"
                    } else {
                        ""
                    },
                    describe(r)
                ),
            )
        } else {
            (None, "no run gave a bulk density".to_string())
        };
        Ok(RadiusReport {
            observable: self.kind.observable().into(),
            tolerance_pct: tol,
            measured: self
                .groups
                .iter()
                .map(|g| MeasuredRow {
                    group: g.label.clone(),
                    recordings: g.recordings.clone(),
                    measured: g.measured.clone(),
                })
                .collect(),
            radii: rows,
            chosen_mm: chosen,
            reason,
            dem_runs: self.dem_runs(),
            finished: self.finished(),
            notes,
        })
    }

    /// The contacts flow's verdicts.
    pub fn contacts_report(&self) -> Result<ContactsReport, String> {
        if self.kind != FlowKind::Contacts {
            return Err("not a contacts flow".into());
        }
        let mut notes = self.notes.clone();
        let mut rows = Vec::new();
        for (gi, g) in self.groups.iter().enumerate() {
            let (vals, parts, wall, failed) = self.cell(gi, 0);
            for f in &failed {
                notes.push(format!("{}: a run failed: {f}", g.label));
            }
            if vals.is_empty() {
                rows.push(ContactsRow {
                    substrate: g.label.clone(),
                    recordings: g.recordings.clone(),
                    measured: g.measured.clone(),
                    simulated: None,
                    difference: None,
                    noise_units: None,
                    verdict: Verdict::Unknown,
                    particles: 0,
                    wall_s_per_run: 0.0,
                });
                continue;
            }
            let sim = Sample::of(&vals, 0.0);
            let d = welch(&g.measured, &sim);
            let sd = g.measured.se.hypot(sim.se);
            let verdict = if sd == 0.0 {
                Verdict::Unknown
            } else if d.interval90[0] <= 0.0 && 0.0 <= d.interval90[1] {
                Verdict::WithinNoise
            } else {
                Verdict::Outside
            };
            rows.push(ContactsRow {
                substrate: g.label.clone(),
                recordings: g.recordings.clone(),
                measured: g.measured.clone(),
                simulated: Some(sim),
                noise_units: (sd > 0.0).then(|| d.estimate / sd),
                difference: Some(d),
                verdict,
                particles: parts.round() as u64,
                wall_s_per_run: wall,
            });
        }
        Ok(ContactsReport {
            observable: self.kind.observable().into(),
            overrides: self
                .overrides
                .iter()
                .map(|(n, v)| (n.clone(), *v))
                .collect(),
            substrates: rows,
            dem_runs: self.dem_runs(),
            finished: self.finished(),
            notes,
        })
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeasuredRow {
    pub group: String,
    pub recordings: Vec<String>,
    pub measured: Sample,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RadiusGroupRow {
    pub group: String,
    pub simulated: Sample,
    pub error_pct: f64,
    pub interval90_pct: [f64; 2],
}

/// One candidate radius: its error (the worst scenario's), whether it is
/// within the tolerance, and its cost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RadiusRow {
    pub radius_mm: f64,
    pub error_pct: Option<f64>,
    pub interval90_pct: Option<[f64; 2]>,
    /// The error's 90 % interval inside ± the tolerance in every scenario
    /// (shown within it).
    pub acceptable: bool,
    /// The error's estimate within ± the tolerance (the paper's reading,
    /// without intervals).
    pub error_within_tolerance: bool,
    pub particles: u64,
    pub wall_s_per_run: f64,
    pub groups: Vec<RadiusGroupRow>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RadiusReport {
    pub observable: String,
    pub tolerance_pct: f64,
    pub measured: Vec<MeasuredRow>,
    pub radii: Vec<RadiusRow>,
    pub chosen_mm: Option<f64>,
    pub reason: String,
    pub dem_runs: usize,
    pub finished: bool,
    pub notes: Vec<String>,
}

/// Whether the model's residual mass is within the recordings' noise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    WithinNoise,
    Outside,
    Unknown,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactsRow {
    pub substrate: String,
    pub recordings: Vec<String>,
    pub measured: Sample,
    pub simulated: Option<Sample>,
    /// Measured − simulated.
    pub difference: Option<Difference>,
    /// The difference over its standard error.
    pub noise_units: Option<f64>,
    pub verdict: Verdict,
    pub particles: u64,
    pub wall_s_per_run: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactsReport {
    pub observable: String,
    pub overrides: std::collections::BTreeMap<String, f64>,
    pub substrates: Vec<ContactsRow>,
    pub dem_runs: usize,
    pub finished: bool,
    pub notes: Vec<String>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::recordings::parse_json;

    #[test]
    fn sample_interval_is_students_t_and_the_floor_a_known_scatter() {
        let s = Sample::of(&[1.0, 2.0, 3.0], 0.0);
        assert_eq!(s.mean, 2.0);
        assert!((s.sd - 1.0).abs() < 1e-12);
        // t_{0.95, 2} = 2.919986
        let h = 2.919_985_580_353_724 / 3f64.sqrt();
        assert!(
            (s.interval90[1] - 2.0 - h).abs() < 1e-9,
            "{:?}",
            s.interval90
        );
        let one = Sample::of(&[5.0], 0.1);
        assert!((one.interval90[1] - 5.0 - Z95 * 0.1).abs() < 1e-12);
        let none = Sample::of(&[5.0], 0.0);
        assert_eq!(none.interval90, [5.0, 5.0]);
    }

    #[test]
    fn welch_matches_the_textbook_case() {
        // a: n = 3, s² = 1; b: n = 4, s² = 4 (hand: df = (1/3 + 1)² /
        // ((1/3)²/2 + 1²/3) = 1.7778/0.38889 = 4.5714).
        let a = Sample::of(&[1.0, 2.0, 3.0], 0.0);
        let b = Sample {
            n: 4,
            mean: 0.0,
            sd: 2.0,
            interval90: [0.0; 2],
            se: 1.0,
            df: Some(3.0),
        };
        let d = welch(&a, &b);
        assert!((d.df.unwrap() - 4.571_428_571).abs() < 1e-6, "{:?}", d.df);
    }

    fn rec(id: &str, kind: &str, scalar: &str, v: f64, extra: &str) -> Recording {
        let text = format!(
            r#"{{"format":"remora.recording/1","id":"{id}","scenario":{{"kind":"{kind}"{extra}}},"scalars":{{"{scalar}":{v}}}}}"#
        );
        parse_json("t", &text).unwrap().remove(0)
    }

    fn fake(kind: &str, name: &str, v: f64, particles: usize) -> SimResult {
        let spec = ScenarioSpec::example(kind).unwrap();
        let mut r: SimResult = serde_json::from_value(serde_json::json!({
            "kind": kind, "scalars": {}, "series": {},
            "manifest": {"engine_version": "t", "seed": 1, "time_step_s": 1e-6,
                "time_step_fraction": 0.1, "rayleigh_time_s": 1e-5, "integrator": "t",
                "conventions": {}, "material_set": crate::dem::materials::MaterialSet::paper_table_1(),
                "contact_models": [], "gravity_m_s2": [0.0, 0.0, -9.81], "threads": 1,
                "neighbor_builds": 0, "wall_time_s": 1.0, "particle_steps_per_s": 1.0,
                "spec": serde_json::to_value(&spec).unwrap(), "outcome": "completed"},
            "performance": {"steps": 1, "particles": particles, "wall_s": 2.0,
                "particle_steps_per_s": 1.0, "time_step_s": 1e-6}
        }))
        .unwrap();
        r.scalars.insert(name.into(), v);
        r
    }

    #[test]
    fn radius_flow_picks_the_largest_radius_within_tolerance() {
        let recs = vec![
            rec("b1", "bulk_density", "bulk_density_kg_m3", 246.0, ""),
            rec("b2", "bulk_density", "bulk_density_kg_m3", 258.0, ""),
        ];
        let mut f = Flow::radius(&recs, &[1.0, 1.2, 1.5], 2, 1, 0.05).unwrap();
        assert_eq!(f.groups.len(), 1, "the radius is the model's: one group");
        let asks = f.ask();
        assert_eq!(asks.len(), 6);
        for a in &asks {
            let r = f.radii_mm[f.runs[a.index].level];
            let v = match r {
                x if x < 1.1 => 170.0,
                x if x < 1.3 => 252.0,
                _ => 278.0,
            } + f.runs[a.index].replicate as f64;
            let n = (2000.0 / (r * r * r)) as usize;
            f.tell(
                a.index,
                Ok(&fake("bulk_density", "bulk_density_kg_m3", v, n)),
            )
            .unwrap();
        }
        assert!(f.ask().is_empty());
        let rep = f.radius_report().unwrap();
        assert_eq!(rep.chosen_mm, Some(1.2), "{}", rep.reason);
        assert!(!rep.radii[2].acceptable && rep.radii[2].error_pct.unwrap() > 5.0);
        let row = &rep.radii[1];
        let i = row.interval90_pct.unwrap();
        assert!(i[0] < row.error_pct.unwrap() && row.error_pct.unwrap() < i[1]);
        // Two recordings 12 kg/m³ apart: 1.2 mm's error is near zero but its
        // interval (one degree of freedom) is not inside ± 5 %, so it is
        // chosen for the smallest error, not as shown within.
        assert!(!rep.radii[1].acceptable && rep.radii[1].error_within_tolerance);
        assert!(rep.reason.contains("no radius is shown"), "{}", rep.reason);
        // With a wide tolerance the cheaper 1.5 mm is shown within it, and wins.
        let mut wide = f.clone();
        wide.tolerance = 0.3;
        assert_eq!(wide.radius_report().unwrap().chosen_mm, Some(1.5));
        // Round trip of the state, half told.
        let mut half = Flow::radius(&recs, &[1.0, 1.2], 1, 1, 0.05).unwrap();
        half.tell(0, Err("boom".into())).unwrap();
        let back: Flow = serde_json::from_str(&serde_json::to_string(&half).unwrap()).unwrap();
        assert_eq!(back.ask().len(), 1);
        assert_eq!(back.ask()[0].index, 1);
    }

    #[test]
    fn radius_flow_refuses_other_kinds_and_bad_radii() {
        let d = rec("d", "drip_droop", "residual_mass_g", 2.0, "");
        let e = Flow::radius(&[d], &[], 2, 1, 0.05).unwrap_err();
        assert!(e.message.contains("d: a drip_droop recording"), "{e}");
        assert_eq!(e.field, "recordings");
        let b = rec("b", "bulk_density", "bulk_density_kg_m3", 250.0, "");
        let e = Flow::radius(std::slice::from_ref(&b), &[0.8, -1.0], 2, 1, 0.05).unwrap_err();
        assert!(e.message.contains("--radii"), "{e}");
        assert_eq!(e.field, "radii_mm");
        let e = Flow::radius(&[b], &[], 0, 1, 0.05).unwrap_err();
        assert!(e.message.contains("--replicates"), "{e}");
        assert_eq!(e.field, "replicates");
        let nob = rec("nob", "bulk_density", "particles", 1.0, "");
        let e = Flow::radius(&[nob], &[], 2, 1, 0.05).unwrap_err();
        assert!(e.message.contains("no bulk_density_kg_m3"), "{e}");
    }

    #[test]
    fn contacts_flow_groups_by_substrate_and_judges_within_noise() {
        let steel = r#","substrate":"galvanized_steel""#;
        let tape = r#","substrate":"fiberboard_tape""#;
        let recs = vec![
            rec("s1", "drip_droop", "residual_mass_g", 2.001, steel),
            rec("s2", "drip_droop", "residual_mass_g", 1.999, steel),
            rec("t1", "drip_droop", "residual_mass_g", 1.50, tape),
            rec("t2", "drip_droop", "residual_mass_g", 1.52, tape),
        ];
        let mut f = Flow::contacts(&recs, 2, 3, Vec::new()).unwrap();
        assert_eq!(f.groups.len(), 2);
        // The model keeps all the paste on both (Table 1: nothing drips);
        // the tape recordings lost a quarter of it.
        for a in f.ask() {
            f.tell(
                a.index,
                Ok(&fake("drip_droop", "residual_mass_g", 2.0, 400)),
            )
            .unwrap();
        }
        let rep = f.contacts_report().unwrap();
        let by = |s: &str| rep.substrates.iter().find(|r| r.substrate == s).unwrap();
        assert_eq!(by("galvanized_steel").verdict, Verdict::WithinNoise);
        assert_eq!(by("fiberboard_tape").verdict, Verdict::Outside);
        let d = by("fiberboard_tape").difference.clone().unwrap();
        assert!(d.estimate < 0.0 && d.interval90[1] < 0.0);
        // A saved state judges the same.
        let back: Flow = serde_json::from_str(&serde_json::to_string(&f).unwrap()).unwrap();
        let again = back.contacts_report().unwrap();
        for (a, b) in again.substrates.iter().zip(&rep.substrates) {
            assert_eq!(a.verdict, b.verdict);
        }
        // An override reaches every run's spec.
        let name = "pair.polymer/galvanized_steel.jkr_surface_energy_j_m2";
        let f = Flow::contacts(&recs[..2], 1, 3, vec![(name.into(), 1.5)]).unwrap();
        let v = serde_json::to_value(&f.ask()[0].spec).unwrap();
        assert_eq!(super::super::params::get_number(&v, name), Some(1.5));
        let e = Flow::contacts(&recs[..1], 1, 3, vec![("pair.polymer/nope.x".into(), 1.0)])
            .unwrap_err();
        assert!(e.message.contains("--set"), "{e}");
        assert_eq!(e.field, "set");
        let b = rec("b", "bulk_density", "bulk_density_kg_m3", 250.0, "");
        assert!(Flow::contacts(&[b], 1, 3, Vec::new())
            .unwrap_err()
            .message
            .contains("drip-test"));
    }

    #[test]
    fn one_recording_without_noise_is_unknown_not_outside() {
        let recs = vec![rec("s1", "drip_droop", "residual_mass_g", 1.9, "")];
        let mut f = Flow::contacts(&recs, 1, 3, Vec::new()).unwrap();
        f.tell(0, Ok(&fake("drip_droop", "residual_mass_g", 2.0, 400)))
            .unwrap();
        let rep = f.contacts_report().unwrap();
        assert_eq!(rep.substrates[0].verdict, Verdict::Unknown);
        assert!(rep.notes.iter().any(|n| n.contains("record replicates")));
    }

    #[test]
    fn instrument_noise_is_read_off_a_channel() {
        let mut rng = crate::rng::Rng::new(5);
        // Box–Muller normals.
        let mut normal = move || {
            let (u1, u2) = (rng.uniform().max(1e-300), rng.uniform());
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        };
        let t: Vec<f64> = (0..400).map(|i| i as f64 * 0.5).collect();
        let v: Vec<f64> = t
            .iter()
            .map(|&x| 2.0 - 0.3 * f64::from(u8::from(x > 100.0)) + 0.004 * normal())
            .collect();
        let text = serde_json::json!({"format": "remora.recording/1", "id": "c",
            "scenario": {"kind": "drip_droop"},
            "channels": {"residual_mass_g": {"t_s": t, "values": v}}})
        .to_string();
        let r = parse_json("t", &text).unwrap().remove(0);
        let sd = instrument_sd(&r, "residual_mass_g");
        assert!((sd - 0.004).abs() < 0.0006, "{sd}");
        assert_eq!(recorded_value(&r, "residual_mass_g"), v.last().copied());
    }
}
