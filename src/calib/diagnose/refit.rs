//! The found loss modelled in the DEM: when a diagnosis names a loss through
//! the hold that the paste's creep explains (`viscous_creep`, or, at the
//! DEM's particle scale, the discrete drips of `bond_rupture`), its DEM
//! counterpart is fitted to the recordings by DEM runs. The counterpart is
//! one Maxwell relaxation time τ for the paste's contacts in both directions:
//! the neck family's `viscous_creep` (a pulled neck stretches) and the
//! tangential `maxwell_creep` (a sheared contact slides), so paste creeps off
//! a turned plate at any angle (on a vertical plate shear carries the
//! weight; the neck alone would hold it).
//!
//! A 300 s hold at the DEM's step is 10⁷ steps, so each run is time-rescaled
//! (`creep_speedup`, [`crate::dem::world::Simulation::set_creep_speedup`]):
//! the relaxations run k times faster than the motion, with k chosen so that
//! τ/k still spans [`STEPS_PER_TAU`] steps. Sound while the creep stays slow
//! against the paste's inertia; the fitted τ's run is checked against a run
//! at half the speedup (twice the simulated hold), and the difference is
//! reported in the recordings' noise units.
//!
//! The fit: τ on a grid of factor 2 ([`GRID`] runs per scenario, from the
//! shortest τ whose run stays within [`MAX_SIM_HOLD_S`] simulated seconds),
//! then factor √2 about the best; each τ scored by the recordings' likelihood
//! under the noise models the diagnosis fitted, the nuisance (tare, drift,
//! the base parameters' sensitivities) refitted. The 90 % interval is the
//! run τ values within ½·2.706 of the best, widened to the neighbouring runs;
//! the held-out error leaves each recording out in turn. The refit counts
//! (`improves`) when the likelihood-ratio statistic against the base model
//! passes 2.706 (τ = ∞ is the base: a boundary) and the held-out error
//! drops. Pure: the runs' results come in.

use super::inputs::{canonical, Plan};
use super::scan::Prepared;
use super::{Diagnosis, FitSummary, TraceInput};
use crate::calib::compare::{interpolate, simulated_channel};
use crate::calib::recordings::Recording;
use crate::dem::scenarios::{ScenarioSpec, SimResult};
use serde::Serialize;
use serde_json::{json, Value};
use std::collections::BTreeMap;

/// The found physics the paste's creep is the DEM counterpart of.
pub const EXPLAINS: [&str; 2] = ["viscous_creep", "bond_rupture"];
/// The DEM family a refit writes, as the JSON says it.
pub const FAMILY: &str =
    "contact_model {neck: viscous_creep, tangential: maxwell_creep}, one relaxation_time_s";
/// Steps per sped-up relaxation time (τ/k ≥ this many dt).
pub const STEPS_PER_TAU: f64 = 10.0;
/// The longest simulated hold of one grid run (s).
pub const MAX_SIM_HOLD_S: f64 = 4.0;
/// Grid runs per scenario (τ doubling).
pub const GRID: usize = 7;
/// Half the 5 % point of ½χ²₀ + ½χ²₁: a 90 % profile interval's Δnll.
const NLL_90: f64 = 1.353;
/// The LRT gate against the base model (τ = ∞ on the boundary).
const LRT_GATE: f64 = 2.706;

/// The τ values a refit runs beyond the grid: the refinement's two (their
/// replicates) and the rescaling check's one run.
pub const MORE_TAUS: usize = 2;

/// The DEM runs of a refit per distinct scenario.
pub const RUNS: usize = (GRID + MORE_TAUS) * REPLICATES + 1;

/// The creep speedup of a run at relaxation time `tau` (s) on step `dt`
/// (s), divided by `div` (1; 2 for the check at half the speedup).
pub fn speedup(tau: f64, dt: f64, div: f64) -> f64 {
    (tau / (STEPS_PER_TAU * dt) / div).max(1.0)
}

/// The grid of τ (s) for scenarios on step `dt` (the smallest) holding
/// `hold_s` (the longest).
pub fn grid(dt: f64, hold_s: f64) -> Vec<f64> {
    let lo = STEPS_PER_TAU * dt * hold_s / MAX_SIM_HOLD_S;
    (0..GRID).map(|k| lo * 2f64.powi(k as i32)).collect()
}

/// The τ values about the best of the grid.
pub fn refined(best: f64) -> [f64; 2] {
    [best / 2f64.sqrt(), best * 2f64.sqrt()]
}

