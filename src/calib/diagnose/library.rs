//! The library of left-out physics the diagnosis can name: each candidate's
//! signature on the recorded mass of a turn test (plate or tape), in the
//! reduced-order form the screening fits, with the amplitudes it shares
//! across recordings and the parameters it reports.
//!
//! The signatures (u = time since the turn ended, s):
//!
//! | name | loss of mass | shared across |
//! |---|---|---|
//! | `viscous_creep` | A·(1 − (1 + u/τ)^(−1/2)): Jeffreys drainage of a Newtonian film | every substrate of a test geometry (cohesive failure) |
//! | `adhesion_aging` | A·(1 − (1 + (τ_c/τ)·e^(−t_open/τ_c)·(1 − e^(−u/τ_c)))^(−1/2)): the same film stiffening as it cures, η ∝ e^(t_age/τ_c) from mixing (needs two open times or more) | every substrate |
//! | `wall_adhesion` | A_s·(1 − e^(−u/τ_w)): the paste letting go of one substrate | one amplitude per substrate |
//! | `bond_rupture` | Σ_j δ_j·H(t − t_j): discrete drips, Bell-activated ruptures | each recording its own events; the rate is shared |
//! | `liquid_bridge`, `rolling_resistance` | A·(1 − e^(−(u − u₀)/δ)), −1 ≤ u₀ ≤ 2 s, δ ≤ 2 s: extra loss in the turn transient | every substrate |
//! | `moisture` | k·(RH − RH₀)₊·(1 − e^(−u/δ)), 0 ≤ RH₀ < 0.95: a loss that follows the recorded humidity above a threshold (water taken up weakens the adhesive bond; none below RH₀) | one slope |
//!
//! Every amplitude is a loss (≥ 0) and no slot loses more than was dosed: a
//! shape whose best amplitudes would (a film larger than the dose draining
//! at a vanishing fluidity, say) is left out of the search.
//!
//! `air_drag` leaves no trace in the plate's mass (it acts on paste already
//! falling) and `filler_segregation` and `rib_trapping` need observables a
//! plate's mass does not carry; they are listed as not screened, with why.

use super::scan::{joint_fit, Prepared};

/// What the diagnosis knows of one recording besides its readings.
#[derive(Debug, Clone)]
pub struct Meta {
    pub id: String,
    /// The test geometry (kind, mass, plate, tilt) without the substrate.
    pub group: String,
    pub substrate: String,
    pub relative_humidity: Option<f64>,
    pub open_time_min: Option<f64>,
    /// End of the turn, s after it began.
    pub turn_s: f64,
    pub dosed_g: f64,
}

/// The screened candidates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cand {
    ViscousCreep,
    AdhesionAging,
    WallAdhesion,
    BondRupture,
    LiquidBridge,
    RollingResistance,
    Moisture,
}

pub const ALL: [Cand; 7] = [
    Cand::ViscousCreep,
    Cand::AdhesionAging,
    Cand::WallAdhesion,
    Cand::BondRupture,
    Cand::LiquidBridge,
    Cand::RollingResistance,
    Cand::Moisture,
];

/// Candidates of the vocabulary that the mass of a turn test cannot show,
/// with the reason.
pub const NOT_SCREENED: [(&str, &str); 3] = [
    (
        "air_drag",
        "drag acts only on paste already falling: it leaves no trace in the mass on the plate, so data with drag alone are a null",
    ),
    (
        "filler_segregation",
        "needs the bulk density of top and bottom samples or a storage-time covariate, which these recordings do not carry",
    ),
    (
        "rib_trapping",
        "a plateau offset on a ribbed tape: screened only for rib_drop recordings, and a plate has no ribs",
    ),
];

/// A minimum-step threshold for the drip detector: a step enters when it
/// lowers the whitened sum of squares by more than this.
pub const JUMP_GAIN: f64 = 16.0;
const MAX_JUMPS: usize = 15;
/// A step is a loss only when it fits better than the slow noise's own
/// transient at its place (an innovation decaying with the correlation
/// time) by this much of the whitened sum of squares (2 ln LR).
const PERSIST_GAIN: f64 = 2.0;

fn logspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| (a.ln() + (b.ln() - a.ln()) * i as f64 / (n - 1) as f64).exp())
        .collect()
}

/// Per recording, per amplitude slot: the projected column (or none).
type Columns = Vec<Vec<Option<Vec<f64>>>>;

