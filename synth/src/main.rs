//! remora-synth: concealed-effect drip-test recordings for benchmarking
//! `remora diagnose`, and the scorer of its answers.
//!
//! It shares no code with remora (it does not depend on it; remora does not
//! depend on this): each effect is written here in a functional form unlike
//! the diagnosis's candidate — a shear-thinning (Herschel–Bulkley, n = 0.6)
//! draining film integrated in time, the same film stiffening by
//! Kamal–Sourour cure kinetics, load-dependent Poisson drips, a stretched-
//! exponential (Weibull) release from one substrate, a logistic necking in
//! the turn, a humidity power law — and some effects outside the library
//! (a mass uptake, a thermal oscillation, a late slump). The instrument
//! stage adds a load cell's noise: white + AR(1), drift, tare, dosing error,
//! time-origin offset, handling spikes, 1 mg rounding; heavy-tailed nulls
//! use Student-t innovations and an unmodelled curved drift.
//!
//! Each effect's size is set by its non-absorbable signal-to-noise ratio
//! Δ*: its norm after whitening by the nominal noise and projecting out
//! level and drift (computed here by a dense Cholesky GLS), over all
//! recordings of the case.
//!
//! `remora-synth suite --out DIR [--seed S] [--per-cell K]` writes
//! `DIR/cases/case-NNN/*.json` (what the tool reads) and `DIR/keys/case-NNN.json`
//! (the answer key, which only the scorer reads).
//! `remora-synth score --suite DIR --results DIR [--json]` scores
//! `remora bench diagnose`'s results against the keys.

use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

// ---------------------------------------------------------------- random

/// SplitMix64 with a polar-method normal.
struct Rand(u64);

impl Rand {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn between(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }
    fn gauss(&mut self) -> f64 {
        loop {
            let x = 2.0 * self.unit() - 1.0;
            let y = 2.0 * self.unit() - 1.0;
            let s = x * x + y * y;
            if s > 0.0 && s < 1.0 {
                return x * (-2.0 * s.ln() / s).sqrt();
            }
        }
    }
    /// Student-t with `nu` degrees of freedom, scaled to unit variance.
    fn student(&mut self, nu: usize) -> f64 {
        let chi2: f64 = (0..nu).map(|_| self.gauss().powi(2)).sum();
        let t = self.gauss() / (chi2 / nu as f64).sqrt();
        t * ((nu as f64 - 2.0) / nu as f64).sqrt()
    }
}

// ---------------------------------------------------------------- the test

const T0: i32 = -30;
const T1: i32 = 300;
const TURN_S: f64 = 1.0;
const DOSE_G: f64 = 2.0;
// the instrument's nominal noise
const WHITE_G: f64 = 0.005;
const AR_RHO: f64 = 0.9;
const AR_INNOV_G: f64 = 0.003;

fn times() -> Vec<f64> {
    (T0..=T1).map(|k| k as f64).collect()
}

#[derive(Clone)]
struct RecSpec {
    substrate: &'static str,
    rh: f64,
    open_time_min: f64,
}

#[derive(Clone, Copy, PartialEq, Debug)]
enum Effect {
    Creep,
    Aging,
    Drips,
    Wall,
    Necking,
    Moisture,
    Drag,
    Gain,
    Oscillation,
    LateSlump,
}

impl Effect {
    /// The name in the diagnosis's vocabulary (outside ones: `outside:…`).
    fn truth(self) -> &'static str {
        match self {
            Effect::Creep => "viscous_creep",
            Effect::Aging => "adhesion_aging",
            Effect::Drips => "bond_rupture",
            Effect::Wall => "wall_adhesion",
            Effect::Necking => "liquid_bridge",
            Effect::Moisture => "moisture",
            Effect::Drag => "air_drag",
            Effect::Gain => "outside:mass_uptake",
            Effect::Oscillation => "outside:thermal_oscillation",
            Effect::LateSlump => "outside:late_slump",
        }
    }
}

