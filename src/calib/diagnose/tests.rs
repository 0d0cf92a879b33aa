//! Small cases of each verdict, on recordings made here with forms unlike
//! the library's (a shear-thinning film, Poisson drips, a late slump), with a
//! load cell's noise: AR(1) + white, drift, tare, dosing error, spikes,
//! 1 mg rounding.

use super::library::Meta;
use super::*;
use crate::rng::Rng;

fn normal(rng: &mut Rng) -> f64 {
    let (u1, u2) = (rng.uniform().max(1e-300), rng.uniform());
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

#[derive(Clone, Copy)]
enum Effect {
    None,
    /// A shear-thinning film draining: dm/dt = −c·m^(1 + 1/n), n = 0.6.
    Film(f64),
    /// Poisson drips of 30–60 mg at this rate per s.
    Drips(f64),
    /// Extra loss during the turn (g).
    Turn(f64),
    /// A late slump (g): the paste starts to flow 150 s after the turn and
    /// stops 30 s later; not in the library (its candidates start at the turn).
    Slump(f64),
    /// A loss in the turn that grows with the humidity above 40 % as a power
    /// 1.5 (g at RH 0.8), smooth in time (a logistic): not the library's
    /// threshold-linear, exponential form.
    Humid(f64),
}

fn physical(effect: Effect, t: &[f64], rh: f64, rng: &mut Rng) -> Vec<f64> {
    let m0 = 2.0;
    match effect {
        Effect::None => vec![m0; t.len()],
        Effect::Film(loss) => {
            // a mobile layer X = loss/0.8 drains, dx/dt = −c·x^(1 + 1/n)
            // (n = 0.6); c is set so the loss at 300 s is `loss`
            let n = 0.6;
            let x0 = loss / 0.8;
            let run = |c: f64| -> Vec<f64> {
                let mut x = x0;
                let mut out = Vec::new();
                let mut tp = 1.0;
                for &s in t {
                    if s > tp {
                        let steps = ((s - tp) / 0.05).ceil() as usize;
                        let h = (s - tp) / steps as f64;
                        for _ in 0..steps {
                            x -= h * c * x.max(0.0).powf(1.0 + 1.0 / n);
                        }
                        tp = s;
                    }
                    out.push(m0 - x0 + x);
                }
                out
            };
            let (mut lo, mut hi) = (0.0, 1e6);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if m0 - run(mid).last().unwrap() < loss {
                    lo = mid
                } else {
                    hi = mid
                }
            }
            run(0.5 * (lo + hi))
        }
        Effect::Drips(rate) => {
            let mut events = Vec::new();
            let mut s = 1.0;
            loop {
                s += -rng.uniform().max(1e-12).ln() / rate;
                if s > 300.0 {
                    break;
                }
                events.push((s, 0.03 + 0.03 * rng.uniform()));
            }
            t.iter()
                .map(|&x| {
                    m0 - events
                        .iter()
                        .filter(|(e, _)| x >= *e)
                        .map(|(_, d)| d)
                        .sum::<f64>()
                })
                .collect()
        }
        Effect::Turn(loss) => t
            .iter()
            .map(|&x| m0 - loss / (1.0 + (-(x - 1.8) / 0.25).exp()))
            .collect(),
        Effect::Humid(loss) => {
            let k = loss * ((rh - 0.4).max(0.0) / 0.4).powf(1.5);
            t.iter()
                .map(|&x| m0 - k / (1.0 + (-(x - 2.0) / 0.4).exp()))
                .collect()
        }
        Effect::Slump(a) => t
            .iter()
            .map(|&x| {
                let z = ((x - 150.0) / 30.0).clamp(0.0, 1.0);
                m0 - a * z * z * (3.0 - 2.0 * z)
            })
            .collect(),
    }
}

fn recording(effect: Effect, seed: u64, id: &str, substrate: &str) -> TraceInput {
    recording_at(effect, seed, id, substrate, 0.45)
}