/// The found physics a refit is for: those of [`EXPLAINS`] the diagnosis
/// names (claimed or confounded); empty when there is none.
pub fn wanted(d: &Diagnosis) -> Vec<String> {
    let mut out: Vec<String> = d
        .missing_physics
        .iter()
        .map(|p| p.name.clone())
        .chain(d.confounded_with.iter().cloned())
        .filter(|n| EXPLAINS.contains(&n.as_str()))
        .collect();
    out.sort();
    out.dedup();
    out
}

/// The contact model of the creep at `tau` on top of a scenario's own (its
/// other families kept).
pub fn creep_contact_model(scenario: &Value, tau: f64) -> Value {
    let mut cm = scenario
        .get("contact_model")
        .cloned()
        .filter(Value::is_object)
        .unwrap_or_else(|| json!({}));
    let relax = |t: &str| json!({"type": t, "relaxation_time_s": tau});
    cm["neck"] = relax("viscous_creep");
    cm["tangential"] = relax("maxwell_creep");
    cm
}

/// A recording's scenario (as JSON) run with the creep at `tau` on step
/// `dt`, the speedup divided by `div`.
pub fn creep_scenario(
    scenario: &Value,
    tau: f64,
    dt: f64,
    div: f64,
) -> Result<ScenarioSpec, String> {
    let mut v = scenario.clone();
    v["contact_model"] = creep_contact_model(scenario, tau);
    v["creep_speedup"] = json!(speedup(tau, dt, div));
    ScenarioSpec::from_value(v).map_err(|e| format!("the creep at tau = {tau} s: {e}"))
}

/// A run's residual mass on times `t` (s after the turn began).
pub fn curve(res: &SimResult, t: &[f64]) -> Result<Vec<f64>, String> {
    let sim = simulated_channel(res, "residual_mass_g")?;
    Ok(t.iter().map(|&x| interpolate(&sim, x)).collect())
}

/// One run τ's score over the recordings.
#[derive(Debug, Clone, Serialize)]
pub struct Scored {
    pub relaxation_time_s: f64,
    pub nll: f64,
    pub rmse: f64,
}

/// A run τ's run (the grid's best) against the same at half the speedup.
#[derive(Debug, Clone, Serialize)]
pub struct RescalingCheck {
    pub relaxation_time_s: f64,
    pub creep_speedup: f64,
    pub halved_speedup: f64,
    /// Largest |difference| from the replicates' mean residual mass on the
    /// recordings' times, g.
    pub max_abs_diff_g: f64,
    /// The RMS of the difference from the replicates' mean, in units of
    /// their spread and the recordings' noise together (about 1 when the
    /// rescaling changes nothing beyond the DEM's own spread).
    pub rms_diff_sigma: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct DemRefit {
    /// The found physics it is the DEM counterpart of.
    pub explains: Vec<String>,
    pub family: &'static str,
    pub parameters: BTreeMap<String, f64>,
    pub interval90: BTreeMap<String, [f64; 2]>,
    /// Whether the best τ lies at an end of the runs (the interval is open there).
    pub at_grid_edge: bool,
    /// The creep speedup of the fitted τ's run.
    pub creep_speedup: f64,
    /// Every run τ with its score, by τ.
    pub runs: Vec<Scored>,
    pub fit_base: FitSummary,
    pub fit: FitSummary,
    /// 2·(nll of the base − nll with the creep).
    pub lrt: f64,
    /// The LRT passes 2.706 and the held-out error drops.
    pub improves: bool,
    pub rescaling_check: Option<RescalingCheck>,
    pub dem_runs: usize,
    /// Seeds run per τ (their spread is part of the model's prediction).
    pub replicates: usize,
}

/// Replicate runs (seeds) per τ: the DEM's own spread enters the score.
pub const REPLICATES: usize = 2;
/// Readings the replicates' variance is smoothed over.
const SPREAD_WINDOW: usize = 11;

/// A recording's scenario (as JSON) with replicate `r`'s seed.
pub fn replicate(scenario: &Value, r: usize) -> Value {
    let mut v = scenario.clone();
    let seed = v.get("seed").and_then(Value::as_u64).unwrap_or(1);
    v["seed"] = json!(seed + r as u64);
    v
}

/// Recording `i`'s readings in the fit (spikes dropped) as indices into its
/// input's times.
fn kept(inp: &TraceInput, p: &Prepared) -> Vec<usize> {
    let mut out = Vec::with_capacity(p.t.len());
    let mut j = 0;
    for &t in &p.t {
        while j < inp.t.len() && inp.t[j] < t {
            j += 1;
        }
        out.push(j.min(inp.t.len() - 1));
    }
    out
}

/// A model's prediction of one recording: its mean over the replicates and
/// the variance of one replicate about it (smoothed over
/// [`SPREAD_WINDOW`] readings), on the input's times.
fn predictive(reps: &[Vec<f64>]) -> (Vec<f64>, Vec<f64>) {
    let n = reps.first().map_or(0, Vec::len);
    let r = reps.len() as f64;
    let mean: Vec<f64> = (0..n)
        .map(|k| reps.iter().map(|c| c[k]).sum::<f64>() / r)
        .collect();
    let var: Vec<f64> = (0..n)
        .map(|k| {
            if reps.len() < 2 {
                0.0
            } else {
                reps.iter().map(|c| (c[k] - mean[k]).powi(2)).sum::<f64>() / (r - 1.0)
            }
        })
        .collect();
    let h = SPREAD_WINDOW / 2;
    let smooth = (0..n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(h), (k + h + 1).min(n));
            var[a..b].iter().sum::<f64>() / (b - a) as f64
        })
        .collect();
    (mean, smooth)
}