/// A draining film, x' = −c·x^(1 + 1/n) from x = 1 after the turn, with a
/// rate multiplier `slow(t)` (cure): the drained fraction at each time.
fn film(t: &[f64], c: f64, slow: &dyn Fn(f64) -> f64) -> Vec<f64> {
    let n = 0.6;
    let mut x: f64 = 1.0;
    let mut tp = TURN_S;
    t.iter()
        .map(|&s| {
            if s > tp {
                let steps = ((s - tp) / 0.02).ceil() as usize;
                let h = (s - tp) / steps as f64;
                for k in 0..steps {
                    let tm = tp + (k as f64 + 0.5) * h;
                    x -= h * c * slow(tm) * x.max(0.0).powf(1.0 + 1.0 / n);
                }
                tp = s;
            }
            1.0 - x
        })
        .collect()
}

/// Kamal–Sourour cure, dα/dt = (k1 + k2·α^m)(1 − α)^p, from mixing (open
/// time before the turn): α at `s` s after the turn began.
fn cure(k1: f64, open_s: f64, s: f64) -> f64 {
    let (k2, m, p) = (3.0 * k1, 0.5, 1.5);
    let mut a: f64 = 0.0;
    let total = open_s + s.max(0.0);
    let steps = (total / 1.0).ceil().max(1.0) as usize;
    let h = total / steps as f64;
    for _ in 0..steps {
        a += h * (k1 + k2 * a.max(0.0).powf(m)) * (1.0 - a).max(0.0).powf(p);
    }
    a.min(1.0)
}

/// One recording's unit-size effect (g lost, on the time grid), before the
/// case's scale.
fn unit_effect(
    e: Effect,
    r: &RecSpec,
    t: &[f64],
    p: &BTreeMap<&str, f64>,
    rng: &mut Rand,
) -> Vec<f64> {
    let u = |s: f64| (s - TURN_S).max(0.0);
    match e {
        Effect::Creep => film(t, p["c"], &|_| 1.0),
        Effect::Aging => {
            let open = r.open_time_min * 60.0;
            let (k1, ag) = (p["k1"], 0.6);
            // viscosity (α_g/(α_g − α))², flow stops at the gel point
            film(t, p["c"], &|s| {
                let a = cure(k1, open, s);
                if a >= ag {
                    0.0
                } else {
                    ((ag - a) / ag).powi(2)
                }
            })
        }
        Effect::Drips => {
            // Poisson drips whose rate falls as the load does
            let mut lost: f64 = 0.0;
            let mut events: Vec<(f64, f64)> = Vec::new();
            let mut s = TURN_S + rng.between(0.0, 5.0);
            loop {
                let rate = p["rate"] * (-1.5 * lost).exp();
                s += -rng.unit().max(1e-12).ln() / rate;
                if s > T1 as f64 {
                    break;
                }
                let size = (0.3 * rng.gauss()).exp();
                lost += size * 0.1;
                events.push((s, size));
            }
            t.iter()
                .map(|&x| events.iter().filter(|(e, _)| x >= *e).map(|(_, d)| d).sum())
                .collect()
        }
        Effect::Wall => {
            if r.substrate != "galvanized_steel" {
                return vec![0.0; t.len()];
            }
            t.iter()
                .map(|&s| 1.0 - (-(u(s) / p["tau"]).powf(0.6)).exp())
                .collect()
        }
        Effect::Necking => {
            let (tc, w) = (p["tc"], 0.3);
            let f = |s: f64| 1.0 / (1.0 + (-(s - tc) / w).exp());
            let f0 = f(0.0);
            t.iter()
                .map(|&s| {
                    if s < 0.0 {
                        0.0
                    } else {
                        (f(s) - f0) / (1.0 - f0)
                    }
                })
                .collect()
        }
        Effect::Moisture => {
            let k = (r.rh - 0.35).max(0.0).powf(1.3);
            t.iter().map(|&s| k * (1.0 - (-u(s) / 1.5).exp())).collect()
        }
        Effect::Drag => vec![0.0; t.len()],
        Effect::Gain => t
            .iter()
            .map(|&s| {
                if s < 0.0 {
                    0.0
                } else {
                    -(1.0 - (-s / p["tau"]).exp())
                }
            })
            .collect(),
        Effect::Oscillation => t
            .iter()
            .map(|&s| (2.0 * std::f64::consts::PI * s / p["period"] + p["phase"]).sin())
            .collect(),
        Effect::LateSlump => t
            .iter()
            .map(|&s| {
                let z = ((s - p["onset"]) / 30.0).clamp(0.0, 1.0);
                z * z * (3.0 - 2.0 * z)
            })
            .collect(),
    }
}