/// A recording at relative humidity `rh`.
fn recording_at(effect: Effect, seed: u64, id: &str, substrate: &str, rh: f64) -> TraceInput {
    let mut rng = Rng::new(seed);
    let t: Vec<f64> = (-30..=300).map(|k| k as f64).collect();
    let m = physical(effect, &t, rh, &mut rng);
    let tare = 0.01 * (2.0 * rng.uniform() - 1.0);
    let dose = 1.0 + 0.03 * normal(&mut rng);
    let drift = (2.0 * rng.uniform() - 1.0) * 0.002 / 60.0;
    let mut ar = 0.0069 * normal(&mut rng);
    let y: Vec<f64> = t
        .iter()
        .zip(&m)
        .map(|(&x, &v)| {
            ar = 0.9 * ar + 0.003 * normal(&mut rng);
            let mut r = v * dose + tare + drift * x + ar + 0.005 * normal(&mut rng);
            if rng.uniform() < 0.01 {
                r += 0.05 * (2.0 * rng.uniform() - 1.0).signum();
            }
            (r * 1000.0).round() / 1000.0
        })
        .collect();
    TraceInput {
        meta: Meta {
            id: id.into(),
            group: "drip_droop 2 g 90°".into(),
            substrate: substrate.into(),
            relative_humidity: Some(rh),
            open_time_min: Some(10.0),
            turn_s: 1.0,
            dosed_g: 2.0,
        },
        base: vec![2.0; t.len()],
        sensitivity: Vec::new(),
        recorded: t.len(),
        t,
        y,
    }
}

/// `n` recordings on steel, then `m` on fibre-board.
fn case(effect: Effect, seed: u64, n: usize, m: usize) -> Vec<TraceInput> {
    (0..n + m)
        .map(|k| {
            let s = if k < n {
                "galvanized_steel"
            } else {
                "fiberboard_tape"
            };
            recording(effect, seed * 100 + k as u64, &format!("r{k}"), s)
        })
        .collect()
}

fn opts() -> Options {
    Options {
        bootstrap: 99,
        ..Options::default()
    }
}

#[test]
fn a_null_raises_no_alarm() {
    let d = diagnose(&case(Effect::None, 1, 3, 0), &opts()).unwrap();
    assert_eq!(d.verdict, "no_mismatch", "{:#?}", d.mismatch);
    assert!(d.mismatch.p_value >= 0.05);
    assert!(d.missing_physics.is_empty() && d.mismatch.where_.is_empty());
    assert_eq!(d.fit_after.rmse, d.fit_before.rmse);
}

#[test]
fn a_draining_film_is_named_viscous_creep_and_the_held_out_fit_improves() {
    // on both substrates: a loss that does not care about the wall is flow
    let d = diagnose(&case(Effect::Film(0.12), 2, 2, 2), &opts()).unwrap();
    assert_eq!(d.verdict, "identified", "{:#?}", d.candidates);
    assert_eq!(d.missing_physics[0].name, "viscous_creep");
    let loss = d.missing_physics[0].parameters["loss_at_end_g"];
    assert!((loss - 0.12).abs() < 0.04, "loss at the end {loss}");
    assert!(d.fit_after.rmse < d.fit_before.rmse);
    assert!(d.fit_after.heldout_rmse < d.fit_before.heldout_rmse);
    assert!(d.mismatch.p_value < 0.05 && !d.mismatch.where_.is_empty());
}

#[test]
fn on_one_substrate_creep_and_a_wall_effect_are_not_told_apart() {
    let d = diagnose(&case(Effect::Film(0.12), 2, 3, 0), &opts()).unwrap();
    assert_eq!(d.verdict, "not_identifiable", "{:#?}", d.candidates);
    assert!(d.confounded_with.iter().any(|c| c == "viscous_creep"));
    assert!(d.confounded_with.iter().any(|c| c == "wall_adhesion"));
    assert!(d
        .separating_experiment
        .as_deref()
        .unwrap()
        .starts_with("substrate"));
}

#[test]
fn drips_are_named_bond_rupture() {
    let d = diagnose(&case(Effect::Drips(0.02), 3, 3, 0), &opts()).unwrap();
    assert_eq!(d.verdict, "identified", "{:#?}", d.candidates);
    assert_eq!(d.missing_physics[0].name, "bond_rupture");
}

