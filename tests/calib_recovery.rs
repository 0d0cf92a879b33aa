//! Calibration recovers what it was hidden: recordings made by the engine at
//! a surface energy the fit is not told, read through a load-cell model
//! written here (apart from `calib`: tare, drift, white and AR(1) noise,
//! quantisation), calibrated back with 90 % intervals.
//!
//! The scenario is the JKR sphere pair (a run takes a tenth of a second), so
//! ten seeds, two noise levels and an uninformed parameter fit in the test
//! command's minutes.

use remora::calib::calibrate::{default_budget, Calibration, FreeParam, Report};
use remora::calib::params;
use remora::calib::recordings::Recording;
use remora::dem::scenarios::{ScenarioSpec, SimResult};
use remora::dem::world::RunControl;
use remora::rng::Rng;
use serde_json::{json, Value};
use std::collections::HashMap;
use std::sync::Mutex;

const GAMMA: &str = "pair.polymer/polymer.jkr_surface_energy_j_m2";
const TRUTH: f64 = 3.0;

/// A load cell: what the instrument adds to the force it is given.
struct LoadCell {
    tare_n: f64,
    drift_n_per_mm: f64,
    white_n: f64,
    ar_n: f64,
    ar_rho: f64,
    resolution_n: f64,
}

impl LoadCell {
    fn read(&self, x_mm: &[f64], force: &[f64], rng: &mut Rng) -> Vec<f64> {
        let normal = |rng: &mut Rng| {
            (-2.0 * rng.uniform().max(1e-300).ln()).sqrt()
                * (std::f64::consts::TAU * rng.uniform()).cos()
        };
        let mut u = self.ar_n * normal(rng);
        x_mm.iter()
            .zip(force)
            .map(|(x, f)| {
                u = self.ar_rho * u
                    + (1.0 - self.ar_rho * self.ar_rho).sqrt() * self.ar_n * normal(rng);
                let v = f + self.tare_n + self.drift_n_per_mm * x + u + self.white_n * normal(rng);
                (v / self.resolution_n).round() * self.resolution_n
            })
            .collect()
    }
}

fn scenario() -> Value {
    json!({"kind": "pulloff", "geometry": "sphere_pair"})
}

/// Runs are deterministic here: one cache for every calibration of the file.
fn run_cached(spec: &ScenarioSpec) -> SimResult {
    static CACHE: Mutex<Option<HashMap<String, SimResult>>> = Mutex::new(None);
    let key = serde_json::to_string(spec).unwrap();
    if let Some(r) = CACHE
        .lock()
        .unwrap()
        .get_or_insert_with(HashMap::new)
        .get(&key)
    {
        return r.clone();
    }
    let r = spec.run(1, &mut RunControl::default()).unwrap();
    CACHE
        .lock()
        .unwrap()
        .as_mut()
        .unwrap()
        .insert(key, r.clone());
    r
}

/// The pull of the engine's own run at the hidden γ, read by the load cell
/// on 150 points of its displacement.
fn recording(seed: u64, cell: &LoadCell) -> Recording {
    let mut s = scenario();
    params::set_number(&mut s, GAMMA, TRUTH).unwrap();
    let res = run_cached(&ScenarioSpec::from_value(s).unwrap());
    let x: Vec<f64> = res.series["separation_m"]
        .values
        .iter()
        .map(|m| m * 1e3)
        .collect();
    let f = &res.series["force_n"].values;
    let k0 = x
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map(|(i, _)| i)
        .unwrap();
    let (xa, xb) = (x[k0], x[x.len() - 1]);
    let xs: Vec<f64> = (0..150)
        .map(|i| xa + (xb - xa) * (i as f64 + 0.5) / 150.0)
        .collect();
    let fs: Vec<f64> = xs
        .iter()
        .map(|&v| {
            let j = (k0..x.len() - 1)
                .find(|&j| x[j + 1] >= v)
                .unwrap_or(x.len() - 2);
            let t = ((v - x[j]) / (x[j + 1] - x[j])).clamp(0.0, 1.0);
            f[j] + t * (f[j + 1] - f[j])
        })
        .collect();
    let mut rng = Rng::new(seed);
    let values = cell.read(&xs, &fs, &mut rng);
    Recording::from_value(&json!({
        "format": "remora.recording/1",
        "id": format!("pull-{seed}"),
        "scenario": scenario(),
        "channels": {"force_n": {"displacement_mm": xs, "values": values}}
    }))
    .unwrap()
}

fn calibrate(recs: Vec<Recording>, free: &[&str], seed: u64) -> Report {
    let free: Vec<FreeParam> = free.iter().map(|f| FreeParam::parse(f).unwrap()).collect();
    let budget = default_budget(free.len(), 1);
    let mut c = Calibration::new(free, recs, budget, seed).unwrap();
    loop {
        let asks = c.ask();
        if asks.is_empty() {
            break;
        }
        for a in asks {
            let r = run_cached(&a.spec);
            c.tell(a.point, a.group, Ok(&r)).unwrap();
        }
    }
    c.report().unwrap()
}

fn cell(scale: f64) -> LoadCell {
    // the pull-off force is about 11 mN at γ = 3
    LoadCell {
        tare_n: 4e-4,
        drift_n_per_mm: 0.02,
        white_n: 2e-4 * scale,
        ar_n: 3e-4 * scale,
        ar_rho: 0.7,
        resolution_n: 1e-5,
    }
}

#[test]
fn hidden_surface_energy_is_recovered_inside_its_interval_and_intervals_widen_with_noise() {
    let free = [&format!("{GAMMA}=1:12")[..]];
    let mut inside = 0;
    let mut log_width = [0.0, 0.0];
    let mut runs = 0;
    for seed in 1..=10u64 {
        for (k, scale) in [1.0, 4.0].into_iter().enumerate() {
            let r = calibrate(vec![recording(seed, &cell(scale))], &free, seed);
            let p = &r.parameters[0];
            if k == 0 {
                if p.interval90[0] <= TRUTH && TRUTH <= p.interval90[1] {
                    inside += 1;
                }
                runs += r.dem_runs;
            }
            assert!(p.informed, "seed {seed}: {p:?}");
            log_width[k] += (p.interval90[1] / p.interval90[0]).ln();
        }
    }
    assert!(
        inside >= 9,
        "the hidden γ inside the 90 % interval in {inside} of 10"
    );
    assert!(
        log_width[1] > 1.5 * log_width[0],
        "4 × the noise: mean log-widths {log_width:?}"
    );
    assert!(runs <= 10 * default_budget(1, 1), "{runs} runs");
}

#[test]
fn a_parameter_the_recording_does_not_inform_keeps_its_prior_width() {
    // the sphere pair is paste on paste: the paste-steel energy does not act
    let free = [
        &format!("{GAMMA}=1:12")[..],
        "pair.polymer/galvanized_steel.jkr_surface_energy_j_m2=1:12",
    ];
    let r = calibrate(vec![recording(3, &cell(1.0))], &free, 3);
    let (g, s) = (&r.parameters[0], &r.parameters[1]);
    assert!(
        g.informed && g.interval90[0] <= TRUTH && TRUTH <= g.interval90[1],
        "{g:?}"
    );
    assert!(!s.informed, "{s:?}");
    assert!(s.interval90[1] / s.interval90[0] > 8.0, "{s:?}");
}