fn effect_params(e: Effect, rng: &mut Rand) -> BTreeMap<&'static str, f64> {
    let mut p = BTreeMap::new();
    match e {
        Effect::Creep | Effect::Aging => {
            // drained share at 300 s between 0.5 and 0.9 (no cure): c by bisection
            let target = rng.between(0.5, 0.9);
            let t = [T1 as f64];
            let (mut lo, mut hi): (f64, f64) = (1e-6, 10.0);
            for _ in 0..80 {
                let mid = (lo * hi).sqrt();
                if film(&t, mid, &|_| 1.0)[0] < target {
                    lo = mid
                } else {
                    hi = mid
                }
            }
            p.insert("c", (lo * hi).sqrt());
            if e == Effect::Aging {
                // gel 60–200 s after the turn of a 5-min open time (a
                // 15-min recording is gelled before its turn)
                let gel_at = 300.0 + rng.between(60.0, 200.0);
                let (mut lo, mut hi): (f64, f64) = (1e-7, 1.0);
                for _ in 0..80 {
                    let mid = (lo * hi).sqrt();
                    if cure(mid, 0.0, gel_at) < 0.6 {
                        lo = mid
                    } else {
                        hi = mid
                    }
                }
                p.insert("k1", (lo * hi).sqrt());
            }
        }
        Effect::Drips => {
            p.insert("rate", rng.between(0.01, 0.03));
        }
        Effect::Wall => {
            p.insert("tau", rng.between(20.0, 120.0));
        }
        Effect::Necking => {
            p.insert("tc", rng.between(1.2, 2.5));
        }
        Effect::Gain => {
            p.insert("tau", rng.between(60.0, 200.0));
        }
        Effect::Oscillation => {
            p.insert("period", rng.between(40.0, 100.0));
            p.insert("phase", rng.between(0.0, std::f64::consts::TAU));
        }
        Effect::LateSlump => {
            p.insert("onset", rng.between(120.0, 200.0));
        }
        Effect::Moisture | Effect::Drag => {}
    }
    p
}

// ---------------------------------------------------------------- Δ*

/// Lower Cholesky factor of the nominal noise covariance on `t`.
fn noise_cholesky(t: &[f64]) -> Vec<Vec<f64>> {
    let n = t.len();
    let var_ar = AR_INNOV_G * AR_INNOV_G / (1.0 - AR_RHO * AR_RHO);
    let mut a = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..n {
            a[i][j] = var_ar * AR_RHO.powf((t[i] - t[j]).abs());
            if i == j {
                a[i][j] += WHITE_G * WHITE_G;
            }
        }
    }
    for j in 0..n {
        let d = (a[j][j] - a[j][..j].iter().map(|v| v * v).sum::<f64>()).sqrt();
        a[j][j] = d;
        let row_j = a[j][..j].to_vec();
        for row in a.iter_mut().skip(j + 1) {
            let s = row[j] - row[..j].iter().zip(&row_j).map(|(x, y)| x * y).sum::<f64>();
            row[j] = s / d;
        }
        a[j][(j + 1)..].iter_mut().for_each(|v| *v = 0.0);
    }
    a
}