#[test]
fn a_loss_in_the_turn_is_located_but_its_two_causes_are_confounded() {
    let d = diagnose(&case(Effect::Turn(0.08), 4, 3, 0), &opts()).unwrap();
    assert_eq!(d.verdict, "not_identifiable", "{:#?}", d.candidates);
    let mut c = d.confounded_with.clone();
    c.sort();
    assert_eq!(c, ["liquid_bridge", "rolling_resistance"]);
    assert!(d.separating_experiment.is_some());
}

/// Four recordings, two per substrate, at 30, 45, 60 and 80 % humidity,
/// losing paste in the turn as the humidity says (none at 30 %, 0.08 g at
/// 80 %): named `moisture`, its threshold between the dry recordings and
/// the wet ones, and each recording predicted from the other three: the
/// driest is predicted to lose nothing (a threshold, not a slope about the
/// mean humidity, which would predict it a gain).
#[test]
fn a_loss_that_follows_the_humidity_is_named_moisture() {
    let rh = [0.3, 0.45, 0.6, 0.8];
    let inputs: Vec<TraceInput> = rh
        .iter()
        .enumerate()
        .map(|(k, &h)| {
            let s = if k % 2 == 0 {
                "galvanized_steel"
            } else {
                "fiberboard_tape"
            };
            recording_at(Effect::Humid(0.08), 700 + k as u64, &format!("r{k}"), s, h)
        })
        .collect();
    let d = diagnose(&inputs, &opts()).unwrap();
    assert_eq!(d.verdict, "identified", "{:#?}", d.candidates);
    let m = &d.missing_physics[0];
    assert_eq!(m.name, "moisture");
    let rh0 = m.parameters["rh_threshold"];
    assert!((0.25..0.6).contains(&rh0), "threshold {rh0}");
    assert!(d.fit_after.heldout_rmse < d.fit_before.heldout_rmse);
    // the driest recording is below the threshold: the fit takes nothing off it
    let meta: Vec<Meta> = inputs.iter().map(|i| i.meta.clone()).collect();
    let c = library::Cand::Moisture.curve(&[1.0, rh0], &meta[0], &inputs[0].t);
    assert!(c.iter().all(|v| *v == 0.0));
}

#[test]
fn a_late_slump_is_unexplained() {
    let d = diagnose(&case(Effect::Slump(0.15), 5, 3, 0), &opts()).unwrap();
    assert_eq!(d.verdict, "unexplained", "{:#?}", d.candidates);
    assert!(d.missing_physics.is_empty());
    assert!(d.generic_correction.is_some());
    assert!(d.fit_after.rmse < d.fit_before.rmse);
}

#[test]
fn a_diagnosis_reports_its_draws_and_stops_between_them_when_cancelled() {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    let inputs = case(Effect::Film(0.12), 2, 2, 2);
    let opts = Options {
        bootstrap: 19,
        ..Options::default()
    };
    let plain = diagnose(&inputs, &opts).unwrap();
    // followed: every draw reported once, up to the total, the same diagnosis
    let (seen, last) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let report = |done: usize, total: usize| {
        assert_eq!(total, 19);
        assert!((1..=total).contains(&done));
        seen.fetch_add(1, Ordering::Relaxed);
        last.fetch_max(done, Ordering::Relaxed);
    };
    let ctl = Control {
        cancel: None,
        progress: Some(&report),
    };
    let followed = diagnose_with(&inputs, &opts, &ctl).unwrap();
    assert_eq!((seen.into_inner(), last.into_inner()), (19, 19));
    assert_eq!(
        serde_json::to_value(&followed).unwrap(),
        serde_json::to_value(&plain).unwrap()
    );
    // cancelled before it starts: no draw runs
    let stop = AtomicBool::new(true);
    let drawn = AtomicUsize::new(0);
    let count = |_: usize, _: usize| {
        drawn.fetch_add(1, Ordering::Relaxed);
    };
    let ctl = Control {
        cancel: Some(&stop),
        progress: Some(&count),
    };
    assert_eq!(
        diagnose_with(&inputs, &opts, &ctl).unwrap_err(),
        DiagnoseError::Cancelled
    );
    assert_eq!(drawn.load(Ordering::Relaxed), 0);
    // cancelled after the fifth draw: the draws still to start do not run
    let stop = AtomicBool::new(false);
    let drawn = AtomicUsize::new(0);
    let cancel_at_5 = |_: usize, _: usize| {
        if drawn.fetch_add(1, Ordering::Relaxed) + 1 == 5 {
            stop.store(true, Ordering::Relaxed);
        }
    };
    let ctl = Control {
        cancel: Some(&stop),
        progress: Some(&cancel_at_5),
    };
    assert_eq!(
        diagnose_with(&inputs, &opts, &ctl).unwrap_err(),
        DiagnoseError::Cancelled
    );
    // the draws already under way on other threads may finish
    let n = drawn.load(Ordering::Relaxed);
    assert!(
        (5..5 + rayon::current_num_threads()).contains(&n),
        "{n} draws"
    );
}