/// One candidate fitted to a set of recordings.
#[derive(Debug, Clone)]
pub struct Fit {
    pub cand: Cand,
    /// The shape parameters (empty for `bond_rupture`).
    pub shape: Vec<f64>,
    /// One amplitude per slot.
    pub amps: Vec<f64>,
    /// Their standard errors (conditional on the shape).
    pub amp_se: Vec<f64>,
    pub slots: Vec<String>,
    /// Whether each slot had a recording in the fit.
    pub used: Vec<bool>,
    /// The drop of the whitened sum of squares (the LRT under fixed noise).
    pub lrt: f64,
    /// Free parameters: amplitudes that came out non-zero plus the shape's.
    pub dof: usize,
    /// Each shape parameter's profile 90 % interval over the grid.
    pub shape_interval90: Vec<[f64; 2]>,
    /// `bond_rupture`: each fitted recording's steps (time, size g).
    pub jumps: Vec<(usize, Vec<(f64, f64)>)>,
    /// `bond_rupture`: the share of the dropped mass in steps that fit
    /// better than any ramp at the same place ([`sharp_mass`]) (1 for the others).
    pub sharp_share: f64,
}

/// What the information criterion charges a step of `bond_rupture`, in
/// parameters: its size, its time and the search for that time. A step
/// placed where the data fit best is a change point, and the maximum of the
/// fit's gain over the places searched grows with their number: BIC's 2 ln n
/// (size and time) lets a smooth loss with a sharp onset be cut into steps
/// that outscore its own smooth form; the modified BIC for change points in
/// a mean (Zhang & Siegmund 2007; the `changepoint` package's MBIC penalty)
/// charges 3 ln n.
pub const STEP_IC_DOF: f64 = 3.0;

impl Fit {
    /// The parameters the information criterion charges: the free ones, a
    /// step of `bond_rupture` at [`STEP_IC_DOF`].
    pub fn ic_dof(&self) -> f64 {
        if self.cand == Cand::BondRupture {
            let steps: usize = self.jumps.iter().map(|(_, j)| j.len()).sum();
            STEP_IC_DOF * steps as f64
        } else {
            self.dof as f64
        }
    }
}