fn forward(l: &[Vec<f64>], b: &[f64]) -> Vec<f64> {
    let n = b.len();
    let mut x = vec![0.0; n];
    for i in 0..n {
        let s: f64 = (0..i).map(|k| l[i][k] * x[k]).sum();
        x[i] = (b[i] - s) / l[i][i];
    }
    x
}

/// ‖P⊥ L⁻¹ e‖²: the effect's whitened energy left after level and drift.
fn energy(l: &[Vec<f64>], t: &[f64], e: &[f64]) -> f64 {
    let ew = forward(l, e);
    let cols = [forward(l, &vec![1.0; t.len()]), forward(l, t)];
    // Gram–Schmidt on the two nuisance columns
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let mut q: Vec<Vec<f64>> = Vec::new();
    for c in cols {
        let mut v = c.clone();
        for b in &q {
            let p = dot(&v, b);
            v.iter_mut().zip(b).for_each(|(x, y)| *x -= p * y);
        }
        let nv = dot(&v, &v).sqrt();
        v.iter_mut().for_each(|x| *x /= nv);
        q.push(v);
    }
    let mut r = ew;
    for b in &q {
        let p = dot(&r, b);
        r.iter_mut().zip(b).for_each(|(x, y)| *x -= p * y);
    }
    dot(&r, &r)
}

// ---------------------------------------------------------------- recordings

struct Instrument {
    heavy: bool,
}

fn record(rng: &mut Rand, inst: &Instrument, t: &[f64], loss_g: &dyn Fn(f64) -> f64) -> Vec<f64> {
    let tare = rng.between(-0.010, 0.010);
    let dose = DOSE_G * (1.0 + 0.03 * rng.gauss());
    let drift = rng.between(-0.002, 0.002) / 60.0;
    let offset = rng.between(-2.0, 2.0);
    let curve = if inst.heavy {
        rng.between(-0.003, 0.003)
    } else {
        0.0
    };
    let var_ar = AR_INNOV_G * AR_INNOV_G / (1.0 - AR_RHO * AR_RHO);
    let mut ar = var_ar.sqrt() * rng.gauss();
    let span = t[t.len() - 1] - t[0];
    t.iter()
        .enumerate()
        .map(|(k, &s)| {
            if k > 0 {
                let innov = if inst.heavy {
                    rng.student(3)
                } else {
                    rng.gauss()
                };
                ar = AR_RHO * ar + AR_INNOV_G * innov;
            }
            let white = if inst.heavy {
                rng.student(3)
            } else {
                rng.gauss()
            } * WHITE_G;
            let z = (s - t[0]) / span;
            let mut y = dose - loss_g(s - offset) * dose / DOSE_G
                + tare
                + drift * s
                + curve * 4.0 * z * (1.0 - z)
                + ar
                + white;
            if rng.unit() < 0.01 {
                y += rng.between(0.02, 0.08) * if rng.unit() < 0.5 { -1.0 } else { 1.0 };
            }
            (y * 1000.0).round() / 1000.0
        })
        .collect()
}

struct Case {
    class: &'static str,
    effects: Vec<Effect>,
    level: f64,
    heavy: bool,
}

fn recordings_for(effects: &[Effect]) -> Vec<RecSpec> {
    let base = |s| RecSpec {
        substrate: s,
        rh: 0.45,
        open_time_min: 10.0,
    };
    if effects.contains(&Effect::Aging) {
        // curing shows only across open times
        return [
            ("galvanized_steel", 5.0),
            ("galvanized_steel", 15.0),
            ("fiberboard_tape", 5.0),
            ("fiberboard_tape", 15.0),
        ]
        .iter()
        .map(|&(s, o)| RecSpec {
            open_time_min: o,
            ..base(s)
        })
        .collect();
    }
    if effects.contains(&Effect::Moisture) {
        return [0.3, 0.45, 0.6, 0.8]
            .iter()
            .enumerate()
            .map(|(k, &rh)| RecSpec {
                rh,
                ..base(if k % 2 == 0 {
                    "galvanized_steel"
                } else {
                    "fiberboard_tape"
                })
            })
            .collect();
    }
    vec![
        base("galvanized_steel"),
        base("galvanized_steel"),
        base("fiberboard_tape"),
        base("fiberboard_tape"),
    ]
}