/// The DEM refit's scoring on a stand-in for the creep's runs: a loss
/// 1.2·(1 − e^(−u/(2000 τ))) g after the turn, two replicates 3 % apart.
mod dem_refit {
    use super::super::refit::{conclude, grid, refined, speedup, Replicates, MAX_SIM_HOLD_S};
    use super::*;

    const DT: f64 = 1e-5;

    fn loss(u: f64, tau: f64) -> f64 {
        1.2 * (1.0 - (-u.max(0.0) / (2000.0 * tau)).exp())
    }

    /// Recordings whose paste creeps off with `tau` (none: the base holds).
    fn recordings(tau: Option<f64>) -> Vec<TraceInput> {
        (0..3)
            .map(|k| {
                let mut r = recording(Effect::None, 700 + k, &format!("c{k}"), "galvanized_steel");
                if let Some(tau) = tau {
                    for (y, &t) in r.y.iter_mut().zip(&r.t) {
                        *y -= loss(t - 1.0, tau);
                    }
                }
                r
            })
            .collect()
    }

    fn runs(inputs: &[TraceInput], taus: &[f64]) -> Vec<(f64, Replicates)> {
        taus.iter()
            .map(|&tau| {
                let per = inputs
                    .iter()
                    .map(|inp| {
                        (0..2)
                            .map(|k| {
                                let f = 1.0 + 0.03 * (k as f64 - 0.5);
                                inp.t
                                    .iter()
                                    .map(|&t| 2.0 - f * loss(t - 1.0, tau))
                                    .collect()
                            })
                            .collect()
                    })
                    .collect();
                (tau, per)
            })
            .collect()
    }

    #[test]
    fn the_grid_starts_where_a_run_fills_its_longest_simulated_hold() {
        let g = grid(DT, 300.0);
        assert_eq!(g.len(), super::super::refit::GRID);
        assert!((300.0 / speedup(g[0], DT, 1.0) - MAX_SIM_HOLD_S).abs() < 1e-9);
        assert!(g.windows(2).all(|w| (w[1] / w[0] - 2.0).abs() < 1e-12));
        // the speedup keeps tau / k at ten steps, and is never below 1
        assert!((g[3] / speedup(g[3], DT, 1.0) - 10.0 * DT).abs() < 1e-15);
        assert_eq!(speedup(5.0 * DT, DT, 1.0), 1.0);
    }