impl Cand {
    pub fn name(self) -> &'static str {
        match self {
            Cand::ViscousCreep => "viscous_creep",
            Cand::AdhesionAging => "adhesion_aging",
            Cand::WallAdhesion => "wall_adhesion",
            Cand::BondRupture => "bond_rupture",
            Cand::LiquidBridge => "liquid_bridge",
            Cand::RollingResistance => "rolling_resistance",
            Cand::Moisture => "moisture",
        }
    }

    /// The names of the shape parameters (with units).
    pub fn shape_names(self) -> &'static [&'static str] {
        match self {
            Cand::ViscousCreep => &["drainage_time_s"],
            Cand::AdhesionAging => &["drainage_time_s", "cure_time_s"],
            Cand::WallAdhesion => &["release_time_s"],
            Cand::BondRupture => &[],
            Cand::LiquidBridge | Cand::RollingResistance => &["onset_s", "delay_s"],
            Cand::Moisture => &["delay_s", "rh_threshold"],
        }
    }

    /// Why the candidate does not apply to these recordings, if it does not.
    pub fn refusal(self, meta: &[Meta]) -> Option<String> {
        match self {
            Cand::AdhesionAging => {
                let mut open: Vec<f64> = meta.iter().filter_map(|m| m.open_time_min).collect();
                if open.len() < meta.len() {
                    return Some("needs conditions.open_time_min on every recording".into());
                }
                open.sort_by(f64::total_cmp);
                (open[open.len() - 1] - open[0] < 1.0).then(|| {
                    "needs recordings at two open times or more: at one open time curing only \
                     reshapes the creep (confounded with viscous_creep; the experiment that \
                     separates them: repeat after a longer open time)"
                        .into()
                })
            }
            Cand::Moisture => {
                let rh: Vec<f64> = meta.iter().filter_map(|m| m.relative_humidity).collect();
                if rh.len() < meta.len() {
                    return Some("needs conditions.relative_humidity on every recording".into());
                }
                let (lo, hi) = rh
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                        (a.min(v), b.max(v))
                    });
                (hi - lo < 0.05).then(|| {
                    "the recordings' relative humidity does not vary (≥ 0.05 needed)".into()
                })
            }
            _ => None,
        }
    }

    /// The grid of shape parameters the screening searches.
    fn grid(self) -> Vec<Vec<f64>> {
        match self {
            Cand::ViscousCreep => logspace(0.3, 3000.0, 25)
                .into_iter()
                .map(|v| vec![v])
                .collect(),
            Cand::AdhesionAging => {
                let mut g = Vec::new();
                for t0 in logspace(0.3, 3000.0, 13) {
                    for tc in logspace(20.0, 5000.0, 12) {
                        g.push(vec![t0, tc]);
                    }
                }
                g
            }
            Cand::WallAdhesion => logspace(3.0, 3000.0, 21)
                .into_iter()
                .map(|v| vec![v])
                .collect(),
            Cand::LiquidBridge | Cand::RollingResistance => {
                // onset relative to the turn's end (a recording's time
                // origin is uncertain by a second or two), then its pace
                let mut g = Vec::new();
                for on in [-1.0, -0.5, 0.0, 0.5, 1.0, 2.0] {
                    for d in [0.2, 0.5, 1.0, 2.0] {
                        g.push(vec![on, d]);
                    }
                }
                g
            }
            Cand::Moisture => {
                // the pace of the loss, then the humidity below which the
                // paste takes up no water that matters (0: a loss ∝ RH)
                let mut g = Vec::new();
                for d in [0.5, 1.0, 2.0, 5.0, 10.0] {
                    for k in 0..19 {
                        g.push(vec![d, 0.05 * k as f64]);
                    }
                }
                g
            }
            Cand::BondRupture => Vec::new(),
        }
    }

    /// The amplitude slots (each held ≥ 0, a loss): their labels and each
    /// recording's slot.
    fn slots(self, meta: &[Meta]) -> (Vec<String>, Vec<usize>) {
        let mut labels: Vec<String> = Vec::new();
        let mut of = Vec::new();
        for m in meta {
            let label = match self {
                Cand::WallAdhesion => format!("{} on {}", m.group, m.substrate),
                Cand::Moisture => "per unit relative humidity".to_string(),
                _ => m.group.clone(),
            };
            let k = labels.iter().position(|l| *l == label).unwrap_or_else(|| {
                labels.push(label);
                labels.len() - 1
            });
            of.push(k);
        }
        (labels, of)
    }

    /// The amplitude that loses 1 g at most on the recordings `meta`: 1 for
    /// the amplitudes that are masses (a drained, released or transient
    /// mass), 1 / (wettest RH − RH₀) for moisture's loss per unit humidity.
    fn amp_per_loss(self, shape: &[f64], meta: &[Meta]) -> f64 {
        match self {
            Cand::Moisture => {
                let wettest = meta
                    .iter()
                    .filter_map(|m| m.relative_humidity)
                    .fold(0.0, f64::max);
                let span = wettest - shape[1];
                if span > 0.0 {
                    1.0 / span
                } else {
                    f64::INFINITY
                }
            }
            _ => 1.0,
        }
    }

    /// The mass change (g, negative for a loss) of unit amplitude on
    /// recording `m` at times `t`.
    pub fn curve(self, shape: &[f64], m: &Meta, t: &[f64]) -> Vec<f64> {
        let u = |t: f64| (t - m.turn_s).max(0.0);
        let f = |t: f64| -> f64 {
            let u = u(t);
            match self {
                Cand::ViscousCreep => 1.0 - (1.0 + u / shape[0]).powf(-0.5),
                Cand::AdhesionAging => {
                    // η grows as e^(t_age/τ_c) from mixing, t_age = open time + u
                    let (t0, tc) = (shape[0], shape[1]);
                    let open = m.open_time_min.unwrap_or(0.0) * 60.0;
                    let k = (tc / t0) * (-open / tc).exp();
                    1.0 - (1.0 + k * (1.0 - (-u / tc).exp())).powf(-0.5)
                }
                Cand::WallAdhesion => 1.0 - (-u / shape[0]).exp(),
                Cand::LiquidBridge | Cand::RollingResistance => {
                    let v = t - m.turn_s - shape[0];
                    if v > 0.0 && t >= 0.0 {
                        1.0 - (-v / shape[1]).exp()
                    } else {
                        0.0
                    }
                }
                // a recording of unknown humidity is not taken to lose any
                // (the candidate is refused unless every recording has one)
                Cand::Moisture => {
                    (m.relative_humidity.unwrap_or(0.0) - shape[1]).max(0.0)
                        * (1.0 - (-u / shape[0]).exp())
                }
                Cand::BondRupture => 0.0,
            }
        };
        t.iter().map(|&t| -f(t)).collect()
    }

    /// Fits the candidate to the recordings `subset` (indices into `meta` and
    /// `prep`); `None` when it does not apply or has nothing to fit.
    pub fn fit(self, meta: &[Meta], prep: &[Prepared], subset: &[usize]) -> Option<Fit> {
        if subset.is_empty() {
            return None;
        }
        let sub_meta: Vec<Meta> = subset.iter().map(|&i| meta[i].clone()).collect();
        if self.refusal(&sub_meta).is_some() {
            return None;
        }
        if self == Cand::BondRupture {
            return Some(fit_jumps(meta, prep, subset));
        }
        let (labels, of) = self.slots(meta);
        let k = labels.len();
        let nonneg = vec![true; k];
        let e: Vec<&[f64]> = subset.iter().map(|&i| prep[i].e.as_slice()).collect();
        // each slot's largest dose: no slot loses more than that
        let mut caps = vec![0.0_f64; k];
        for &i in subset {
            caps[of[i]] = caps[of[i]].max(meta[i].dosed_g);
        }
        let mut best: Option<(f64, Vec<f64>, Vec<f64>, Columns)> = None;
        let mut profile: Vec<(Vec<f64>, f64)> = Vec::new();
        for shape in self.grid() {
            let cols: Vec<Vec<Option<Vec<f64>>>> = subset
                .iter()
                .map(|&i| {
                    let mut row = vec![None; k];
                    let c = self.curve(&shape, &meta[i], &prep[i].t);
                    row[of[i]] = Some(prep[i].project(&c));
                    row
                })
                .collect();
            let (a, lrt) = joint_fit(&e, &cols, &nonneg);
            // a shape whose amplitudes would drain more than was dosed is
            // no physics (a huge film times a vanishing fluidity, say)
            if a.iter()
                .zip(&caps)
                .any(|(a, cap)| *a > cap * self.amp_per_loss(&shape, &sub_meta))
            {
                continue;
            }
            profile.push((shape.clone(), lrt));
            if best.as_ref().is_none_or(|b| lrt > b.0) {
                best = Some((lrt, shape, a, cols));
            }
        }
        let (lrt, shape, amps, cols) = best?;
        // the amplitudes' standard errors from the information matrix
        let mut g = nalgebra::DMatrix::<f64>::zeros(k, k);
        for row in &cols {
            for j in 0..k {
                for l in 0..k {
                    if let (Some(x), Some(y)) = (&row[j], &row[l]) {
                        g[(j, l)] += x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>();
                    }
                }
            }
        }
        let gi = g
            .pseudo_inverse(1e-12)
            .unwrap_or_else(|_| nalgebra::DMatrix::zeros(k, k));
        let amp_se: Vec<f64> = (0..k).map(|j| gi[(j, j)].max(0.0).sqrt()).collect();
        let used: Vec<bool> = (0..k).map(|j| subset.iter().any(|&i| of[i] == j)).collect();
        let dof = amps
            .iter()
            .zip(&used)
            .filter(|(a, u)| **u && **a != 0.0)
            .count()
            + shape.len();
        let shape_interval90 = (0..shape.len())
            .map(|d| {
                let inside: Vec<f64> = profile
                    .iter()
                    .filter(|(_, l)| *l >= lrt - 2.706)
                    .map(|(s, _)| s[d])
                    .collect();
                [
                    inside.iter().copied().fold(f64::INFINITY, f64::min),
                    inside.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                ]
            })
            .collect();
        Some(Fit {
            cand: self,
            shape,
            amps,
            amp_se,
            slots: labels,
            used,
            lrt,
            dof,
            shape_interval90,
            jumps: Vec::new(),
            sharp_share: 1.0,
        })
    }

    /// The fitted mass change (g) on recording `i` at its readings' times;
    /// `None` when the fit has no amplitude for it (its slot was not among
    /// the recordings fitted) or, for `bond_rupture`, no events of it.
    pub fn mean(self, fit: &Fit, meta: &[Meta], prep: &[Prepared], i: usize) -> Option<Vec<f64>> {
        let t = &prep[i].t;
        if self == Cand::BondRupture {
            let (_, jumps) = fit.jumps.iter().find(|(k, _)| *k == i)?;
            return Some(
                t.iter()
                    .map(|&x| {
                        -jumps
                            .iter()
                            .filter(|(s, _)| x >= *s)
                            .map(|(_, d)| d)
                            .sum::<f64>()
                    })
                    .collect(),
            );
        }
        let (_, of) = self.slots(meta);
        let slot = of[i];
        if !fit.used.get(slot).copied().unwrap_or(false) {
            return None;
        }
        let a = fit.amps[slot];
        let c = self.curve(&fit.shape, &meta[i], t);
        Some(c.into_iter().map(|v| v * a).collect())
    }
}