/// One recording's score under a model (replicate curves on its input's
/// times; one curve and no spread for the base): Gaussian, the recording's
/// noise plus the model's spread (its mean's uncertainty counted), the
/// level matched before the turn, weighted by the effective sample size
/// (the noise's correlation). (nll, squared-error sum, readings).
fn score(inp: &TraceInput, p: &Prepared, reps: &[Vec<f64>]) -> Score {
    let (mean, var) = predictive(reps);
    let r = reps.len().max(1) as f64;
    let idx = kept(inp, p);
    let noise = p.noise.sigma_white.powi(2) + p.noise.sigma_ar.powi(2);
    let pre: Vec<f64> = idx
        .iter()
        .filter(|&&k| inp.t[k] <= 0.0)
        .map(|&k| inp.y[k] - mean[k])
        .collect();
    let level = if pre.is_empty() {
        0.0
    } else {
        pre.iter().sum::<f64>() / pre.len() as f64
    };
    let (mut nll, mut ss) = (0.0, 0.0);
    for &k in &idx {
        let e = inp.y[k] - mean[k] - level;
        let v = noise + var[k] * (1.0 + 1.0 / r);
        nll += 0.5 * (e * e / v + (2.0 * std::f64::consts::PI * v).ln());
        ss += e * e;
    }
    let w = (p.n_eff / idx.len().max(1) as f64).min(1.0);
    (w * nll, ss, idx.len())
}

/// One recording's score: (nll, squared-error sum, readings).
type Score = (f64, f64, usize);

/// The runs of one τ, per recording, per replicate: a curve on its times.
pub type Replicates = Vec<Vec<Vec<f64>>>;

/// Runs asked specs (each labelled) and gives their results in order.
pub type Runner<'a> = dyn FnMut(&[(ScenarioSpec, String)]) -> Result<Vec<SimResult>, String> + 'a;

fn summed(per: &[Score]) -> (f64, f64) {
    let nll = per.iter().map(|x| x.0).sum();
    let (ss, n) = per.iter().fold((0.0, 0), |a, x| (a.0 + x.1, a.1 + x.2));
    (nll, (ss / n.max(1) as f64).sqrt())
}