    #[test]
    fn a_creeping_paste_gives_its_relaxation_time_back_and_the_fit_improves() {
        let truth = 0.02;
        let inputs = recordings(Some(truth));
        let taus = grid(DT, 300.0);
        let mut all = runs(&inputs, &taus);
        let first = conclude(&inputs, vec!["viscous_creep".into()], &all, None, DT, 0).unwrap();
        let best = first.parameters["relaxation_time_s"];
        all.extend(runs(&inputs, &refined(best)));
        // the check: the mean of the replicates at the grid's best
        let check = all
            .iter()
            .find(|r| r.0 == best)
            .unwrap()
            .1
            .iter()
            .map(|reps| {
                reps[0]
                    .iter()
                    .zip(&reps[1])
                    .map(|(a, b)| 0.5 * (a + b))
                    .collect()
            });
        let r = conclude(
            &inputs,
            vec!["viscous_creep".into()],
            &all,
            Some((best, check.collect())),
            DT,
            27,
        )
        .unwrap();
        let tau = r.parameters["relaxation_time_s"];
        assert!(
            tau / truth < 2f64.sqrt() && truth / tau < 2f64.sqrt(),
            "{r:#?}"
        );
        let [lo, hi] = r.interval90["relaxation_time_s"];
        assert!(lo <= truth && truth <= hi && lo < tau && tau < hi, "{r:#?}");
        assert!(!r.at_grid_edge);
        assert!(r.improves && r.lrt > 100.0, "{r:#?}");
        assert!(r.fit.rmse < 0.1 * r.fit_base.rmse);
        assert!(r.fit.heldout_rmse < r.fit_base.heldout_rmse);
        assert_eq!(r.runs.len(), taus.len() + 2);
        assert!(r
            .runs
            .windows(2)
            .all(|w| w[0].relaxation_time_s < w[1].relaxation_time_s));
        let c = r.rescaling_check.unwrap();
        assert!(
            c.rms_diff_sigma < 0.5 && c.halved_speedup == 0.5 * c.creep_speedup,
            "{c:?}"
        );
        assert_eq!((r.dem_runs, r.creep_speedup), (27, speedup(tau, DT, 1.0)));
    }

    #[test]
    fn a_paste_that_holds_is_not_given_a_creep() {
        let inputs = recordings(None);
        let r = conclude(
            &inputs,
            vec!["bond_rupture".into()],
            &runs(&inputs, &grid(DT, 300.0)),
            None,
            DT,
            0,
        )
        .unwrap();
        assert!(!r.improves && r.lrt < 0.0, "{r:#?}");
        // the least creep is the best it can do: an open interval at the grid's end
        assert!(r.at_grid_edge);
        assert_eq!(
            r.parameters["relaxation_time_s"],
            r.runs.last().unwrap().relaxation_time_s
        );
    }
}

/// The held-out test's size and power on white noise: a prediction twice
/// the true effect (its held-out gain 2m'(m/2) − ‖m‖² is 0 on average, the
/// edge of "no better") is called better at about the test's level, a right
/// one of 5 noise units (‖m‖² = 25, a gain of 25 ± 10) most of the time —
/// the prediction's own shape, large early and small late, is no noise to
/// resample.
#[test]
fn the_held_out_test_keeps_its_level_and_finds_a_right_prediction_of_five_noise_units() {
    let n = 400;
    let shape: Vec<f64> = (0..n).map(|i| (-(i as f64) / 60.0).exp()).collect();
    let norm = shape.iter().map(|v| v * v).sum::<f64>().sqrt();
    let m: Vec<f64> = shape.iter().map(|v| 5.0 * v / norm).collect();
    let reps = 200;
    let (mut false_calls, mut found) = (0, 0);
    let mut rng = Rng::new(11);
    for rep in 0..reps {
        let noise: Vec<f64> = (0..n).map(|_| normal(&mut rng)).collect();
        for (effect, count) in [(0.5, &mut false_calls), (1.0, &mut found)] {
            // the recording's whitened residual and the prediction's gain
            let e: Vec<f64> = noise.iter().zip(&m).map(|(x, v)| x + effect * v).collect();
            let eps: Vec<f64> = e.iter().zip(&m).map(|(x, v)| x - v).collect();
            let gain: f64 =
                e.iter().map(|x| x * x).sum::<f64>() - eps.iter().map(|x| x * x).sum::<f64>();
            let part = HeldoutPart { m: m.clone(), eps };
            if heldout_p(&[part], gain, rep as u64) < 0.05 {
                *count += 1;
            }
        }
    }
    eprintln!("held out: {false_calls} of {reps} called better at the edge, {found} right ones");
    // at the edge, 5 % (10 of 200, binomial SD 3); a right one at about
    // Φ(2.5 − 1.645) = 80 %
    assert!(
        false_calls <= reps / 10,
        "{false_calls} of {reps} false calls"
    );
    assert!(found >= reps * 7 / 10, "{found} of {reps} found");
}
