//! A diagnosis's inputs from recordings: the DEM runs it needs (one base run
//! per distinct scenario, with the base model's keys on top, and one per base
//! JKR energy at a quarter of it, its sensitivity), planned first, and, once
//! they ran wherever they run (side by side in `remora diagnose`, as a
//! job's runs in the service), each recording's readings with the base
//! model's curve on its times and the sensitivities. Pure: no runs here.

use super::library::Meta;
use super::model::{augmented_model, AugmentedModel, PHYSICS_KEYS};
use super::{Diagnosis, Theta, TraceInput};
use crate::calib::compare::{interpolate, simulated_channel};
use crate::calib::params;
use crate::calib::recordings::Recording;
use crate::dem::scenarios::{ScenarioSpec, SimResult};
use crate::doe::compare::median;
use serde_json::Value;

/// Why the inputs cannot be built: `field` is the request key at fault
/// (`budget_runs`, `model`, `recordings`), `message` says what and names
/// the recording.
#[derive(Debug, Clone)]
pub struct InputError {
    pub field: &'static str,
    pub message: String,
}

impl std::fmt::Display for InputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

fn err(field: &'static str, message: String) -> InputError {
    InputError { field, message }
}

/// The key a DEM run is known by (its spec, canonical).
pub fn canonical(spec: &ScenarioSpec) -> String {
    serde_json::to_string(spec).unwrap_or_default()
}

/// A recording's scenario with the model's keys on top.
fn with_model(
    rec: &Recording,
    model: Option<&(String, Value)>,
) -> Result<(Value, ScenarioSpec), InputError> {
    let mut v = rec.scenario.clone();
    if let Some((name, Value::Object(m))) = model {
        let obj = v.as_object_mut().ok_or_else(|| {
            err(
                "recordings",
                format!("recording {}: scenario is not an object", rec.id),
            )
        })?;
        for (k, x) in m {
            obj.insert(k.clone(), x.clone());
        }
        let spec = ScenarioSpec::from_value(v.clone())
            .map_err(|e| err("model", format!("{name}: on recording {}: {e}", rec.id)))?;
        return Ok((v, spec));
    }
    let spec = rec.spec();
    Ok((v, spec))
}

/// The recording's test geometry without its substrate (the amplitude a
/// cohesive effect shares across substrates).
fn group_label(spec: &Value) -> String {
    let num = |k: &str| spec.get(k).and_then(|v| v.as_f64());
    let kind = spec.get("kind").and_then(|v| v.as_str()).unwrap_or("?");
    let mut s = kind.to_string();
    if let Some(m) = num("paste_mass_g") {
        s += &format!(" {m} g");
    }
    if let Some(t) = num("tilt_deg") {
        s += &format!(" {t}°");
    }
    if let Some(p) = spec.get("plate_mm").and_then(|v| v.as_array()) {
        let d: Vec<String> = p
            .iter()
            .filter_map(|x| x.as_f64())
            .map(|x| x.to_string())
            .collect();
        s += &format!(" {} mm", d.join("×"));
    }
    s
}

/// The JKR energies of the base model a scenario uses: paste–paste and
/// paste–its substrate (name, value).
fn adhesion_of(spec_value: &Value) -> Vec<(String, f64)> {
    use crate::dem::materials::PASTE;
    let mut out = Vec::new();
    let mut names = vec![format!("pair.{PASTE}/{PASTE}.jkr_surface_energy_j_m2")];
    if let Some(s) = spec_value.get("substrate").and_then(|v| v.as_str()) {
        names.push(format!("pair.{PASTE}/{s}.jkr_surface_energy_j_m2"));
    }
    for n in names {
        if let Some(v) = params::get_number(spec_value, &n) {
            out.push((n, v));
        }
    }
    out
}

/// A scenario with one JKR energy at a quarter of its value.
fn quartered(v: &Value, name: &str, value: f64, id: &str) -> Result<ScenarioSpec, InputError> {
    let mut pv = v.clone();
    params::set_number(&mut pv, name, value / 4.0)
        .map_err(|e| err("recordings", format!("recording {id}: {name}: {e}")))?;
    ScenarioSpec::from_value(pv).map_err(|e| {
        err(
            "recordings",
            format!("recording {id}: {name} at a quarter: {e}"),
        )
    })
}

/// How many of `scenarios` (JSON, spec) differ as specs.
fn distinct_count(scenarios: &[(Value, ScenarioSpec)]) -> usize {
    let mut keys: Vec<String> = scenarios.iter().map(|p| canonical(&p.1)).collect();
    keys.sort();
    keys.dedup();
    keys.len()
}