/// The refit from its runs: `runs` per τ (any order), per recording, the
/// replicates' curves on its input's times; `check` a run τ (the grid's
/// best) with its curves (one per recording) at half the speedup, when that
/// run was made; `dt` the step the speedups were chosen on.
pub fn conclude(
    inputs: &[TraceInput],
    explains: Vec<String>,
    runs: &[(f64, Replicates)],
    check: Option<(f64, Vec<Vec<f64>>)>,
    dt: f64,
    dem_runs: usize,
) -> Result<DemRefit, String> {
    if runs.is_empty() {
        return Err("no runs to refit with".into());
    }
    // each recording's own noise (the diagnosis's default)
    let (prep, _) = super::prepare(inputs, false)?;
    let base: Vec<Score> = inputs
        .iter()
        .zip(&prep)
        .map(|(inp, p)| score(inp, p, std::slice::from_ref(&inp.base)))
        .collect();
    let (nll0, rmse0) = summed(&base);
    let mut order: Vec<usize> = (0..runs.len()).collect();
    order.sort_by(|&a, &b| runs[a].0.total_cmp(&runs[b].0));
    let scored: Vec<(f64, Vec<Score>)> = order
        .iter()
        .map(|&k| {
            let per = inputs
                .iter()
                .zip(&prep)
                .zip(&runs[k].1)
                .map(|((inp, p), reps)| score(inp, p, reps))
                .collect();
            (runs[k].0, per)
        })
        .collect();
    let totals: Vec<(f64, f64)> = scored.iter().map(|(_, p)| summed(p)).collect();
    let best = (0..scored.len())
        .min_by(|&a, &b| totals[a].0.total_cmp(&totals[b].0))
        .unwrap_or(0);
    let tau = scored[best].0;
    let (nll1, rmse1) = totals[best];
    // the interval: run τ values within NLL_90 of the best, out to the neighbours
    let inside: Vec<usize> = (0..scored.len())
        .filter(|&k| totals[k].0 - nll1 <= NLL_90)
        .collect();
    let (lo_k, hi_k) = (inside[0], inside[inside.len() - 1]);
    let lo = scored[lo_k.saturating_sub(1)].0;
    let hi = scored[(hi_k + 1).min(scored.len() - 1)].0;
    let at_edge = lo_k == 0 || hi_k == scored.len() - 1;
    // held out: each recording scored at the τ best for the others
    let n = inputs.len();
    let heldout_rmse = if n < 2 {
        rmse1
    } else {
        let (mut ss, mut cnt) = (0.0, 0usize);
        for i in 0..n {
            let others = |k: usize| totals[k].0 - scored[k].1[i].0;
            let k = (0..scored.len())
                .min_by(|&a, &b| others(a).total_cmp(&others(b)))
                .unwrap_or(0);
            ss += scored[k].1[i].1;
            cnt += scored[k].1[i].2;
        }
        (ss / cnt.max(1) as f64).sqrt()
    };
    let lrt = 2.0 * (nll0 - nll1);
    let fit_base = FitSummary {
        rmse: rmse0,
        heldout_rmse: rmse0,
        nll: nll0,
    };
    let fit = FitSummary {
        rmse: rmse1,
        heldout_rmse,
        nll: nll1,
    };
    // the check: the half-speedup run against the replicates' mean, in units
    // of their spread and the noise
    let rescaling_check = check.and_then(|(at, curves)| {
        let reps = &runs.iter().find(|r| r.0 == at)?.1;
        let (mut max_abs, mut ss, mut cnt) = (0.0f64, 0.0, 0usize);
        for ((p, rep), c) in prep.iter().zip(reps).zip(&curves) {
            let (mean, var) = predictive(rep);
            let noise = p.noise.sigma_white.powi(2) + p.noise.sigma_ar.powi(2);
            for k in 0..c.len() {
                let d = c[k] - mean[k];
                max_abs = max_abs.max(d.abs());
                ss += d * d / (noise + var[k]).max(1e-18);
                cnt += 1;
            }
        }
        Some(RescalingCheck {
            relaxation_time_s: at,
            creep_speedup: speedup(at, dt, 1.0),
            halved_speedup: speedup(at, dt, 2.0),
            max_abs_diff_g: max_abs,
            rms_diff_sigma: (ss / cnt.max(1) as f64).sqrt(),
        })
    });
    let key = "relaxation_time_s".to_string();
    Ok(DemRefit {
        explains,
        family: FAMILY,
        parameters: BTreeMap::from([(key.clone(), tau)]),
        interval90: BTreeMap::from([(key, [lo, hi])]),
        at_grid_edge: at_edge,
        creep_speedup: speedup(tau, dt, 1.0),
        runs: scored
            .iter()
            .zip(&totals)
            .map(|((t, _), (nll, rmse))| Scored {
                relaxation_time_s: *t,
                nll: *nll,
                rmse: *rmse,
            })
            .collect(),
        fit_base,
        fit,
        lrt,
        improves: lrt > LRT_GATE && heldout_rmse < rmse0,
        rescaling_check,
        dem_runs,
        replicates: REPLICATES,
    })
}

/// The smallest time step of a plan's base runs (`run` gives each spec's
/// result): the step a refit chooses its speedups on.
pub fn base_step<'a>(plan: &Plan, run: impl Fn(&ScenarioSpec) -> Option<&'a SimResult>) -> f64 {
    plan.scenarios()
        .iter()
        .filter_map(|s| run(&s.1))
        .map(|r| r.manifest.time_step_s)
        .fold(f64::INFINITY, f64::min)
}

