//! The discrepancy engine (`remora diagnose`): where recordings of a turn
//! test (the drip test's plate, the rib test's tape) depart from the base
//! model, which left-out physics explains it, and how much better the fit
//! gets with it — with one family-wise false-alarm rate, calibrated by a
//! parametric bootstrap of the whole pipeline (noise refitted in every
//! draw).
//!
//! 1. **Locate.** Each recording's residual (recorded − base model) is
//!    whitened by its noise model (white + AR(1), fitted with level, drift
//!    and the base parameters' sensitivities as nuisance, handling spikes
//!    dropped). Window contrasts in log time after the turn (the transient,
//!    then 4–15, 15–45, 45–135, 135 s on), per recording, pooled per test
//!    geometry and over all, and against the recorded humidity, give z
//!    scores; the largest |z| is the statistic and its bootstrap law the
//!    p-value. Cells above the family-wise critical value are the mismatch.
//! 2. **Name.** Every candidate of [`library`] is fitted (shape by grid,
//!    amplitudes by GLS, shared across recordings as its physics says). A
//!    candidate is claimed only if it passes every gate: its LRT, adjusted
//!    over the candidates by the bootstrap's min-P (Westfall–Young, the
//!    same draws); ΔBIC ≤ −6 on the effective sample size; held-out error
//!    (leave one recording out, or the later half of a lone recording)
//!    closing ≥ 10 % of the gap to the noise floor, significant by a block
//!    bootstrap over time (of the residual after the prediction, the
//!    prediction held fixed); plausible parameters; and residuals that no
//!    longer reject. Candidates within 6 of the best BIC that fit the
//!    mismatch too (LRT significant, parameters plausible, even if too weak
//!    to be claimed themselves) are confounded with it (verdict
//!    `not_identifiable`, with the experiment that would separate them).
//! 3. Then a second effect is looked for in what is left.
//!
//! Pure: the base model's curves come in (the CLI runs the DEM for them).

pub mod inputs;
pub mod library;
pub mod model;
pub mod refit;
pub mod scan;

use library::{Cand, Fit, Meta};
use rayon::prelude::*;
use scan::Prepared;
use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// The noise's correlation time is capped at this share of a recording's
/// span: a slow misfit must not pass for red noise.
const MAX_TAU_FRACTION: f64 = 0.05;
/// Gates of a claim.
const BIC_GATE: f64 = -6.0;
const HELDOUT_GATE: f64 = 0.10;
/// Candidates this close to the best BIC are not told apart from it (6:
/// "strong" evidence on Kass and Raftery's scale; the forms are reduced
/// models, so a smaller gap says little).
const CONFOUND_BIC: f64 = 6.0;
/// A nested, richer candidate must beat the simpler one by the 5 % point of
/// ½χ²₀ + ½χ²₁ (its extra parameter on a boundary).
const NESTED_LRT: f64 = 2.706;

/// One recording with the base model's prediction on its times.
#[derive(Debug, Clone)]
pub struct TraceInput {
    pub meta: Meta,
    /// Readings in the recording's channel (more than `t` holds when
    /// readings denser than [`inputs::BIN_S`] were taken as their means).
    pub recorded: usize,
    pub t: Vec<f64>,
    /// Recorded mass, g.
    pub y: Vec<f64>,
    /// The base model's mass at `t`, g.
    pub base: Vec<f64>,
    /// Per base parameter (same order as [`Options::theta`]): the change of
    /// the prediction at `t` when the parameter takes its step.
    pub sensitivity: Vec<Vec<f64>>,
}

/// A base parameter whose sensitivity enters as nuisance (the
/// recalibration the mismatch must survive).
#[derive(Debug, Clone, Serialize)]
pub struct Theta {
    pub name: String,
    pub value: f64,
    /// The value the sensitivity was computed at.
    pub stepped_to: f64,
}

/// What a caller running a diagnosis as a job can do while it runs: stop
/// it (checked before each bootstrap draw and after the draws) and follow
/// its bootstrap, the long part (`progress(done, total)` after each draw,
/// from the rayon thread that finished it).
#[derive(Default, Clone, Copy)]
pub struct Control<'a> {
    pub cancel: Option<&'a AtomicBool>,
    pub progress: Option<&'a (dyn Fn(usize, usize) + Sync)>,
}

impl Control<'_> {
    fn cancelled(&self) -> bool {
        self.cancel.is_some_and(|c| c.load(Ordering::Relaxed))
    }
}

/// Why a diagnosis gave no result.
#[derive(Debug, Clone, PartialEq)]
pub enum DiagnoseError {
    /// The inputs cannot be diagnosed (the reason).
    Invalid(String),
    /// [`Control::cancel`] was set.
    Cancelled,
}

impl std::fmt::Display for DiagnoseError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DiagnoseError::Invalid(m) => f.write_str(m),
            DiagnoseError::Cancelled => f.write_str("cancelled"),
        }
    }
}

impl From<String> for DiagnoseError {
    fn from(m: String) -> Self {
        DiagnoseError::Invalid(m)
    }
}