/// The runs a diagnosis needs, planned from its recordings before any runs.
pub struct Plan {
    /// Per recording: its scenario (the model's keys on top) as JSON and as a spec.
    scenarios: Vec<(Value, ScenarioSpec)>,
    with_sens: bool,
    /// Every run, each distinct spec once: (spec, label).
    pub runs: Vec<(ScenarioSpec, String)>,
    /// Said when the budget leaves out the sensitivity runs.
    pub note: Option<String>,
}

/// Plans the DEM runs of a diagnosis of `recs`: checks each is a turn test
/// with a mass series long enough, puts `model`'s keys (its name, its JSON
/// object) on each scenario, and asks for one base run per distinct
/// scenario, plus one per base JKR energy at a quarter of it when `budget`
/// allows three runs per scenario.
pub fn plan(
    recs: &[Recording],
    model: Option<&(String, Value)>,
    budget: usize,
) -> Result<Plan, InputError> {
    let mut scenarios = Vec::new();
    for r in recs {
        let kind = r.kind();
        if kind != "drip_droop" && kind != "rib_drop" {
            return Err(err("recordings", format!(
                "recording {}: scenario.kind is `{kind}`; diagnose reads turn tests (drip_droop, rib_drop)",
                r.id
            )));
        }
        let ch = r.channels.get("residual_mass_g").ok_or_else(|| {
            err(
                "recordings",
                format!(
                "recording {}: channels.residual_mass_g: missing (diagnose needs the mass series)",
                r.id
            ),
            )
        })?;
        if ch.x.len() < 20 {
            return Err(err(
                "recordings",
                format!(
                    "recording {}: channels.residual_mass_g: {} readings are too few (20 or more)",
                    r.id,
                    ch.x.len()
                ),
            ));
        }
        scenarios.push(with_model(r, model)?);
    }
    let distinct = distinct_count(&scenarios);
    if budget < distinct {
        return Err(err(
            "budget_runs",
            format!("{budget}: the {distinct} distinct scenarios need one base run each"),
        ));
    }
    let with_sens = budget >= distinct * 3;
    let note = (!with_sens).then(|| {
        format!("{budget}: leaves no runs for the adhesion's sensitivity; the base model is not recalibrated")
    });
    let mut runs: Vec<(ScenarioSpec, String)> = Vec::new();
    let mut keys: Vec<String> = Vec::new();
    let mut ask = |spec: ScenarioSpec, label: String| {
        let key = canonical(&spec);
        if !keys.contains(&key) {
            keys.push(key);
            runs.push((spec, label));
        }
    };
    for (r, (v, spec)) in recs.iter().zip(&scenarios) {
        ask(spec.clone(), format!("base for {}", r.id));
        if with_sens {
            for (name, value) in adhesion_of(v) {
                ask(
                    quartered(v, &name, value, &r.id)?,
                    format!("{name} / 4 for {}", r.id),
                );
            }
        }
    }
    Ok(Plan {
        scenarios,
        with_sens,
        runs,
        note,
    })
}

impl Plan {
    /// Per recording: its scenario (the model's keys on top) as JSON and as
    /// a spec.
    pub fn scenarios(&self) -> &[(Value, ScenarioSpec)] {
        &self.scenarios
    }

    /// How many of the recordings' scenarios differ (one base run each).
    pub fn distinct_scenarios(&self) -> usize {
        distinct_count(&self.scenarios)
    }

    /// The scenario a diagnosis's saved model is built on: the first
    /// recording's, with the base model's keys on top. Refused (field
    /// `model`) when the recordings differ in a key of the model
    /// ([`PHYSICS_KEYS`]): the saved model would be one of them.
    pub fn model_scenario(&self, recs: &[Recording]) -> Result<&Value, InputError> {
        let first = &self.scenarios[0].0;
        for (r, (v, _)) in recs.iter().zip(&self.scenarios).skip(1) {
            if let Some(k) = PHYSICS_KEYS.iter().find(|k| v.get(**k) != first.get(**k)) {
                return Err(err(
                    "model",
                    format!(
                        "recordings {} and {} differ in `{k}`: one model cannot be saved for both (give --model)",
                        recs[0].id, r.id
                    ),
                ));
            }
        }
        Ok(first)
    }
}

/// The model diagnosis `d` of `recs` leaves ([`augmented_model`]): the
/// recalibrated base model as scenario keys (the `model` file's keys kept).
pub fn saved_model(
    recs: &[Recording],
    plan: &Plan,
    model: Option<&(String, Value)>,
    d: &Diagnosis,
) -> Result<AugmentedModel, InputError> {
    let scenario = plan.model_scenario(recs)?;
    let user_keys: Vec<String> = match model {
        Some((_, Value::Object(m))) => m.keys().cloned().collect(),
        _ => Vec::new(),
    };
    let found: Vec<String> = d.missing_physics.iter().map(|p| p.name.clone()).collect();
    augmented_model(
        scenario,
        &user_keys,
        &d.calibrated_parameters,
        &found,
        d.dem_refit.as_ref(),
    )
    .map_err(|e| err("model", e))
}