/// A loss of 1 g from `at` on (the column of a drip at that time).
fn loss_step(t: &[f64], at: f64) -> Vec<f64> {
    t.iter()
        .map(|&x| if x >= at { -1.0 } else { 0.0 })
        .collect()
}

/// What the (whitened, projected) column `x` takes from the residual `res`
/// fitted with a size ≥ 0: `(x·res)² / x·x`, 0 when its best size is not
/// positive.
fn loss_gain(x: &[f64], res: &[f64]) -> f64 {
    let b: f64 = x.iter().zip(res).map(|(a, r)| a * r).sum();
    let n: f64 = x.iter().map(|a| a * a).sum();
    if n > 0.0 && b > 0.0 {
        b * b / n
    } else {
        0.0
    }
}

/// Steps of the mean on one recording, chosen greedily: each step (a loss
/// at a reading's time after the turn) enters while it lowers the whitened
/// sum of squares by more than [`JUMP_GAIN`] and fits better than the slow
/// noise's own decaying transient at its place (by [`PERSIST_GAIN`]); all
/// sizes are refitted (≥ 0) after each.
pub fn detect_jumps(p: &Prepared, turn_s: f64) -> (Vec<(f64, f64)>, f64) {
    let starts: Vec<usize> = (1..p.t.len()).filter(|&k| p.t[k] > turn_s).collect();
    let cols: Vec<Vec<f64>> = starts
        .iter()
        .map(|&k| p.project(&loss_step(&p.t, p.t[k])))
        .collect();
    let norms: Vec<f64> = cols.iter().map(|c| c.iter().map(|v| v * v).sum()).collect();
    let mut chosen: Vec<usize> = Vec::new();
    let mut sizes: Vec<f64> = Vec::new();
    let mut passing: Vec<usize> = Vec::new();
    let mut total = 0.0;
    while chosen.len() < MAX_JUMPS {
        // the residual after the chosen steps
        let mut res = p.e.clone();
        for (j, &c) in chosen.iter().enumerate() {
            res.iter_mut()
                .zip(&cols[c])
                .for_each(|(r, x)| *r -= sizes[j] * x);
        }
        let mut pick: Option<(usize, f64)> = None;
        for (c, col) in cols.iter().enumerate() {
            if chosen.contains(&c) || passing.contains(&c) || norms[c] <= 0.0 {
                continue;
            }
            let b: f64 = col.iter().zip(&res).map(|(x, r)| x * r).sum();
            if b <= 0.0 {
                continue; // a gain of mass is not a drip
            }
            let gain = b * b / norms[c];
            if pick.is_none_or(|(_, g)| gain > g) {
                pick = Some((c, gain));
            }
        }
        let Some((c, gain)) = pick else { break };
        if gain < JUMP_GAIN {
            break;
        }
        // a loss stays lost; a large innovation of the slow noise decays
        // with its correlation time: a step the noise's own transient
        // explains as well is noise (a heavy-tailed load cell's), not a drip
        let k = starts[c];
        let transient: Vec<f64> =
            p.t.iter()
                .map(|&x| {
                    if x >= p.t[k] {
                        -(-(x - p.t[k]) / p.noise.tau_s).exp()
                    } else {
                        0.0
                    }
                })
                .collect();
        let gain_t = loss_gain(&p.project(&transient), &res);
        if gain - gain_t < PERSIST_GAIN {
            passing.push(c);
            continue;
        }
        let mut trial = chosen.clone();
        trial.push(c);
        let rows: Vec<Vec<Option<Vec<f64>>>> =
            vec![trial.iter().map(|&j| Some(cols[j].clone())).collect()];
        let (a, drop) = joint_fit(&[p.e.as_slice()], &rows, &vec![true; trial.len()]);
        if drop - total < JUMP_GAIN * 0.5 {
            break;
        }
        // keep only steps with a size
        let kept: Vec<(usize, f64)> = trial
            .iter()
            .copied()
            .zip(a)
            .filter(|(_, s)| *s > 0.0)
            .collect();
        chosen = kept.iter().map(|(c, _)| *c).collect();
        sizes = kept.iter().map(|(_, s)| *s).collect();
        total = drop;
    }
    let jumps = chosen
        .iter()
        .zip(&sizes)
        .map(|(&c, &s)| (p.t[starts[c]], s))
        .collect();
    (jumps, total)
}