fn write_case(dir: &Path, keys: &Path, id: &str, case: &Case, rng: &mut Rand, chol: &[Vec<f64>]) {
    let t = times();
    let recs = recordings_for(&case.effects);
    let cdir = dir.join(id);
    std::fs::create_dir_all(&cdir).expect("create the case folder");
    // each effect's unit curves, scaled to its Δ*
    let mut curves: Vec<Vec<Vec<f64>>> = Vec::new(); // effect → recording → curve
    let mut truths = Vec::new();
    let mut true_loss = Vec::new();
    for &e in &case.effects {
        let p = effect_params(e, rng);
        let unit: Vec<Vec<f64>> = recs
            .iter()
            .map(|r| unit_effect(e, r, &t, &p, rng))
            .collect();
        let en: f64 = unit.iter().map(|c| energy(chol, &t, c)).sum();
        let scale = if en > 0.0 && case.level > 0.0 {
            case.level / en.sqrt()
        } else {
            // no trace (drag): size as a typical effect
            0.05
        };
        let scaled: Vec<Vec<f64>> = unit
            .into_iter()
            .map(|c| c.into_iter().map(|v| v * scale).collect())
            .collect();
        let end_loss = scaled.iter().map(|c| c[c.len() - 1]).sum::<f64>() / recs.len() as f64;
        truths.push(json!({"name": e.truth(), "params": p, "scale_g": scale}));
        true_loss.push(end_loss);
        curves.push(scaled);
    }
    let inst = Instrument { heavy: case.heavy };
    let mut ids = Vec::new();
    for (i, r) in recs.iter().enumerate() {
        let loss = |s: f64| -> f64 {
            // the physical curve at a shifted time, by linear interpolation
            curves
                .iter()
                .map(|per| {
                    let c = &per[i];
                    let x = (s - T0 as f64).clamp(0.0, (c.len() - 1) as f64);
                    let k = (x.floor() as usize).min(c.len() - 2);
                    let f = x - k as f64;
                    c[k] * (1.0 - f) + c[k + 1] * f
                })
                .sum()
        };
        let y = record(rng, &inst, &t, &loss);
        let rid = format!("{id}-r{}", i + 1);
        let rec = json!({
            "format": "remora.recording/1",
            "id": rid,
            "scenario": {
                "kind": "drip_droop",
                "substrate": r.substrate,
                "paste_mass_g": DOSE_G,
                "plate_mm": [30, 30],
                "tilt_deg": 90,
                "tilt_duration_s": TURN_S,
                "hold_s": T1,
            },
            "conditions": {"temperature_c": 23.0, "relative_humidity": r.rh, "open_time_min": r.open_time_min},
            "channels": {"residual_mass_g": {"t_s": t, "values": y}},
        });
        std::fs::write(
            cdir.join(format!("{rid}.json")),
            serde_json::to_string(&rec).unwrap(),
        )
        .expect("write a recording");
        ids.push(rid);
    }
    let noise_floor =
        (WHITE_G * WHITE_G + AR_INNOV_G * AR_INNOV_G / (1.0 - AR_RHO * AR_RHO)).sqrt();
    let key = json!({
        "case": id,
        "class": case.class,
        "level": case.level,
        "heavy_tailed": case.heavy,
        "truth": truths,
        "loss_at_end_g": true_loss,
        "noise_floor_g": noise_floor,
        "recordings": ids,
    });
    std::fs::write(
        keys.join(format!("{id}.json")),
        serde_json::to_string_pretty(&key).unwrap(),
    )
    .expect("write a key");
}