#[derive(Debug, Clone)]
pub struct Options {
    pub bootstrap: usize,
    pub alpha: f64,
    pub seed: u64,
    pub max_effects: usize,
    pub theta: Vec<Theta>,
    /// Fit one slow noise (SD and correlation time) shared by the
    /// recordings, as of one instrument, unless a likelihood ratio over
    /// them rejects it ([`scan::Prepared::new_shared`]); off by default:
    /// on the concealed-effect suite it named one case worse and took 1.5×
    /// as long (README).
    pub share_noise: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            bootstrap: 199,
            alpha: 0.05,
            seed: 1,
            max_effects: 2,
            theta: Vec::new(),
            share_noise: false,
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Where {
    pub observable: String,
    pub scenario_ids: Vec<String>,
    pub window_s: [f64; 2],
    pub factor: Option<String>,
    pub effect_sigma: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Mismatch {
    pub located: bool,
    pub p_value: f64,
    /// The largest |z| of the scan and its family-wise critical value.
    pub statistic: f64,
    pub critical_value: f64,
    /// The earliest located window's start (s after the turn began).
    pub onset_s: Option<f64>,
    #[serde(rename = "where")]
    pub where_: Vec<Where>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Evidence {
    pub lrt: f64,
    pub dof: usize,
    pub p_adjusted: f64,
    pub delta_bic: f64,
    pub heldout_gap_closed: Option<f64>,
    pub heldout_p: Option<f64>,
    pub heldout_method: String,
    pub plausible: bool,
    pub clean_after: bool,
    pub passed: Vec<String>,
    pub failed: Vec<String>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Physics {
    pub name: String,
    pub parameters: BTreeMap<String, f64>,
    pub interval90: BTreeMap<String, [f64; 2]>,
    pub evidence: Evidence,
}

#[derive(Debug, Clone, Copy, Serialize, Default)]
pub struct FitSummary {
    /// RMS of recorded − model after the nuisance, g.
    pub rmse: f64,
    /// The same on held-out predictions, g.
    pub heldout_rmse: f64,
    pub nll: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct CalibratedParameter {
    pub value: f64,
    pub base: f64,
    /// Whether the recorded channel moves with it at all.
    pub sensitive: bool,
}

#[derive(Debug, Clone, Serialize)]
pub struct NoiseReport {
    pub id: String,
    pub sigma_white_g: f64,
    pub sigma_ar_g: f64,
    pub tau_s: f64,
    pub spikes_dropped: usize,
    pub n_eff: f64,
    /// Readings the diagnosis took (spikes included): the recording's own,
    /// or its 1 s means when it was read more often.
    pub readings: usize,
    /// Readings in the recording.
    pub recorded_readings: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct NotScreened {
    pub name: String,
    pub reason: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct Baselines {
    /// What AIC with i.i.d. noise would claim (no gates).
    pub aic_iid: Option<String>,
    /// What BIC with i.i.d. noise and n readings would claim.
    pub bic_iid: Option<String>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Diagnosis {
    pub verdict: &'static str,
    pub mismatch: Mismatch,
    pub missing_physics: Vec<Physics>,
    pub confounded_with: Vec<String>,
    pub separating_experiment: Option<String>,
    pub calibrated_parameters: BTreeMap<String, CalibratedParameter>,
    pub fit_before: FitSummary,
    pub fit_after: FitSummary,
    /// Every screened candidate with its evidence, best first.
    pub candidates: Vec<Physics>,
    pub not_screened: Vec<NotScreened>,
    /// With `unexplained`: a generic smooth correction (linear hats in time
    /// after the turn) fitted to each recording, its value at the end of
    /// the hold: a hypothesis, not physics.
    pub generic_correction: Option<BTreeMap<String, f64>>,
    pub baselines: Baselines,
    pub noise: Vec<NoiseReport>,
    /// Whether the recordings share one noise model (one instrument), and
    /// the likelihood ratio over the recordings that decided it.
    pub noise_sharing: scan::NoiseSharing,
    pub bootstrap: usize,
    /// Filled by the caller (the DEM runs are outside this library).
    pub dem_runs: usize,
    pub wall_s: f64,
    /// Filled by the caller, which knows the recordings' scenarios: the
    /// recalibrated base model as scenario keys, and what it leaves out
    /// ([`model::augmented_model`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub augmented_model: Option<model::AugmentedModel>,
    /// Filled by the caller, which runs the DEM: the found loss's DEM
    /// counterpart fitted by DEM runs ([`refit`]); absent when no found
    /// physics has one or the budget leaves no runs for it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dem_refit: Option<refit::DemRefit>,
    /// Per recording, the curves a report plots (not in the JSON).
    #[serde(skip)]
    pub curves: Vec<Curves>,
}

/// One recording's curves, on the readings the diagnosis used (handling
/// spikes dropped): its residual against the base model, what the base
/// model's nuisance (tare, drift, the recalibrated parameters) explains of
/// it, and the same with the missing physics (or, with `unexplained`, the
/// generic correction) added.
#[derive(Debug, Clone, Default)]
pub struct Curves {
    pub id: String,
    /// s.
    pub t: Vec<f64>,
    /// Recorded minus the base model, g.
    pub residual: Vec<f64>,
    /// The nuisance fit alone, g.
    pub before: Vec<f64>,
    /// The nuisance refitted with the found mean, plus that mean, g.
    pub after: Option<Vec<f64>>,
}

/// [`Curves`] of every recording; `mus`: the found mean per recording.
fn curves_of(meta: &[Meta], prep: &[Prepared], mus: Option<&[Vec<f64>]>) -> Vec<Curves> {
    prep.iter()
        .zip(meta)
        .enumerate()
        .map(|(i, (p, m))| {
            let fitted = |mu: Option<&[f64]>| -> Vec<f64> {
                let r: Vec<f64> = match mu {
                    None => p.r.clone(),
                    Some(mu) => p.r.iter().zip(mu).map(|(a, b)| a - b).collect(),
                };
                let (beta, _) = p.noise.gls(&p.t, &r, &p.nuisance);
                (0..p.t.len())
                    .map(|k| {
                        p.nuisance
                            .iter()
                            .zip(&beta)
                            .map(|(c, b)| c[k] * b)
                            .sum::<f64>()
                            + mu.map_or(0.0, |mu| mu[k])
                    })
                    .collect()
            };
            Curves {
                id: m.id.clone(),
                t: p.t.clone(),
                residual: p.r.clone(),
                before: fitted(None),
                after: mus.and_then(|mus| mus.get(i)).map(|mu| fitted(Some(mu))),
            }
        })
        .collect()
}

/// The windows of the scan, s after the turn ended.
const WINDOWS: [(f64, f64); 5] = [
    (f64::NEG_INFINITY, 4.0),
    (4.0, 15.0),
    (15.0, 45.0),
    (45.0, 135.0),
    (135.0, f64::INFINITY),
];

struct Cell {
    window: usize,
    /// Recordings in it; with `rh`, weighted by humidity.
    members: Vec<usize>,
    label: Option<String>,
    rh: bool,
}

fn cells(meta: &[Meta]) -> Vec<Cell> {
    let mut out = Vec::new();
    let mut groups: Vec<&str> = meta.iter().map(|m| m.group.as_str()).collect();
    groups.sort_unstable();
    groups.dedup();
    let rh_varies = Cand::Moisture.refusal(meta).is_none();
    for w in 0..WINDOWS.len() {
        for i in 0..meta.len() {
            out.push(Cell {
                window: w,
                members: vec![i],
                label: None,
                rh: false,
            });
        }
        for g in &groups {
            let m: Vec<usize> = (0..meta.len()).filter(|&i| meta[i].group == *g).collect();
            if m.len() > 1 && m.len() < meta.len() {
                out.push(Cell {
                    window: w,
                    members: m,
                    label: Some(format!("geometry={g}")),
                    rh: false,
                });
            }
        }
        let mut subs: Vec<&str> = meta.iter().map(|m| m.substrate.as_str()).collect();
        subs.sort_unstable();
        subs.dedup();
        if subs.len() > 1 {
            for s in &subs {
                let m: Vec<usize> = (0..meta.len())
                    .filter(|&i| meta[i].substrate == *s)
                    .collect();
                if m.len() > 1 {
                    out.push(Cell {
                        window: w,
                        members: m,
                        label: Some(format!("substrate={s}")),
                        rh: false,
                    });
                }
            }
        }
        if meta.len() > 1 {
            out.push(Cell {
                window: w,
                members: (0..meta.len()).collect(),
                label: None,
                rh: false,
            });
        }
        if rh_varies {
            out.push(Cell {
                window: w,
                members: (0..meta.len()).collect(),
                label: Some("relative_humidity".into()),
                rh: true,
            });
        }
    }
    out
}

fn window_column(m: &Meta, w: usize, t: &[f64]) -> Vec<f64> {
    let (a, b) = WINDOWS[w];
    t.iter()
        .map(|&x| {
            let u = x - m.turn_s;
            let inside = if w == 0 {
                x >= 0.0 && u < b
            } else {
                u >= a && u < b
            };
            if inside {
                1.0
            } else {
                0.0
            }
        })
        .collect()
}

/// Per recording and window: the projected window column (shared by every
/// residual of the recording under the same noise).
fn window_columns(meta: &[Meta], prep: &[Prepared]) -> Vec<Vec<Vec<f64>>> {
    prep.iter()
        .zip(meta)
        .map(|(p, m)| {
            (0..WINDOWS.len())
                .map(|w| p.project(&window_column(m, w, &p.t)))
                .collect()
        })
        .collect()
}

/// The z score of every cell.
fn scan_z(meta: &[Meta], prep: &[Prepared], cols: &[Vec<Vec<f64>>], cells: &[Cell]) -> Vec<f64> {
    // per recording and window: z = x'e / |x|
    let z: Vec<Vec<f64>> = prep
        .iter()
        .zip(cols)
        .map(|(p, cw)| {
            cw.iter()
                .map(|x| {
                    let n2: f64 = x.iter().map(|v| v * v).sum();
                    if n2 <= 1e-12 {
                        0.0
                    } else {
                        x.iter().zip(&p.e).map(|(a, b)| a * b).sum::<f64>() / n2.sqrt()
                    }
                })
                .collect()
        })
        .collect();
    let mean_rh = {
        let v: Vec<f64> = meta.iter().filter_map(|m| m.relative_humidity).collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    cells
        .iter()
        .map(|c| {
            let wts: Vec<f64> = c
                .members
                .iter()
                .map(|&i| {
                    if c.rh {
                        meta[i].relative_humidity.unwrap_or(mean_rh) - mean_rh
                    } else {
                        1.0
                    }
                })
                .collect();
            let norm = wts.iter().map(|w| w * w).sum::<f64>().sqrt();
            if norm <= 0.0 {
                return 0.0;
            }
            c.members
                .iter()
                .zip(&wts)
                .map(|(&i, w)| w * z[i][c.window])
                .sum::<f64>()
                / norm
        })
        .collect()
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |a, b| a.max(b.abs()))
}

/// The nuisance columns of a recording on a subset of its times: level,
/// drift, and each base parameter's sensitivity.
fn nuisance_fn(input: &TraceInput) -> impl Fn(&[f64]) -> Vec<Vec<f64>> + '_ {
    move |t: &[f64]| {
        let idx: Vec<usize> = t
            .iter()
            .map(|x| input.t.partition_point(|v| v < x).min(input.t.len() - 1))
            .collect();
        let mut cols = vec![vec![1.0; t.len()], t.to_vec()];
        for s in &input.sensitivity {
            if s.iter().any(|v| v.abs() > SENSITIVITY_FLOOR_G) {
                cols.push(idx.iter().map(|&k| s[k]).collect());
            }
        }
        cols
    }
}

/// A sensitivity column below this everywhere (g) is no sensitivity.
const SENSITIVITY_FLOOR_G: f64 = 1e-4;

/// The flexible mean the noise's variances are fitted under: a level per
/// window of the hold (finer than the scan's) and the steps the drip
/// detector finds under a first noise estimate.
fn flex_fn(
    m: &Meta,
) -> impl Fn(&[f64], &[f64], &crate::calib::noise::NoiseModel) -> Vec<Vec<f64>> + '_ {
    const EDGES: [f64; 11] = [
        0.0,
        2.0,
        4.0,
        8.0,
        15.0,
        25.0,
        45.0,
        80.0,
        135.0,
        220.0,
        f64::INFINITY,
    ];
    move |t: &[f64], r: &[f64], noise: &crate::calib::noise::NoiseModel| {
        let mut cols: Vec<Vec<f64>> = Vec::new();
        // the turn itself, then windows after it
        cols.push(
            t.iter()
                .map(|&x| if x >= 0.0 && x < m.turn_s { 1.0 } else { 0.0 })
                .collect(),
        );
        for w in EDGES.windows(2) {
            let c: Vec<f64> = t
                .iter()
                .map(|&x| {
                    let u = x - m.turn_s;
                    if u >= w[0] && u < w[1] {
                        1.0
                    } else {
                        0.0
                    }
                })
                .collect();
            if c.iter().any(|v| *v != 0.0) {
                cols.push(c);
            }
        }
        // steps: found once a first noise estimate exists (sigma_white is
        // 1 g only in the first, probing call)
        if noise.sigma_white < 0.5 {
            let p = Prepared::with_noise(t, r, cols_with_level(t), *noise, Vec::new(), 0);
            let p = p.with_residual(r.to_vec());
            let (jumps, _) = library::detect_jumps(&p, m.turn_s);
            for (s, _) in jumps {
                cols.push(t.iter().map(|&x| if x >= s { 1.0 } else { 0.0 }).collect());
            }
        }
        cols
    }
}

fn cols_with_level(t: &[f64]) -> Vec<Vec<f64>> {
    vec![vec![1.0; t.len()], t.to_vec()]
}

/// The recordings prepared together (their slow noise shared unless the
/// recordings reject that, or as `shared` says), each on the times `ts[i]`
/// with residual `rs[i]`, the fits started from `starts` when given.
fn prepare_with(
    inputs: &[TraceInput],
    ts: &[&[f64]],
    rs: &[Vec<f64>],
    starts: Option<&[Prepared]>,
    shared: Option<bool>,
) -> Result<(Vec<Prepared>, scan::NoiseSharing), String> {
    let nuis: Vec<_> = inputs.iter().map(nuisance_fn).collect();
    let flex: Vec<_> = inputs.iter().map(|inp| flex_fn(&inp.meta)).collect();
    let recs: Vec<scan::Recording> = (0..inputs.len())
        .map(|i| {
            let t = ts[i];
            let span = t[t.len() - 1] - t[0];
            scan::Recording {
                t,
                r: &rs[i],
                nuisance: &nuis[i],
                flex: &flex[i],
                max_tau: MAX_TAU_FRACTION * span,
                start: starts.map(|s| s[i].noise),
            }
        })
        .collect();
    Prepared::new_shared(&recs, shared)
        .map_err(|(i, e)| format!("recording {}: {e}", inputs[i].meta.id))
}

/// The recordings prepared under the base model; their slow noise shared
/// (unless the recordings reject that) when `share_noise`, else each
/// recording's own.
fn prepare(
    inputs: &[TraceInput],
    share_noise: bool,
) -> Result<(Vec<Prepared>, scan::NoiseSharing), String> {
    let ts: Vec<&[f64]> = inputs.iter().map(|inp| inp.t.as_slice()).collect();
    let rs: Vec<Vec<f64>> = inputs
        .iter()
        .map(|inp| inp.y.iter().zip(&inp.base).map(|(a, b)| a - b).collect())
        .collect();
    prepare_with(inputs, &ts, &rs, None, (!share_noise).then_some(false))
}

struct NullLaw {
    t_max: Vec<f64>,
    /// The generic smooth curve's LRT.
    smooth: Vec<f64>,
    lrt: Vec<Vec<f64>>, // per candidate, per draw
}

fn candidate_lrts(meta: &[Meta], prep: &[Prepared], cands: &[Cand]) -> Vec<f64> {
    let all: Vec<usize> = (0..meta.len()).collect();
    cands
        .iter()
        .map(|c| c.fit(meta, prep, &all).map_or(0.0, |f| f.lrt))
        .collect()
}

#[allow(clippy::too_many_arguments)]
fn null_law(
    inputs: &[TraceInput],
    meta: &[Meta],
    prep: &[Prepared],
    shared: bool,
    cells: &[Cell],
    cands: &[Cand],
    opts: &Options,
    ctl: &Control,
) -> Result<NullLaw, DiagnoseError> {
    let done = AtomicUsize::new(0);
    let draws: Vec<(f64, f64, Vec<f64>)> = (0..opts.bootstrap)
        .into_par_iter()
        .map(|b| {
            if ctl.cancelled() {
                return Err(DiagnoseError::Cancelled);
            }
            let mut rng = crate::rng::Rng::new(opts.seed.wrapping_mul(1_000_003) + b as u64);
            let rs: Vec<Vec<f64>> = prep.iter().map(|p| p.draw(&mut rng)).collect();
            let ts: Vec<&[f64]> = prep.iter().map(|p| p.t.as_slice()).collect();
            // the data's decision on sharing the noise is repeated, not retaken
            let boot: Vec<Prepared> = match prepare_with(inputs, &ts, &rs, Some(prep), Some(shared))
            {
                Ok((b, _)) => b,
                Err(_) => prep
                    .iter()
                    .zip(rs)
                    .map(|(p, r)| p.with_residual(r))
                    .collect(),
            };
            let cols = window_columns(meta, &boot);
            let t = max_abs(&scan_z(meta, &boot, &cols, cells));
            let sm = library::smooth_lrt(meta, &boot).0;
            let draw = (t, sm, candidate_lrts(meta, &boot, cands));
            if let Some(report) = ctl.progress {
                report(done.fetch_add(1, Ordering::Relaxed) + 1, opts.bootstrap);
            }
            Ok(draw)
        })
        .collect::<Result<_, _>>()?;
    let mut lrt = vec![Vec::with_capacity(draws.len()); cands.len()];
    let mut t_max = Vec::with_capacity(draws.len());
    let mut smooth = Vec::with_capacity(draws.len());
    for (t, sm, l) in draws {
        t_max.push(t);
        smooth.push(sm);
        for (k, v) in l.into_iter().enumerate() {
            lrt[k].push(v);
        }
    }
    Ok(NullLaw { t_max, smooth, lrt })
}

fn upper_p(sample: &[f64], x: f64) -> f64 {
    (1 + sample.iter().filter(|v| **v >= x).count()) as f64 / (sample.len() + 1) as f64
}

fn quantile(sample: &[f64], q: f64) -> f64 {
    let mut s = sample.to_vec();
    s.sort_by(f64::total_cmp);
    if s.is_empty() {
        return f64::INFINITY;
    }
    let k = ((q * (s.len() + 1) as f64).ceil() as usize).clamp(1, s.len()) - 1;
    s[k]
}

/// The p-value of the whole family (the scan's max |z|, the generic
/// smooth curve's LRT and each candidate's LRT): the smallest of their bootstrap p-values, referred to
/// the law of that minimum over the draws.
fn family_p(null: &NullLaw, stat: f64, smooth: f64, lrts: &[f64]) -> f64 {
    let b = null.t_max.len();
    if b == 0 {
        return 1.0;
    }
    let p_of =
        |sample: &[f64], x: f64| sample.iter().filter(|v| **v >= x).count() as f64 / b as f64;
    let min_obs = lrts
        .iter()
        .enumerate()
        .map(|(k, l)| upper_p(&null.lrt[k], *l))
        .fold(
            upper_p(&null.t_max, stat).min(upper_p(&null.smooth, smooth)),
            f64::min,
        );
    let exceed = (0..b)
        .filter(|&d| {
            let m = (0..lrts.len())
                .map(|k| p_of(&null.lrt[k], null.lrt[k][d]))
                .fold(
                    p_of(&null.t_max, null.t_max[d]).min(p_of(&null.smooth, null.smooth[d])),
                    f64::min,
                );
            m <= min_obs
        })
        .count();
    (1 + exceed) as f64 / (b + 1) as f64
}

/// Westfall–Young min-P: each candidate's p-value adjusted for having
/// screened them all, from the same bootstrap draws.
fn min_p_adjusted(null: &NullLaw, observed: &[f64]) -> Vec<f64> {
    let b = null.t_max.len();
    let k = observed.len();
    if b == 0 {
        return vec![1.0; k];
    }
    let min_p: Vec<f64> = (0..b)
        .map(|d| {
            (0..k)
                .map(|c| {
                    null.lrt[c].iter().filter(|v| **v >= null.lrt[c][d]).count() as f64 / b as f64
                })
                .fold(1.0, f64::min)
        })
        .collect();
    (0..k)
        .map(|c| {
            let p = upper_p(&null.lrt[c], observed[c]);
            (1 + min_p.iter().filter(|m| **m <= p).count()) as f64 / (b + 1) as f64
        })
        .collect()
}

/// A held-out check of a candidate.
struct Heldout {
    gap_closed: Option<f64>,
    p: Option<f64>,
    method: String,
    /// Held-out raw RMSE (g) of the base and with the candidate.
    rmse_base: f64,
    rmse_aug: f64,
}

/// One recording's part of a held-out check: on its held-out readings, the
/// prediction `m` (whitened, orthogonal to the nuisance) and the residual
/// after it `eps`.
struct HeldoutPart {
    m: Vec<f64>,
    eps: Vec<f64>,
}

/// Readings per block of the held-out bootstrap (whatever serial
/// correlation the noise model left is shorter than this).
const HELDOUT_BLOCK: usize = 20;

/// The one-sided p-value of a held-out improvement `gain` (the drop in the
/// whitened sum of squares, less any charge): the law of the improvement
/// with the prediction held fixed and the residual after it resampled in
/// blocks of [`HELDOUT_BLOCK`] readings within each recording, centred,
/// `gain* = gain + 2 Σ m (ε* − ε̄)`; p is the share of draws at or below 0.
/// Only the noise varies between draws: the prediction's own shape (its
/// m², large early and small late, say) is not taken for noise.
fn heldout_p(parts: &[HeldoutPart], gain: f64, seed: u64) -> f64 {
    if gain <= 0.0 {
        return 1.0;
    }
    let mut rng = crate::rng::Rng::new(seed);
    let b = 999;
    let means: Vec<f64> = parts
        .iter()
        .map(|p| p.eps.iter().sum::<f64>() / p.eps.len().max(1) as f64)
        .collect();
    let mut at_or_below = 0;
    for _ in 0..b {
        let mut g = gain;
        for (p, mean) in parts.iter().zip(&means) {
            let n = p.eps.len();
            if n == 0 {
                continue;
            }
            let l = HELDOUT_BLOCK.min(n);
            let mut j = 0;
            while j < n {
                let start = ((rng.uniform() * (n - l + 1) as f64) as usize).min(n - l);
                for k in 0..l.min(n - j) {
                    g += 2.0 * p.m[j + k] * (p.eps[start + k] - mean);
                }
                j += l;
            }
        }
        if g <= 0.0 {
            at_or_below += 1;
        }
    }
    (1 + at_or_below) as f64 / (b + 1) as f64
}

fn heldout(cand: Cand, fit: &Fit, meta: &[Meta], prep: &[Prepared], seed: u64) -> Heldout {
    let n = meta.len();
    let mut parts: Vec<HeldoutPart> = Vec::new();
    let (mut gap, mut closed) = (0.0, 0.0);
    let (mut sb, mut sa, mut cnt) = (0.0, 0.0, 0usize);
    // `penalty`: a charge on the improvement (the steps' detection threshold)
    let mut add = |p: &Prepared, mu: &[f64], mask: Option<&[bool]>, penalty: f64| {
        let idx: Vec<usize> = (0..p.e.len())
            .filter(|&i| mask.is_none_or(|m| m[i]))
            .collect();
        let pm = p.project(mu);
        let part = HeldoutPart {
            m: idx.iter().map(|&i| pm[i]).collect(),
            eps: idx.iter().map(|&i| p.e[i] - pm[i]).collect(),
        };
        let k = part.m.len() as f64;
        let floor = k * p.dof() / p.e.len() as f64;
        let ssb: f64 = idx.iter().map(|&i| p.e[i] * p.e[i]).sum();
        let ssa: f64 = part.eps.iter().map(|e| e * e).sum();
        gap += ssb - floor;
        closed += ssb - ssa - penalty;
        parts.push(part);
        let rb = p.raw_rmse_after(None, mask);
        let ra = p.raw_rmse_after(Some(mu), mask);
        sb += rb * rb * k;
        sa += ra * ra * k;
        cnt += k as usize;
    };
    let method;
    if cand == Cand::BondRupture {
        // each recording's own steps, each charged the detection threshold
        method = "steps found in each recording, each charged the detection threshold".into();
        for (i, jumps) in &fit.jumps {
            if let Some(mu) = cand.mean(fit, meta, prep, *i) {
                add(
                    &prep[*i],
                    &mu,
                    None,
                    jumps.len() as f64 * library::JUMP_GAIN,
                );
            }
        }
    } else {
        // each recording predicted from a fit to the others (once each)
        let loro: Vec<(usize, Vec<f64>)> = (0..n)
            .filter_map(|i| {
                let others: Vec<usize> = (0..n).filter(|&j| j != i).collect();
                let f = cand.fit(meta, prep, &others)?;
                Some((i, cand.mean(&f, meta, prep, i)?))
            })
            .collect();
        if !loro.is_empty() {
            method = format!("leave one recording out ({} of {n})", loro.len());
            for (i, mu) in &loro {
                add(&prep[*i], mu, None, 0.0);
            }
        } else {
            method = "the later half of each recording's hold, fitted on the earlier".into();
            // fit on each recording's earlier part, predict the later
            let mut train = Vec::new();
            let mut masks = Vec::new();
            for (p, m) in prep.iter().zip(meta) {
                let end = p.t[p.t.len() - 1];
                let split = m.turn_s + 0.5 * (end - m.turn_s);
                let keep: Vec<usize> = (0..p.t.len()).filter(|&k| p.t[k] <= split).collect();
                let t: Vec<f64> = keep.iter().map(|&k| p.t[k]).collect();
                let r: Vec<f64> = keep.iter().map(|&k| p.r[k]).collect();
                let cols: Vec<Vec<f64>> = p
                    .nuisance
                    .iter()
                    .map(|c| keep.iter().map(|&k| c[k]).collect())
                    .collect();
                train.push(Prepared::with_noise(&t, &r, cols, p.noise, Vec::new(), 0));
                masks.push(p.t.iter().map(|&x| x > split).collect::<Vec<bool>>());
            }
            let all: Vec<usize> = (0..n).collect();
            if let Some(f) = cand.fit(meta, &train, &all) {
                for i in 0..n {
                    if let Some(mu) = cand.mean(&f, meta, prep, i) {
                        add(&prep[i], &mu, Some(&masks[i]), 0.0);
                    }
                }
            }
        }
    }
    let (gap_closed, p) = if parts.is_empty() {
        (None, None)
    } else {
        // the gap to the noise floor is measured with the sampling noise
        // of every reading's square (a χ² of thousands of degrees of
        // freedom, ± 2√n), which can be as large as an effect of a few noise
        // units: a gap measured below what the prediction closed is taken
        // as that much (the share is then 1), not as none
        let frac = if closed <= 0.0 {
            0.0
        } else {
            closed / gap.max(closed)
        };
        (Some(frac), Some(heldout_p(&parts, closed, seed)))
    };
    let rm = |s: f64| {
        if cnt > 0 {
            (s / cnt as f64).sqrt()
        } else {
            0.0
        }
    };
    Heldout {
        gap_closed,
        p,
        method,
        rmse_base: rm(sb),
        rmse_aug: rm(sa),
    }
}

/// The candidate's parameters in physical terms.
fn parameters(
    cand: Cand,
    fit: &Fit,
    meta: &[Meta],
    prep: &[Prepared],
) -> (BTreeMap<String, f64>, BTreeMap<String, [f64; 2]>) {
    let mut p = BTreeMap::new();
    let mut iv = BTreeMap::new();
    for (k, name) in cand.shape_names().iter().enumerate() {
        p.insert(name.to_string(), fit.shape[k]);
        if let Some(i) = fit.shape_interval90.get(k) {
            iv.insert(name.to_string(), *i);
        }
    }
    match cand {
        Cand::BondRupture => {
            p.insert("events_per_s".into(), fit.amps[0]);
            p.insert("mean_drop_g".into(), fit.amps[1]);
            let r = fit.amps[0];
            let se = fit.amp_se[0];
            iv.insert(
                "events_per_s".into(),
                [(r - 1.645 * se).max(0.0), r + 1.645 * se],
            );
        }
        Cand::Moisture => {
            p.insert("loss_g_per_unit_rh".into(), fit.amps[0]);
            iv.insert(
                "loss_g_per_unit_rh".into(),
                [
                    (fit.amps[0] - 1.645 * fit.amp_se[0]).max(0.0),
                    fit.amps[0] + 1.645 * fit.amp_se[0],
                ],
            );
        }
        _ => {
            let key = match cand {
                Cand::ViscousCreep | Cand::AdhesionAging => "drained_mass_g",
                Cand::WallAdhesion => "released_mass_g",
                _ => "transient_loss_g",
            };
            for (j, label) in fit.slots.iter().enumerate() {
                if !fit.used[j] {
                    continue;
                }
                let name = if fit.slots.len() == 1 {
                    key.to_string()
                } else {
                    format!("{key}[{label}]")
                };
                let (a, se) = (fit.amps[j], fit.amp_se[j]);
                p.insert(name.clone(), a);
                iv.insert(name, [(a - 1.645 * se).max(0.0), a + 1.645 * se]);
            }
        }
    }
    // the loss the fit predicts at the end of the hold, averaged over recordings
    let ends: Vec<f64> = (0..meta.len())
        .filter_map(|i| {
            cand.mean(fit, meta, prep, i)
                .and_then(|m| m.last().copied())
        })
        .collect();
    if !ends.is_empty() {
        p.insert(
            "loss_at_end_g".into(),
            -ends.iter().sum::<f64>() / ends.len() as f64,
        );
    }
    (p, iv)
}

fn plausible(cand: Cand, fit: &Fit, meta: &[Meta], params: &BTreeMap<String, f64>) -> bool {
    let dosed = meta.iter().map(|m| m.dosed_g).fold(0.0, f64::max);
    let loss_ok = params
        .get("loss_at_end_g")
        .is_none_or(|l| l.is_finite() && *l <= dosed);
    let shape_ok = match cand {
        // a time scale at the edge of the search: the data do not bound it
        Cand::ViscousCreep => fit.shape[0] < 2999.0,
        Cand::WallAdhesion => fit.shape[0] > 3.01 && fit.shape[0] < 2999.0,
        Cand::AdhesionAging => fit.shape[1] < 2999.0,
        // drips: at least two, and steps rather than smooth slumps
        Cand::BondRupture => {
            fit.amps[1] <= 0.5 * dosed
                && fit.jumps.iter().map(|(_, j)| j.len()).sum::<usize>() >= 2
                && fit.sharp_share >= 0.7
        }
        // the wettest recording loses no more than was dosed
        Cand::Moisture => {
            let wettest = meta
                .iter()
                .filter_map(|m| m.relative_humidity)
                .fold(0.0, f64::max);
            fit.amps[0] * (wettest - fit.shape[1]).max(0.0) <= dosed
        }
        Cand::LiquidBridge | Cand::RollingResistance => true,
    };
    loss_ok && shape_ok
}

struct Judged {
    cand: Cand,
    fit: Fit,
    physics: Physics,
    passed_all: bool,
    /// Every gate but the clean residuals (a second effect may clean them).
    passed_but_clean: bool,
    bic: f64,
    heldout: Heldout,
}

#[allow(clippy::too_many_arguments)]
fn judge(
    cands: &[Cand],
    meta: &[Meta],
    prep: &[Prepared],
    cells: &[Cell],
    null: &NullLaw,
    crit: f64,
    n_eff: f64,
    opts: &Options,
) -> Vec<Judged> {
    let all: Vec<usize> = (0..meta.len()).collect();
    let fits: Vec<Option<Fit>> = cands.iter().map(|c| c.fit(meta, prep, &all)).collect();
    let observed: Vec<f64> = fits
        .iter()
        .map(|f| f.as_ref().map_or(0.0, |f| f.lrt))
        .collect();
    let p_adj = min_p_adjusted(null, &observed);
    let mut out = Vec::new();
    for (k, (c, f)) in cands.iter().zip(fits).enumerate() {
        let Some(fit) = f else { continue };
        if fit.lrt <= 0.0 {
            continue;
        }
        let delta_bic = fit.ic_dof() * n_eff.max(2.0).ln() - fit.lrt;
        let ho = heldout(*c, &fit, meta, prep, opts.seed + k as u64);
        let (params, iv) = parameters(*c, &fit, meta, prep);
        let mut ok_plausible = plausible(*c, &fit, meta, &params);
        let mut smooth_note = String::new();
        if *c == Cand::BondRupture {
            // steps must explain more than a generic smooth curve does
            let (ls, ds) = library::smooth_lrt(meta, prep);
            let bic_smooth = ds as f64 * n_eff.max(2.0).ln() - ls;
            ok_plausible &= delta_bic < bic_smooth - 2.0;
            smooth_note = format!(
                "; ΔBIC {delta_bic:.1} against {bic_smooth:.1} for a generic smooth curve (steps must win by 2)"
            );
        }
        // the residuals after it
        let after: Vec<Prepared> = (0..meta.len())
            .map(|i| match c.mean(&fit, meta, prep, i) {
                Some(mu) => {
                    prep[i].with_residual(prep[i].r.iter().zip(&mu).map(|(a, b)| a - b).collect())
                }
                None => prep[i].clone(),
            })
            .collect();
        let wc = window_columns(meta, &after);
        let t_after = max_abs(&scan_z(meta, &after, &wc, cells));
        let clean = t_after < crit;
        let mut passed = Vec::new();
        let mut failed = Vec::new();
        let mut gate = |ok: bool, what: String| {
            if ok {
                passed.push(what)
            } else {
                failed.push(what)
            }
        };
        gate(
            p_adj[k] < opts.alpha,
            format!(
                "likelihood ratio {:.1}, p = {:.3} adjusted over the candidates (< {})",
                fit.lrt, p_adj[k], opts.alpha
            ),
        );
        gate(
            delta_bic <= BIC_GATE,
            format!(
                "ΔBIC = {delta_bic:.1} on n_eff = {n_eff:.0} (≤ {BIC_GATE}){}",
                if *c == Cand::BondRupture {
                    format!(
                        "; each step charged {} ln n_eff (its size, its time, the search for it)",
                        library::STEP_IC_DOF
                    )
                } else {
                    String::new()
                }
            ),
        );
        let ho_ok = ho.gap_closed.is_some_and(|g| g >= HELDOUT_GATE)
            && ho.p.is_some_and(|p| p < opts.alpha);
        gate(
            ho_ok,
            match (ho.gap_closed, ho.p) {
                (Some(g), Some(p)) => format!(
                    "held out ({}): {:.0} % of the gap to the noise floor closed, p = {p:.3} (≥ {:.0} %, < {})",
                    ho.method,
                    100.0 * g,
                    100.0 * HELDOUT_GATE,
                    opts.alpha
                ),
                _ => format!("held out ({}): nothing to predict", ho.method),
            },
        );
        gate(
            ok_plausible,
            if *c == Cand::BondRupture {
                format!(
                    "parameters physically plausible (two steps or more, {:.0} % of the mass in sharp steps, ≥ 70 %{smooth_note})",
                    100.0 * fit.sharp_share
                )
            } else {
                "parameters physically plausible".into()
            },
        );
        gate(
            clean,
            format!("residuals after it: max |z| = {t_after:.2} (< {crit:.2})"),
        );
        let passed_all = failed.is_empty();
        let passed_but_clean = failed.len() == usize::from(!clean);
        out.push(Judged {
            cand: *c,
            physics: Physics {
                name: c.name().to_string(),
                parameters: params,
                interval90: iv,
                evidence: Evidence {
                    lrt: fit.lrt,
                    dof: fit.dof,
                    p_adjusted: p_adj[k],
                    delta_bic,
                    heldout_gap_closed: ho.gap_closed,
                    heldout_p: ho.p,
                    heldout_method: ho.method.clone(),
                    plausible: ok_plausible,
                    clean_after: clean,
                    passed,
                    failed,
                },
            },
            fit,
            passed_all,
            passed_but_clean,
            bic: delta_bic,
            heldout: ho,
        });
    }
    out.sort_by(|a, b| {
        b.passed_but_clean
            .cmp(&a.passed_but_clean)
            .then(b.passed_all.cmp(&a.passed_all))
            .then(a.bic.total_cmp(&b.bic))
    });
    out
}

/// Whether `rich` nests `simple` (its extra parameter at a boundary gives it).
fn nests(rich: Cand, simple: Cand) -> bool {
    rich == Cand::AdhesionAging && simple == Cand::ViscousCreep
}

/// Runs the diagnosis.
pub fn diagnose(inputs: &[TraceInput], opts: &Options) -> Result<Diagnosis, String> {
    diagnose_with(inputs, opts, &Control::default()).map_err(|e| e.to_string())
}

/// [`diagnose`] under a caller's [`Control`]: stopped between bootstrap
/// draws once its cancel flag is set, the draws reported as they finish.
pub fn diagnose_with(
    inputs: &[TraceInput],
    opts: &Options,
    ctl: &Control,
) -> Result<Diagnosis, DiagnoseError> {
    if inputs.is_empty() {
        return Err(DiagnoseError::Invalid("no recordings to diagnose".into()));
    }
    let meta: Vec<Meta> = inputs.iter().map(|i| i.meta.clone()).collect();
    let (prep, noise_sharing) = prepare(inputs, opts.share_noise)?;
    let cells = cells(&meta);
    let cands: Vec<Cand> = library::ALL
        .iter()
        .copied()
        .filter(|c| c.refusal(&meta).is_none())
        .collect();
    let mut not_screened: Vec<NotScreened> = library::NOT_SCREENED
        .iter()
        .map(|(n, r)| NotScreened {
            name: n.to_string(),
            reason: r.to_string(),
        })
        .collect();
    for c in library::ALL {
        if let Some(r) = c.refusal(&meta) {
            not_screened.push(NotScreened {
                name: c.name().into(),
                reason: r,
            });
        }
    }

    // locate
    let wc = window_columns(&meta, &prep);
    let z = scan_z(&meta, &prep, &wc, &cells);
    let stat = max_abs(&z);
    let null = null_law(
        inputs,
        &meta,
        &prep,
        noise_sharing.shared,
        &cells,
        &cands,
        opts,
        ctl,
    )?;
    if ctl.cancelled() {
        return Err(DiagnoseError::Cancelled);
    }
    let crit = quantile(&null.t_max, 1.0 - opts.alpha);
    // one family: the window scan and every candidate's matched fit, its
    // p-value the min-P of them all under the same bootstrap draws
    let observed: Vec<f64> = candidate_lrts(&meta, &prep, &cands);
    let smooth_obs = library::smooth_lrt(&meta, &prep).0;
    let p_value = family_p(&null, stat, smooth_obs, &observed);
    let located = p_value < opts.alpha;
    // the cells above the scan's family-wise critical value; when only a
    // matched fit rejects, the strongest cell
    let top = z.iter().copied().fold(0.0_f64, |a, b| a.max(b.abs()));
    let cut = if top >= crit { crit } else { top };
    let mut where_: Vec<(f64, Where)> = cells
        .iter()
        .zip(&z)
        .filter(|(_, z)| z.abs() >= cut && cut > 0.0)
        .map(|(c, z)| {
            let (a, b) = WINDOWS[c.window];
            let turn = c
                .members
                .iter()
                .map(|&i| meta[i].turn_s)
                .fold(0.0, f64::max);
            let end = c
                .members
                .iter()
                .map(|&i| prep[i].t[prep[i].t.len() - 1])
                .fold(0.0, f64::max);
            let lo = if c.window == 0 { 0.0 } else { turn + a };
            let hi = if b.is_finite() {
                (turn + b).min(end)
            } else {
                end
            };
            (
                z.abs(),
                Where {
                    observable: "residual_mass_g".into(),
                    scenario_ids: c.members.iter().map(|&i| meta[i].id.clone()).collect(),
                    window_s: [lo, hi],
                    factor: c.label.clone(),
                    effect_sigma: *z,
                },
            )
        })
        .collect();
    where_.sort_by(|a, b| b.0.total_cmp(&a.0));
    let where_: Vec<Where> = where_.into_iter().map(|(_, w)| w).take(12).collect();
    let onset_s = where_
        .iter()
        .map(|w| w.window_s[0])
        .fold(None, |a: Option<f64>, b| Some(a.map_or(b, |a| a.min(b))));

    let n_eff: f64 = prep.iter().map(|p| p.n_eff).sum();
    let nll0: f64 = prep.iter().map(|p| p.nll_after(None)).sum();
    let rmse = |mus: &[Option<Vec<f64>>]| {
        let (mut s, mut n) = (0.0, 0usize);
        for (p, mu) in prep.iter().zip(mus) {
            let r = p.raw_rmse_after(mu.as_deref(), None);
            s += r * r * p.t.len() as f64;
            n += p.t.len();
        }
        (s / n.max(1) as f64).sqrt()
    };
    let none: Vec<Option<Vec<f64>>> = vec![None; prep.len()];
    let fit_before = FitSummary {
        rmse: rmse(&none),
        heldout_rmse: rmse(&none),
        nll: nll0,
    };

    // calibrated parameters: the sensitivities' coefficients
    let mut calibrated = BTreeMap::new();
    for (k, th) in opts.theta.iter().enumerate() {
        let sensitive: Vec<usize> = (0..inputs.len())
            .filter(|&i| {
                inputs[i]
                    .sensitivity
                    .get(k)
                    .is_some_and(|s| s.iter().any(|v| v.abs() > SENSITIVITY_FLOOR_G))
            })
            .collect();
        let value = if sensitive.is_empty() {
            th.value
        } else {
            // the column index of this parameter among the recording's nuisance
            let coef: Vec<f64> = sensitive
                .iter()
                .filter_map(|&i| {
                    let pos = 2
                        + (0..k)
                            .filter(|&j| {
                                inputs[i].sensitivity[j]
                                    .iter()
                                    .any(|v| v.abs() > SENSITIVITY_FLOOR_G)
                            })
                            .count();
                    prep[i].beta.get(pos).copied()
                })
                .collect();
            let b = coef.iter().sum::<f64>() / coef.len().max(1) as f64;
            th.value + b * (th.stepped_to - th.value)
        };
        calibrated.insert(
            th.name.clone(),
            CalibratedParameter {
                value,
                base: th.value,
                sensitive: !sensitive.is_empty(),
            },
        );
    }

    // baselines: AIC and BIC with i.i.d. noise
    let iid: Vec<Prepared> = prep
        .iter()
        .map(|p| {
            let (beta, _) = p.noise.gls(&p.t, &p.r, &p.nuisance);
            let res: Vec<f64> = (0..p.t.len())
                .map(|i| {
                    p.r[i]
                        - p.nuisance
                            .iter()
                            .zip(&beta)
                            .map(|(c, b)| c[i] * b)
                            .sum::<f64>()
                })
                .collect();
            let sd = (res.iter().map(|v| v * v).sum::<f64>() / res.len() as f64)
                .sqrt()
                .max(1e-12);
            let m = crate::calib::noise::NoiseModel {
                tare: 0.0,
                drift_per_s: 0.0,
                sigma_white: sd,
                sigma_ar: sd * 1e-6,
                tau_s: 1e-3,
            };
            Prepared::with_noise(&p.t, &p.r, p.nuisance.clone(), m, beta, 0)
        })
        .collect();
    let n_all: usize = prep.iter().map(|p| p.t.len()).sum();
    let all: Vec<usize> = (0..meta.len()).collect();
    let mut aic_best: Option<(f64, &str)> = None;
    let mut bic_best: Option<(f64, &str)> = None;
    for c in &cands {
        if let Some(f) = c.fit(&meta, &iid, &all) {
            let aic = f.lrt - 2.0 * f.dof as f64;
            let bic = f.lrt - f.dof as f64 * (n_all as f64).ln();
            if aic > 0.0 && aic_best.is_none_or(|(v, _)| aic > v) {
                aic_best = Some((aic, c.name()));
            }
            if bic > 0.0 && bic_best.is_none_or(|(v, _)| bic > v) {
                bic_best = Some((bic, c.name()));
            }
        }
    }
    let baselines = Baselines {
        aic_iid: aic_best.map(|(_, n)| n.to_string()),
        bic_iid: bic_best.map(|(_, n)| n.to_string()),
    };

    let noise: Vec<NoiseReport> = prep
        .iter()
        .zip(&meta)
        .zip(inputs)
        .map(|((p, m), inp)| NoiseReport {
            id: m.id.clone(),
            sigma_white_g: p.noise.sigma_white,
            sigma_ar_g: p.noise.sigma_ar,
            tau_s: p.noise.tau_s,
            spikes_dropped: p.spikes,
            n_eff: p.n_eff,
            readings: inp.t.len(),
            recorded_readings: inp.recorded,
        })
        .collect();

    let mut out = Diagnosis {
        verdict: "no_mismatch",
        mismatch: Mismatch {
            located,
            p_value,
            statistic: stat,
            critical_value: crit,
            onset_s: if located { onset_s } else { None },
            where_: if located { where_ } else { Vec::new() },
        },
        missing_physics: Vec::new(),
        confounded_with: Vec::new(),
        separating_experiment: None,
        calibrated_parameters: calibrated,
        fit_before,
        fit_after: fit_before,
        candidates: Vec::new(),
        not_screened,
        generic_correction: None,
        baselines,
        noise,
        noise_sharing,
        bootstrap: opts.bootstrap,
        dem_runs: 0,
        wall_s: 0.0,
        augmented_model: None,
        dem_refit: None,
        curves: Vec::new(),
    };
    if !located {
        out.curves = curves_of(&meta, &prep, None);
        return Ok(out);
    }

    // name: the best candidate through every gate but the clean residuals;
    // if residuals are left, a second candidate on them, and the pair must
    // leave clean residuals
    let mut total_mu: Vec<Vec<f64>> = prep.iter().map(|p| vec![0.0; p.t.len()]).collect();
    let mut heldout_rmse = None;
    let judged = judge(&cands, &meta, &prep, &cells, &null, crit, n_eff, opts);
    out.candidates = judged.iter().map(|j| j.physics.clone()).collect();
    let pick = |judged: &'_ [Judged], need_clean: bool| -> Option<(usize, Vec<usize>)> {
        let ok = |j: &Judged| {
            if need_clean {
                j.passed_all
            } else {
                j.passed_but_clean
            }
        };
        let best = judged.iter().position(ok)?;
        let b = &judged[best];
        // a richer nested winner that does not beat the simpler gives way
        let chosen = judged
            .iter()
            .position(|j| ok(j) && nests(b.cand, j.cand) && b.fit.lrt - j.fit.lrt < NESTED_LRT)
            .unwrap_or(best);
        let c = &judged[chosen];
        // a rival need not be strong enough to be claimed itself (its own
        // ΔBIC and held-out gates): fitting the mismatch nearly as well
        // (its LRT significant, its parameters plausible, within
        // CONFOUND_BIC) is enough to make the claim unsafe; every candidate
        // that passes `ok` passes this too
        let rival = |j: &Judged| {
            let ev = &j.physics.evidence;
            ev.p_adjusted < opts.alpha && ev.plausible && (ev.clean_after || !need_clean)
        };
        let confounded: Vec<usize> = (0..judged.len())
            .filter(|&k| k != chosen && k != best && rival(&judged[k]))
            .filter(|&k| {
                let j = &judged[k];
                if j.bic - c.bic >= CONFOUND_BIC {
                    return false;
                }
                // a richer nested candidate only counts if it beats the simpler
                if nests(j.cand, c.cand) {
                    j.fit.lrt - c.fit.lrt >= NESTED_LRT
                } else if nests(c.cand, j.cand) {
                    c.fit.lrt - j.fit.lrt < NESTED_LRT
                } else {
                    true
                }
            })
            .collect();
        Some((chosen, confounded))
    };
    let add_mean = |total: &mut Vec<Vec<f64>>, j: &Judged, on: &[Prepared]| {
        for (i, tm) in total.iter_mut().enumerate() {
            if let Some(mu) = j.cand.mean(&j.fit, &meta, on, i) {
                tm.iter_mut().zip(&mu).for_each(|(a, b)| *a += b);
            }
        }
    };
    match pick(&judged, false) {
        None => out.verdict = "unexplained",
        Some((c, conf)) if !conf.is_empty() => {
            out.verdict = "not_identifiable";
            out.confounded_with = std::iter::once(judged[c].cand.name().to_string())
                .chain(conf.iter().map(|&k| judged[k].cand.name().to_string()))
                .collect();
            out.separating_experiment = Some(
                library::separating_experiment(judged[c].cand, judged[conf[0]].cand).to_string(),
            );
        }
        Some((c, _)) => {
            let first = &judged[c];
            heldout_rmse = Some(first.heldout.rmse_aug);
            out.fit_before.heldout_rmse = first.heldout.rmse_base;
            add_mean(&mut total_mu, first, &prep);
            if first.passed_all {
                out.verdict = "identified";
                out.missing_physics.push(first.physics.clone());
            } else if opts.max_effects >= 2 {
                // residuals remain: a second effect on them
                let current: Vec<Prepared> = prep
                    .iter()
                    .zip(&total_mu)
                    .map(|(p, mu)| {
                        p.with_residual(p.r.iter().zip(mu).map(|(a, b)| a - b).collect())
                    })
                    .collect();
                let rest: Vec<Cand> = cands.iter().copied().filter(|k| *k != first.cand).collect();
                let second = judge(&rest, &meta, &current, &cells, &null, crit, n_eff, opts);
                match pick(&second, true) {
                    Some((c2, conf2)) if conf2.is_empty() => {
                        out.verdict = "identified";
                        let mut p1 = first.physics.clone();
                        p1.evidence.passed.push(format!(
                            "residuals clean with {} as well",
                            second[c2].cand.name()
                        ));
                        p1.evidence.failed.clear();
                        p1.evidence.clean_after = true;
                        out.missing_physics.push(p1);
                        out.missing_physics.push(second[c2].physics.clone());
                        add_mean(&mut total_mu, &second[c2], &current);
                    }
                    _ => out.verdict = "unexplained",
                }
            } else {
                out.verdict = "unexplained";
            }
        }
    }

    out.curves = curves_of(&meta, &prep, None);
    if out.verdict == "identified" {
        out.curves = curves_of(&meta, &prep, Some(&total_mu));
        let mus: Vec<Option<Vec<f64>>> = total_mu.iter().cloned().map(Some).collect();
        out.fit_after = FitSummary {
            rmse: rmse(&mus),
            heldout_rmse: heldout_rmse.unwrap_or(f64::NAN),
            nll: prep
                .iter()
                .zip(&total_mu)
                .map(|(p, mu)| p.nll_after(Some(mu)))
                .sum(),
        };
    } else if out.verdict == "unexplained" {
        // a generic correction (a hypothesis, not physics): the smooth
        // curve of the omnibus test fitted to each recording
        let (_, _, curves) = library::smooth_fit(&meta, &prep);
        out.curves = curves_of(&meta, &prep, Some(&curves));
        let mut shifts = BTreeMap::new();
        for (m, c) in meta.iter().zip(&curves) {
            shifts.insert(
                format!("{}: correction at the end of the hold, g", m.id),
                c.last().copied().unwrap_or(0.0),
            );
        }
        let mus: Vec<Option<Vec<f64>>> = curves.into_iter().map(Some).collect();
        out.fit_after = FitSummary {
            rmse: rmse(&mus),
            heldout_rmse: fit_before.heldout_rmse,
            nll: prep
                .iter()
                .zip(&mus)
                .map(|(p, mu)| p.nll_after(mu.as_deref()))
                .sum(),
        };
        out.generic_correction = Some(shifts);
    }
    Ok(out)
}

#[cfg(test)]
mod tests;