/// A generic smooth departure on every recording (no physics): linear hats
/// at knots 3, 10, 30, 60, 100, 150, 220 and 300 s after the turn's end
/// (the last held to the hold's end), free sign, fitted per recording. The
/// omnibus member of the scan (an effect no candidate has the shape of) and
/// the comparator a step model must beat: a smooth misfit cut into steps is
/// not drips. Gives (LRT, degrees of freedom).
pub fn smooth_lrt(meta: &[Meta], prep: &[Prepared]) -> (f64, usize) {
    let (lrt, dof, _) = smooth_fit(meta, prep);
    (lrt, dof)
}

/// [`smooth_lrt`] with each recording's fitted curve (g, on its times).
pub fn smooth_fit(meta: &[Meta], prep: &[Prepared]) -> (f64, usize, Vec<Vec<f64>>) {
    const KNOTS: [f64; 9] = [0.0, 3.0, 10.0, 30.0, 60.0, 100.0, 150.0, 220.0, 300.0];
    let (mut lrt, mut dof) = (0.0, 0usize);
    let mut means = Vec::new();
    for (m, p) in meta.iter().zip(prep) {
        let raw: Vec<Vec<f64>> = (1..KNOTS.len())
            .map(|k| {
                let (a, c) = (KNOTS[k - 1], KNOTS[k]);
                let b = KNOTS.get(k + 1).copied();
                let col: Vec<f64> =
                    p.t.iter()
                        .map(|&x| {
                            let u = x - m.turn_s;
                            if u <= a {
                                0.0
                            } else if u <= c {
                                (u - a) / (c - a)
                            } else {
                                match b {
                                    Some(b) => ((b - u) / (b - c)).max(0.0),
                                    None => 1.0,
                                }
                            }
                        })
                        .collect();
                col
            })
            .collect();
        let cols: Vec<Option<Vec<f64>>> = raw
            .iter()
            .map(|c| c.iter().any(|v| *v != 0.0).then(|| p.project(c)))
            .collect();
        let k = cols.len();
        let used = cols.iter().filter(|c| c.is_some()).count();
        let (a, drop) = joint_fit(&[p.e.as_slice()], &[cols], &vec![false; k]);
        lrt += drop;
        dof += used;
        means.push(
            (0..p.t.len())
                .map(|i| raw.iter().zip(&a).map(|(c, b)| c[i] * b).sum())
                .collect(),
        );
    }
    (lrt, dof, means)
}