fn suite(out: &Path, seed: u64, per_cell: usize) {
    let cases_dir = out.join("cases");
    let keys_dir = out.join("keys");
    std::fs::create_dir_all(&cases_dir).expect("create cases/");
    std::fs::create_dir_all(&keys_dir).expect("create keys/");
    let mut rng = Rand(seed ^ 0xA5A5_5A5A_1234_4321);
    let chol = noise_cholesky(&times());
    let mut cases: Vec<Case> = Vec::new();
    for k in 0..(2 * per_cell) {
        cases.push(Case {
            class: "null",
            effects: vec![],
            level: 0.0,
            heavy: k % 2 == 1,
        });
    }
    let library = [
        Effect::Creep,
        Effect::Aging,
        Effect::Drips,
        Effect::Wall,
        Effect::Necking,
        Effect::Moisture,
    ];
    for level in [3.0, 5.0, 8.0] {
        for e in library {
            for _ in 0..per_cell {
                cases.push(Case {
                    class: "single",
                    effects: vec![e],
                    level,
                    heavy: false,
                });
            }
        }
    }
    for _ in 0..per_cell {
        cases.push(Case {
            class: "drag",
            effects: vec![Effect::Drag],
            level: 0.0,
            heavy: false,
        });
    }
    for level in [5.0, 8.0] {
        for e in [Effect::Gain, Effect::Oscillation, Effect::LateSlump] {
            for _ in 0..per_cell {
                cases.push(Case {
                    class: "outside",
                    effects: vec![e],
                    level,
                    heavy: false,
                });
            }
        }
        for _ in 0..per_cell {
            cases.push(Case {
                class: "double",
                effects: vec![Effect::Creep, Effect::Drips],
                level,
                heavy: false,
            });
        }
    }
    // shuffle, so a case's number says nothing of what it holds
    for i in (1..cases.len()).rev() {
        let j = (rng.next() % (i as u64 + 1)) as usize;
        cases.swap(i, j);
    }
    for (k, c) in cases.iter().enumerate() {
        write_case(
            &cases_dir,
            &keys_dir,
            &format!("case-{:03}", k + 1),
            c,
            &mut rng,
            &chol,
        );
    }
    println!("{} cases in {}", cases.len(), out.display());
}

// ---------------------------------------------------------------- scoring

fn read_json(p: &Path) -> Option<Value> {
    serde_json::from_str(&std::fs::read_to_string(p).ok()?).ok()
}

struct Tally {
    n: usize,
    k: usize,
}