/// Runs a refit of the diagnosis `d` of `recs`: `plan` its run plan,
/// `inputs` its inputs, `dt` the [`base_step`], `budget` the DEM runs left;
/// `run` runs the asked specs (each distinct once, labelled) and gives their
/// results in order. The grid first, then the refinement about its best
/// with the rescaling check. `None` when the diagnosis names nothing the
/// creep explains ([`wanted`]) or the budget is short of [`RUNS`] per
/// distinct scenario.
pub fn refit_with(
    recs: &[Recording],
    plan: &Plan,
    inputs: &[TraceInput],
    d: &Diagnosis,
    dt: f64,
    budget: usize,
    run: &mut Runner,
) -> Result<Option<DemRefit>, String> {
    let explains = wanted(d);
    if explains.is_empty() {
        return Ok(None);
    }
    let need = plan.distinct_scenarios() * RUNS;
    let scen = plan.scenarios();
    let hold = inputs
        .iter()
        .filter_map(|i| i.t.last().map(|t| t - i.meta.turn_s))
        .fold(0.0, f64::max);
    if budget < need || !(dt.is_finite() && dt > 0.0 && hold > 0.0) {
        return Ok(None);
    }
    // per recording, per replicate: the spec at tau with the speedup / div
    let specs =
        |tau: f64, div: f64, reps: usize| -> Result<Vec<Vec<(ScenarioSpec, String)>>, String> {
            scen.iter()
                .zip(recs)
                .map(|((v, _), rec)| {
                    let id = &rec.id;
                    (0..reps)
                        .map(|k| {
                            let spec = creep_scenario(&replicate(v, k), tau, dt, div)
                                .map_err(|e| format!("recording {id}: {e}"))?;
                            let label = format!(
                                "creep tau = {tau:.4} s (speedup / {div}, seed {k}) for {id}"
                            );
                            Ok((spec, label))
                        })
                        .collect()
                })
                .collect()
        };
    let mut results: BTreeMap<String, SimResult> = BTreeMap::new();
    let mut dem_runs = 0;
    let mut run_all = |asked: &[&Vec<Vec<(ScenarioSpec, String)>>],
                       results: &mut BTreeMap<String, SimResult>|
     -> Result<(), String> {
        let mut todo: Vec<(ScenarioSpec, String)> = Vec::new();
        let mut keys: Vec<String> = Vec::new();
        for (spec, label) in asked.iter().flat_map(|a| a.iter().flatten()) {
            let key = canonical(spec);
            if !results.contains_key(&key) && !keys.contains(&key) {
                keys.push(key);
                todo.push((spec.clone(), label.clone()));
            }
        }
        let done = run(&todo)?;
        dem_runs += done.len();
        results.extend(keys.into_iter().zip(done));
        Ok(())
    };
    let curves = |results: &BTreeMap<String, SimResult>,
                  asked: &[Vec<(ScenarioSpec, String)>]|
     -> Result<Replicates, String> {
        asked
            .iter()
            .zip(inputs)
            .map(|(reps, inp)| {
                reps.iter()
                    .map(|(spec, label)| {
                        let res = results
                            .get(&canonical(spec))
                            .ok_or_else(|| format!("{label}: its DEM run is missing"))?;
                        curve(res, &inp.t).map_err(|e| format!("{label}: {e}"))
                    })
                    .collect()
            })
            .collect()
    };
    let taus = grid(dt, hold);
    let asked: Vec<_> = taus
        .iter()
        .map(|&t| specs(t, 1.0, REPLICATES))
        .collect::<Result<_, _>>()?;
    run_all(&asked.iter().collect::<Vec<_>>(), &mut results)?;
    let mut runs: Vec<(f64, Replicates)> = taus
        .iter()
        .zip(&asked)
        .map(|(&t, a)| Ok((t, curves(&results, a)?)))
        .collect::<Result<_, String>>()?;
    let best =
        conclude(inputs, explains.clone(), &runs, None, dt, 0)?.parameters["relaxation_time_s"];
    let more = refined(best);
    let asked2: Vec<_> = more
        .iter()
        .map(|&t| specs(t, 1.0, REPLICATES))
        .collect::<Result<_, _>>()?;
    let checked = specs(best, 2.0, 1)?;
    run_all(
        &asked2.iter().chain([&checked]).collect::<Vec<_>>(),
        &mut results,
    )?;
    for (&t, a) in more.iter().zip(&asked2) {
        runs.push((t, curves(&results, a)?));
    }
    let check: Vec<Vec<f64>> = curves(&results, &checked)?
        .into_iter()
        .map(|mut c| c.remove(0))
        .collect();
    conclude(inputs, explains, &runs, Some((best, check)), dt, dem_runs).map(Some)
}