/// The widths (s) of the ramps a step must beat to count as sharp.
pub const RAMP_WIDTHS_S: [f64; 4] = [10.0, 20.0, 40.0, 80.0];

/// The mass in steps of `jumps` that no ramp at the same place fits as well
/// ([`RAMP_WIDTHS_S`], each centred on the step): a drip is a step; a smooth
/// slump or a slowly draining film is not, however its loss was cut into
/// steps (one ramp width alone lets a loss smoother than it pass as steps).
pub fn sharp_mass(p: &Prepared, jumps: &[(f64, f64)]) -> (f64, f64) {
    let ramp = |s: f64, w: f64| -> Vec<f64> {
        p.t.iter()
            .map(|&x| -((x - s + 0.5 * w) / w).clamp(0.0, 1.0))
            .collect()
    };
    let cols: Vec<Vec<f64>> = jumps
        .iter()
        .map(|(s, _)| p.project(&loss_step(&p.t, *s)))
        .collect();
    let (mut sharp, mut all) = (0.0, 0.0);
    for (j, (s, d)) in jumps.iter().enumerate() {
        // the residual with the other steps taken out
        let mut res = p.e.clone();
        for (i, (_, di)) in jumps.iter().enumerate() {
            if i != j {
                res.iter_mut().zip(&cols[i]).for_each(|(r, x)| *r -= di * x);
            }
        }
        let gain = |x: &[f64]| loss_gain(x, &res);
        all += d;
        let smooth = RAMP_WIDTHS_S
            .iter()
            .map(|&w| gain(&p.project(&ramp(*s, w))))
            .fold(0.0, f64::max);
        if gain(&cols[j]) >= smooth {
            sharp += d;
        }
    }
    (sharp, all)
}

fn fit_jumps(meta: &[Meta], prep: &[Prepared], subset: &[usize]) -> Fit {
    let mut jumps = Vec::new();
    let mut lrt = 0.0;
    let mut count = 0usize;
    let mut size = 0.0;
    let mut span = 0.0;
    let (mut sharp, mut all) = (0.0, 0.0);
    for &i in subset {
        let p = &prep[i];
        // steps after the turn: the turn's own loss is a transient
        let (j, drop) = detect_jumps(p, meta[i].turn_s);
        let (sh, al) = sharp_mass(p, &j);
        sharp += sh;
        all += al;
        lrt += drop;
        count += j.len();
        size += j.iter().map(|(_, s)| s).sum::<f64>();
        span += p.t.last().copied().unwrap_or(0.0).max(0.0);
        jumps.push((i, j));
    }
    let rate = if span > 0.0 { count as f64 / span } else { 0.0 };
    let mean_size = if count > 0 { size / count as f64 } else { 0.0 };
    Fit {
        cand: Cand::BondRupture,
        shape: Vec::new(),
        amps: vec![rate, mean_size],
        amp_se: vec![
            if span > 0.0 {
                (count as f64).sqrt() / span
            } else {
                0.0
            },
            0.0,
        ],
        slots: vec!["events per s".into(), "mean drop g".into()],
        used: vec![true, true],
        lrt,
        dof: 2 * count,
        shape_interval90: Vec::new(),
        jumps,
        sharp_share: if all > 0.0 { sharp / all } else { 0.0 },
    }
}