/// The widest spacing of readings the diagnosis takes as they are, s.
/// Denser readings (a load cell logged at 10 Hz) are taken as their means
/// over bins of this width, aligned on the turn's start: a 1 Hz record of a
/// 300 s hold is what the noise model, the scan's windows and the held-out
/// test's blocks are made for, and the drip detector's search (a step at
/// every reading) grows with the square of the readings.
pub const BIN_S: f64 = 1.0;

/// A reading further than this many robust SDs of the readings' own
/// scatter from its bin's median is left out of the bin's mean (a
/// handling spike in one reading, which the mean would spread over the
/// bin, below what the spike test sees).
const BIN_SPIKE_SD: f64 = 6.0;

/// The readings `(x, y)` (times ascending) as the diagnosis takes them: as
/// they are when their median spacing is at least three quarters of
/// [`BIN_S`]; else the mean time and mean value of the readings in each bin
/// `[k BIN_S, (k + 1) BIN_S)`, a bin's readings further than
/// [`BIN_SPIKE_SD`] robust SDs from its median left out first (the SD from
/// the median absolute first difference, which the slow noise and the
/// drips hardly touch; none left out when that would leave less than half
/// the bin, as at a drip in its middle).
pub fn binned(x: &[f64], y: &[f64]) -> (Vec<f64>, Vec<f64>) {
    if x.len() < 3 {
        return (x.to_vec(), y.to_vec());
    }
    let gaps: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
    if median(&gaps) >= 0.75 * BIN_S {
        return (x.to_vec(), y.to_vec());
    }
    let d: Vec<f64> = y.windows(2).map(|w| w[1] - w[0]).collect();
    let m = median(&d);
    let dev: Vec<f64> = d.iter().map(|v| (v - m).abs()).collect();
    let sd = 1.4826 * median(&dev) / std::f64::consts::SQRT_2;
    let (mut bx, mut by) = (Vec::new(), Vec::new());
    let mut i = 0;
    while i < x.len() {
        let bin = (x[i] / BIN_S).floor();
        let mut j = i;
        while j < x.len() && (x[j] / BIN_S).floor() == bin {
            j += 1;
        }
        let mid = median(&y[i..j]);
        let mut keep: Vec<usize> = (i..j)
            .filter(|&k| sd <= 0.0 || (y[k] - mid).abs() <= BIN_SPIKE_SD * sd)
            .collect();
        if 2 * keep.len() < j - i {
            keep = (i..j).collect();
        }
        let n = keep.len() as f64;
        bx.push(keep.iter().map(|&k| x[k]).sum::<f64>() / n);
        by.push(keep.iter().map(|&k| y[k]).sum::<f64>() / n);
        i = j;
    }
    (bx, by)
}