impl Tally {
    fn new() -> Tally {
        Tally { n: 0, k: 0 }
    }
    fn add(&mut self, ok: bool) {
        self.n += 1;
        self.k += ok as usize;
    }
    fn show(&self) -> String {
        if self.n == 0 {
            "–".into()
        } else {
            format!(
                "{}/{} = {:.0} %",
                self.k,
                self.n,
                100.0 * self.k as f64 / self.n as f64
            )
        }
    }
    fn json(&self) -> Value {
        json!({"k": self.k, "n": self.n, "rate": if self.n > 0 { self.k as f64 / self.n as f64 } else { f64::NAN }})
    }
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

fn score(suite: &Path, results: &Path, as_json: bool) -> i32 {
    let mut keys: Vec<PathBuf> = match std::fs::read_dir(suite.join("keys")) {
        Ok(d) => d.filter_map(|e| e.ok().map(|e| e.path())).collect(),
        Err(e) => {
            eprintln!("{}: {e}", suite.join("keys").display());
            return 2;
        }
    };
    keys.sort();
    let mut t: BTreeMap<&str, Tally> = BTreeMap::new();
    let names = [
        "false_alarm_null",
        "false_alarm_null_heavy",
        "drag_no_mismatch",
        "detect_L3",
        "detect_L5plus",
        "top1_L3",
        "top1_L5plus",
        "top1_or_confounded_L5plus",
        "mislabel_L5plus",
        "outside_unexplained",
        "outside_library_claimed",
        "double_both_named",
        "aic_false_alarm_null",
        "bic_false_alarm_null",
        "aic_top1_L5plus",
        "bic_top1_L5plus",
    ];
    for n in names {
        t.insert(n, Tally::new());
    }
    let mut recovery = Vec::new();
    let mut gap = Vec::new();
    let mut walls = Vec::new();
    let mut runs = Vec::new();
    let mut missing = 0;
    for kp in &keys {
        let Some(key) = read_json(kp) else { continue };
        let id = key["case"].as_str().unwrap_or_default().to_string();
        let Some(res) = read_json(&results.join(format!("{id}.json"))) else {
            missing += 1;
            continue;
        };
        let verdict = res["verdict"].as_str().unwrap_or("");
        let named: Vec<String> = res["missing_physics"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|p| p["name"].as_str().map(String::from))
                    .collect()
            })
            .unwrap_or_default();
        let conf: Vec<String> = res["confounded_with"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|p| p.as_str().map(String::from))
                    .collect()
            })
            .unwrap_or_default();
        let truth: Vec<String> = key["truth"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|p| p["name"].as_str().map(String::from))
                    .collect()
            })
            .unwrap_or_default();
        let level = key["level"].as_f64().unwrap_or(0.0);
        let class = key["class"].as_str().unwrap_or("");
        walls.push(res["wall_s"].as_f64().unwrap_or(f64::NAN));
        runs.push(res["dem_runs"].as_f64().unwrap_or(f64::NAN));
        let aic = res["baselines"]["aic_iid"].as_str().map(String::from);
        let bic = res["baselines"]["bic_iid"].as_str().map(String::from);
        let tl = |n: &'static str, ok: bool, t: &mut BTreeMap<&str, Tally>| {
            t.get_mut(n).unwrap().add(ok)
        };
        match class {
            "null" => {
                let alarm = verdict != "no_mismatch";
                if key["heavy_tailed"].as_bool().unwrap_or(false) {
                    tl("false_alarm_null_heavy", alarm, &mut t);
                } else {
                    tl("false_alarm_null", alarm, &mut t);
                }
                tl("aic_false_alarm_null", aic.is_some(), &mut t);
                tl("bic_false_alarm_null", bic.is_some(), &mut t);
            }
            "drag" => tl("drag_no_mismatch", verdict == "no_mismatch", &mut t),
            "single" => {
                let truth = &truth[0];
                let detected = verdict != "no_mismatch";
                let top1 = verdict == "identified" && named.first() == Some(truth);
                let covered = top1 || (verdict == "not_identifiable" && conf.contains(truth));
                if level >= 5.0 {
                    tl("detect_L5plus", detected, &mut t);
                    tl("top1_L5plus", top1, &mut t);
                    tl("top1_or_confounded_L5plus", covered, &mut t);
                    tl(
                        "mislabel_L5plus",
                        verdict == "identified" && !named.contains(truth),
                        &mut t,
                    );
                    tl("aic_top1_L5plus", aic.as_ref() == Some(truth), &mut t);
                    tl("bic_top1_L5plus", bic.as_ref() == Some(truth), &mut t);
                    if top1 {
                        let est = res["missing_physics"][0]["parameters"]["loss_at_end_g"].as_f64();
                        let tru = key["loss_at_end_g"][0].as_f64();
                        if let (Some(e), Some(x)) = (est, tru) {
                            if e > 0.0 && x > 0.0 {
                                recovery.push((e / x).ln().abs());
                            }
                        }
                        let hb = res["fit_before"]["heldout_rmse"]
                            .as_f64()
                            .unwrap_or(f64::NAN);
                        let ha = res["fit_after"]["heldout_rmse"]
                            .as_f64()
                            .unwrap_or(f64::NAN);
                        let floor = key["noise_floor_g"].as_f64().unwrap_or(f64::NAN);
                        if hb > floor {
                            gap.push((hb - ha) / (hb - floor));
                        }
                    }
                } else {
                    tl("detect_L3", detected, &mut t);
                    tl("top1_L3", top1, &mut t);
                }
            }
            "outside" => {
                tl("outside_unexplained", verdict == "unexplained", &mut t);
                tl("outside_library_claimed", verdict == "identified", &mut t);
            }
            "double" => tl(
                "double_both_named",
                truth.iter().all(|x| named.contains(x)),
                &mut t,
            ),
            _ => {}
        }
    }
    let rec_med = median(recovery.clone());
    let gap_med = median(gap.clone());
    let wall_mean = walls.iter().sum::<f64>() / walls.len().max(1) as f64;
    let wall_max = walls.iter().copied().fold(0.0, f64::max);
    let runs_max = runs.iter().copied().fold(0.0, f64::max);
    if as_json {
        let mut o = serde_json::Map::new();
        for (k, v) in &t {
            o.insert(k.to_string(), v.json());
        }
        o.insert("median_abs_log_loss_error".into(), json!(rec_med));
        o.insert("median_heldout_gap_closed".into(), json!(gap_med));
        o.insert("wall_s_mean".into(), json!(wall_mean));
        o.insert("wall_s_max".into(), json!(wall_max));
        o.insert("dem_runs_max".into(), json!(runs_max));
        o.insert("missing_results".into(), json!(missing));
        println!(
            "{}",
            serde_json::to_string_pretty(&Value::Object(o)).unwrap()
        );
    } else {
        println!("| metric | result |");
        println!("|---|---|");
        for (k, v) in &t {
            println!("| {k} | {} |", v.show());
        }
        let f = |x: Option<f64>| x.map_or("–".into(), |v| format!("{v:.3}"));
        println!(
            "| median abs ln(loss_at_end est/true), top-1 at L≥5 | {} ({} cases) |",
            f(rec_med),
            recovery.len()
        );
        println!(
            "| median held-out gap to the noise floor closed, top-1 at L≥5 | {} ({} cases) |",
            f(gap_med),
            gap.len()
        );
        println!("| wall time per diagnosis, mean / max | {wall_mean:.1} s / {wall_max:.1} s |");
        println!(
            "| DEM runs per diagnosis, max (base runs shared across a suite) | {runs_max:.0} |"
        );
        if missing > 0 {
            println!("| cases without a result | {missing} |");
        }
    }
    0
}

// ---------------------------------------------------------------- main

fn usage() -> i32 {
    eprintln!("usage: remora-synth suite --out DIR [--seed S] [--per-cell K]\n       remora-synth score --suite DIR --results DIR [--json]");
    2
}

fn main() {
    // A closed pipe (`remora-synth score ... | head`) ends the scorer quietly,
    // as it does other Unix tools, instead of a panic in `println!`.
    #[cfg(unix)]
    // SAFETY: resetting a signal's disposition before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let args: Vec<String> = std::env::args().skip(1).collect();
    let get = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let code = match args.first().map(String::as_str) {
        Some("suite") => match get("--out") {
            Some(out) => {
                let seed = get("--seed").and_then(|s| s.parse().ok()).unwrap_or(1);
                let per = get("--per-cell").and_then(|s| s.parse().ok()).unwrap_or(2);
                suite(Path::new(&out), seed, per);
                0
            }
            None => usage(),
        },
        Some("score") => match (get("--suite"), get("--results")) {
            (Some(s), Some(r)) => score(
                Path::new(&s),
                Path::new(&r),
                args.iter().any(|a| a == "--json"),
            ),
            _ => usage(),
        },
        _ => usage(),
    };
    std::process::exit(code);
}