/// The experiment that would tell two confounded candidates apart.
pub fn separating_experiment(a: Cand, b: Cand) -> &'static str {
    use Cand::*;
    let pair = |x, y| (a == x && b == y) || (a == y && b == x);
    if pair(ViscousCreep, AdhesionAging) {
        "open time: repeat the test after a longer open time (curing lowers the loss, creep does not care)"
    } else if pair(LiquidBridge, RollingResistance) {
        "bulk density and turn rate: a liquid bridge loosens the packing; rolling resistance changes with the turn rate"
    } else if a == WallAdhesion || b == WallAdhesion {
        "substrate: repeat on the other substrate (a wall effect is confined to one, flow of the paste is not)"
    } else if a == BondRupture || b == BondRupture {
        "sampling rate and peel rate: drips are steps, creep is smooth; peel force rises with rate only for creep"
    } else if a == Moisture || b == Moisture {
        "humidity: condition the substrate at two humidities"
    } else {
        "turn angle: a larger turn loads the film more"
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::diagnose::cols_with_level;
    use crate::calib::noise::NoiseModel;

    /// A recording of 300 s at 1 Hz with a load cell's noise (white 5 mg and
    /// AR(1) 5 mg, 8 s) and the mean `loss` (g), prepared under that noise.
    fn prepared(loss: impl Fn(f64) -> f64, seed: u64) -> Prepared {
        let noise = NoiseModel {
            tare: 0.0,
            drift_per_s: 0.0,
            sigma_white: 0.005,
            sigma_ar: 0.005,
            tau_s: 8.0,
        };
        let t: Vec<f64> = (0..300).map(|i| i as f64).collect();
        let mut rng = crate::rng::Rng::new(seed);
        let mut gauss = || {
            let (u1, u2) = (rng.uniform().max(1e-300), rng.uniform());
            (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
        };
        let rho = (-1.0_f64 / 8.0).exp();
        let mut ar = 0.005 * gauss();
        let r: Vec<f64> = t
            .iter()
            .map(|&x| {
                ar = rho * ar + 0.005 * (1.0 - rho * rho).sqrt() * gauss();
                -loss(x) + ar + 0.005 * gauss()
            })
            .collect();
        Prepared::with_noise(&t, &r, cols_with_level(&t), noise, Vec::new(), 0)
    }

    #[test]
    fn a_curing_paste_is_never_fitted_a_film_larger_than_its_dose() {
        // a paste 5 min after mixing loses 30 mg within a minute of
        // the turn; 15 min after mixing it has gelled and loses nothing. A
        // huge film draining at a vanishing fluidity fits that shape too
        // (the unconstrained best: a drained mass of 26 t); the fit
        // must find the film no larger than the dose
        let meta: Vec<Meta> = [5.0, 5.0, 15.0, 15.0]
            .iter()
            .enumerate()
            .map(|(k, &open)| Meta {
                id: format!("r{k}"),
                group: "drip_droop 2 g 90°".into(),
                substrate: "galvanized_steel".into(),
                relative_humidity: None,
                open_time_min: Some(open),
                turn_s: 1.0,
                dosed_g: 2.0,
            })
            .collect();
        let prep: Vec<Prepared> = meta
            .iter()
            .enumerate()
            .map(|(k, m)| {
                let short = m.open_time_min == Some(5.0);
                prepared(
                    move |x: f64| {
                        if short {
                            0.03 * (1.0 - (-(x - 1.0).max(0.0) / 20.0).exp())
                        } else {
                            0.0
                        }
                    },
                    40 + k as u64,
                )
            })
            .collect();
        let all: Vec<usize> = (0..4).collect();
        let fit = Cand::AdhesionAging.fit(&meta, &prep, &all).unwrap();
        assert!(
            fit.amps.iter().all(|a| *a <= 2.0),
            "drained mass {:?} g of a 2 g dose (shape {:?})",
            fit.amps,
            fit.shape
        );
        let end = |i: usize| -Cand::AdhesionAging.mean(&fit, &meta, &prep, i).unwrap()[299];
        assert!(
            (end(0) - 0.03).abs() < 0.01,
            "loss at the end {:.4} g",
            end(0)
        );
        assert!(end(2) < 0.003, "gelled paste loses {:.4} g", end(2));
    }

    #[test]
    fn a_drop_is_a_sharp_step_and_a_slow_drain_cut_into_steps_is_not() {
        let (mut drop_sharp, mut drain_sharp) = (0, 0);
        for seed in 0..30 {
            // a 40 mg drip at 150 s
            let p = prepared(|x| if x >= 150.0 { 0.04 } else { 0.0 }, seed);
            let (sh, all) = sharp_mass(&p, &[(150.0, 0.04)]);
            drop_sharp += usize::from(all > 0.0 && sh == all);
            // the same 40 mg lost evenly over 160 s, a step put at its middle
            let p = prepared(|x| 0.04 * ((x - 70.0) / 160.0).clamp(0.0, 1.0), seed);
            let (sh, _) = sharp_mass(&p, &[(150.0, 0.04)]);
            drain_sharp += usize::from(sh > 0.0);
        }
        // measured: 30/30 and 4/30 (a 20 s ramp alone: 7/30 drains sharp)
        assert!(
            drop_sharp >= 29,
            "a drip was taken for a ramp {drop_sharp}/30"
        );
        assert!(
            drain_sharp <= 5,
            "a drain was taken for a drip {drain_sharp}/30"
        );
    }

    #[test]
    fn a_drip_stays_lost_and_a_large_innovation_of_the_slow_noise_is_no_drip() {
        let (mut drips, mut transients) = (0, 0);
        for seed in 0..30 {
            // a 30 mg drip at 150 s
            let p = prepared(|x| if x >= 150.0 { 0.03 } else { 0.0 }, seed);
            let (j, _) = detect_jumps(&p, 1.0);
            drips += usize::from(j.iter().any(|(s, _)| (s - 150.0).abs() <= 1.0));
            // the slow noise's own large innovation there: 30 mg decaying
            // with its correlation time (8 s), as a heavy-tailed load cell
            // gives
            let p = prepared(
                |x| {
                    if x >= 150.0 {
                        0.03 * (-(x - 150.0) / 8.0).exp()
                    } else {
                        0.0
                    }
                },
                seed,
            );
            let (j, _) = detect_jumps(&p, 1.0);
            transients += usize::from(j.iter().any(|(s, _)| (s - 150.0).abs() <= 1.0));
        }
        // measured: 30/30 and 0/30 (without the transient comparison 10/30
        // transients are taken for drips)
        eprintln!("drips found {drips}/30, transients taken for drips {transients}/30");
        assert!(drips >= 28, "drips found {drips}/30");
        assert!(
            transients <= 3,
            "transients taken for drips {transients}/30"
        );
    }

    #[test]
    fn a_step_placed_where_noise_fits_best_gains_more_than_bic_charges_its_time() {
        // on noise alone, the loss step that fits best over a recording's
        // places after the turn: its gain is what a drip model takes from
        // noise, which the criterion must charge
        let mut gains = Vec::new();
        let mut ln_n = 0.0;
        for seed in 0..40 {
            let p = prepared(|_| 0.0, 1000 + seed);
            ln_n += p.n_eff.ln() / 40.0;
            let best = (1..p.t.len())
                .filter(|&k| p.t[k] > 1.0)
                .map(|k| loss_gain(&p.project(&loss_step(&p.t, p.t[k])), &p.e))
                .fold(0.0, f64::max);
            gains.push(best);
        }
        let mean = gains.iter().sum::<f64>() / gains.len() as f64;
        eprintln!(
            "best step's gain on noise: mean {mean:.2}; ln n_eff {ln_n:.2}: BIC charges {:.2}, the step charge {:.2}",
            2.0 * ln_n,
            STEP_IC_DOF * ln_n
        );
        // a step at a place fixed in advance gains 1 on average (χ²(1));
        // searched for, its time takes more than the ln n_eff BIC charges a
        // parameter (measured: 6.70 against 1 + 3.59), and the change point's
        // charge covers size and search (10.8)
        assert!(
            mean - 1.0 > ln_n,
            "the search gained {:.2}, ln n_eff {ln_n:.2}",
            mean - 1.0
        );
        assert!(mean < STEP_IC_DOF * ln_n, "mean gain {mean:.2}");
    }
}