/// The diagnosis's inputs once the plan's runs ran: `run` gives the result
/// of each of `plan.runs` by its spec.
pub fn assemble<'a>(
    recs: &[Recording],
    plan: &Plan,
    run: impl Fn(&ScenarioSpec) -> Option<&'a SimResult>,
) -> Result<(Vec<TraceInput>, Vec<Theta>), InputError> {
    let get = |spec: &ScenarioSpec, id: &str| {
        run(spec).ok_or_else(|| {
            err(
                "recordings",
                format!("recording {id}: its DEM run is missing"),
            )
        })
    };
    let mut theta: Vec<Theta> = Vec::new();
    let mut out = Vec::new();
    for (r, (v, spec)) in recs.iter().zip(&plan.scenarios) {
        let ch = &r.channels["residual_mass_g"];
        let sim = simulated_channel(get(spec, &r.id)?, "residual_mass_g")
            .map_err(|e| err("recordings", format!("recording {}: {e}", r.id)))?;
        let (t, y) = binned(&ch.x, &ch.values);
        let base_curve: Vec<f64> = t.iter().map(|&x| interpolate(&sim, x)).collect();
        let mut sens_cols: Vec<(usize, Vec<f64>)> = Vec::new();
        if plan.with_sens {
            for (name, value) in adhesion_of(v) {
                let k = match theta.iter().position(|th| th.name == name) {
                    Some(k) => k,
                    None => {
                        theta.push(Theta {
                            name: name.clone(),
                            value,
                            stepped_to: value / 4.0,
                        });
                        theta.len() - 1
                    }
                };
                let pspec = quartered(v, &name, value, &r.id)?;
                let psim = simulated_channel(get(&pspec, &r.id)?, "residual_mass_g")
                    .map_err(|e| err("recordings", format!("recording {}: {e}", r.id)))?;
                let col: Vec<f64> = t
                    .iter()
                    .zip(&base_curve)
                    .map(|(&x, b)| interpolate(&psim, x) - b)
                    .collect();
                sens_cols.push((k, col));
            }
        }
        let num = |k: &str| v.get(k).and_then(|x| x.as_f64());
        let pre: Vec<f64> = t
            .iter()
            .zip(&y)
            .filter(|(x, _)| **x <= 0.0)
            .map(|(_, y)| *y)
            .collect();
        let dosed = num("paste_mass_g")
            .or_else(|| {
                v.get("fill")
                    .and_then(|f| f.get("mass_g"))
                    .and_then(|x| x.as_f64())
            })
            .unwrap_or_else(|| pre.first().copied().unwrap_or(y[0]));
        let cond = |k: &str| r.conditions.get(k).and_then(|x| x.as_f64());
        out.push((
            TraceInput {
                meta: Meta {
                    id: r.id.clone(),
                    group: group_label(v),
                    substrate: v
                        .get("substrate")
                        .and_then(|x| x.as_str())
                        .unwrap_or("?")
                        .to_string(),
                    relative_humidity: cond("relative_humidity"),
                    open_time_min: cond("open_time_min"),
                    turn_s: num("tilt_duration_s").unwrap_or(1.0),
                    dosed_g: dosed,
                },
                recorded: ch.x.len(),
                t,
                y,
                base: base_curve,
                sensitivity: Vec::new(),
            },
            sens_cols,
        ));
    }
    // every recording gets a column per parameter (zeros where it does not act)
    let inputs = out
        .into_iter()
        .map(|(mut inp, cols)| {
            inp.sensitivity = (0..theta.len())
                .map(|k| {
                    cols.iter()
                        .find(|(j, _)| *j == k)
                        .map(|(_, c)| c.clone())
                        .unwrap_or_else(|| vec![0.0; inp.t.len()])
                })
                .collect();
            inp
        })
        .collect();
    Ok((inputs, theta))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Readings at 1 Hz (or sparser, or jittered about 1 Hz) are taken as
    /// they are, bit for bit.
    #[test]
    fn readings_a_second_apart_are_taken_as_they_are() {
        let x: Vec<f64> = (-30..=300).map(f64::from).collect();
        let y: Vec<f64> = x.iter().map(|t| 2.0 - 1e-4 * t + 0.003 * t.sin()).collect();
        assert_eq!(binned(&x, &y), (x.clone(), y.clone()));
        let jittered: Vec<f64> = x.iter().map(|t| t + 0.2 * (3.0 * t).sin()).collect();
        assert_eq!(binned(&jittered, &y).0, jittered);
        let sparse: Vec<f64> = (0..100).map(|k| 2.0 * f64::from(k)).collect();
        assert_eq!(binned(&sparse, &y[..100]).0, sparse);
    }

    /// Readings at 10 Hz become their 1 s means: a one-reading spike is left
    /// out of its bin, a drip keeps its size (in the middle of a bin too).
    #[test]
    fn readings_at_ten_hertz_are_taken_as_their_one_second_means() {
        let x: Vec<f64> = (-300..3000).map(|k| f64::from(k) / 10.0).collect();
        let mut rng = crate::rng::Rng::new(7);
        let mut noise = || (rng.uniform() - 0.5) * 0.006;
        let truth = |t: f64| 2.0 - if t >= 100.55 { 0.04 } else { 0.0 };
        let mut y: Vec<f64> = x.iter().map(|&t| truth(t) + noise()).collect();
        let spike = x.iter().position(|&t| (t - 50.3).abs() < 1e-9).unwrap();
        y[spike] += 0.08;
        let (bx, by) = binned(&x, &y);
        assert_eq!(bx.len(), 330);
        // bins aligned on the turn's start: [-30, -29), ..., [0, 1), ...
        let at = |t: f64| bx.iter().position(|&b| (b - t).abs() < 0.5).unwrap();
        assert!((bx[at(0.45)] - 0.45).abs() < 1e-9);
        // the spike is not in its bin's mean
        assert!((by[at(50.45)] - 2.0).abs() < 0.003, "{}", by[at(50.45)]);
        // the drip: its own bin [100, 101) takes the side most of its readings
        // are on, the next is 40 mg lower and so is the rest
        assert!((by[at(99.45)] - 2.0).abs() < 0.003);
        assert!((by[at(101.45)] - 1.96).abs() < 0.003);
        let mean_after: f64 = (102..300).map(|k| by[at(f64::from(k) + 0.45)]).sum::<f64>() / 198.0;
        assert!((mean_after - 1.96).abs() < 0.001, "{mean_after}");
    }
}
