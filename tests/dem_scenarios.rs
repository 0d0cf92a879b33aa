//! The paper's tests as scenarios: what the engine predicts with Table 1 and
//! the checks that a contact law and a protocol must pass (quick fidelity).

use remora::dem::materials::MaterialSet;
use remora::dem::scenarios::{
    DripDroopSpec, MaterialSetRef, PulloffGeometry, PulloffSpec, ScenarioSpec, SimResult,
};
use remora::dem::world::RunControl;

fn run(spec: DripDroopSpec) -> SimResult {
    ScenarioSpec::DripDroop(spec)
        .run(2, &mut RunControl::default())
        .expect("runs")
}

fn short(substrate: &str, tilt: f64) -> DripDroopSpec {
    DripDroopSpec {
        substrate: substrate.into(),
        tilt_deg: tilt,
        tilt_duration_s: 0.5,
        hold_s: Some(1.0),
        settle_s: Some(0.3),
        ..DripDroopSpec::default()
    }
}

/// Table 1 with every surface energy replaced and rolling friction set.
fn set_with(gamma_pp: f64, gamma_wall: f64, rolling: f64) -> MaterialSetRef {
    let mut s = MaterialSet::paper_table_1();
    for p in &mut s.interactions {
        let pp = p.materials[0] == p.materials[1];
        p.jkr_surface_energy_j_m2 = if pp { gamma_pp } else { gamma_wall };
        p.rolling_friction = rolling;
    }
    MaterialSetRef::Inline(Box::new(s))
}

fn conserved(r: &SimResult) {
    let s = &r.scalars;
    let n = s["particles"];
    assert!(s.values().all(|v| v.is_finite()), "finite: {s:?}");
    let left = s["residual_mass_g"] / (s["residual_mass_g"] + s["dropped_mass_g"]) * n;
    assert!(
        (left + s["dropped_particles"] - n).abs() < 1e-6,
        "count conserved: {s:?}"
    );
    assert_eq!(r.performance.particles as f64, n - s["dropped_particles"]);
}

#[test]
fn table_1_paste_stays_on_a_vertical_plate() {
    // LAMMPS: residual fraction 1.000 after 90°; the wall pull-off is hundreds of particle weights
    for substrate in ["galvanized_steel", "fiberboard_tape"] {
        let r = run(DripDroopSpec {
            hold_s: Some(4.0),
            ..short(substrate, 90.0)
        });
        conserved(&r);
        assert_eq!(
            r.scalars["residual_fraction"], 1.0,
            "{substrate}: {:?}",
            r.scalars
        );
        assert!(
            r.scalars["wall_pulloff_over_weight"] > 250.0,
            "hundreds of particle weights"
        );
        let series = &r.series["residual_mass_g"];
        assert!(
            series.t_s.len() > 10
                && series
                    .values
                    .iter()
                    .all(|&m| (m - series.values[0]).abs() < 1e-12)
        );
    }
}

#[test]
fn non_adhesive_bed_slides_off_past_its_friction_angle() {
    // rolling held (μ_r 1.5 > μ 0.947): the bed can only slide, at tan θ = μ (43.4°)
    let held = |tilt| DripDroopSpec {
        material_set: set_with(0.0, 0.0, 1.5),
        ..short("galvanized_steel", tilt)
    };
    let below = run(held(38.0));
    let above = run(held(48.0));
    conserved(&below);
    conserved(&above);
    assert!(
        below.scalars["residual_fraction"] > 0.8,
        "38°: {:?}",
        below.scalars
    );
    assert!(
        above.scalars["residual_fraction"] < 0.05,
        "48°: {:?}",
        above.scalars
    );
}

#[test]
fn without_adhesion_table_1_rolling_lets_the_bed_roll_off_early() {
    // with Table 1's rolling friction 0.477 < μ, spheres roll at tan θ ≈ μ_r (25.5°)
    let r = run(DripDroopSpec {
        material_set: set_with(0.0, 0.0, 0.477),
        ..short("galvanized_steel", 35.0)
    });
    conserved(&r);
    assert!(r.scalars["residual_fraction"] < 0.2, "{:?}", r.scalars);
}

#[test]
fn weak_wall_adhesion_with_detaching_particles_stays_finite() {
    // where LAMMPS's JKR wall goes NaN: small wall surface energies, particles detaching
    for gamma_wall in [0.05, 0.3, 1.0] {
        let r = run(DripDroopSpec {
            material_set: set_with(0.5, gamma_wall, 0.477),
            ..short("galvanized_steel", 180.0)
        });
        conserved(&r);
    }
}

#[test]
fn full_hold_runs_to_the_end() {
    let r = run(DripDroopSpec {
        steady: remora::dem::scenarios::protocol::SteadyStop {
            full_hold: true,
            ..Default::default()
        },
        hold_s: Some(0.3),
        ..short("fiberboard_tape", 90.0)
    });
    assert_eq!(r.scalars["early_stopped"], 0.0);
    assert!(
        (r.scalars["simulated_s"] - r.scalars["planned_s"]).abs() < 1e-3,
        "{:?}",
        r.scalars
    );
    assert_eq!(r.manifest.spec["hold_s"], 0.3);
}

#[test]
fn a_creeping_paste_is_held_to_the_end_and_the_manifest_says_why() {
    // the lattice fill: a bed that is at rest soon after the turn (a poured
    // deposit rings for seconds: the early stop is what this checks)
    let spec = DripDroopSpec {
        paste_mass_g: 1.0,
        tilt_duration_s: 0.1,
        hold_s: Some(0.6),
        settle_s: Some(0.15),
        fill: remora::dem::scenarios::Fill::Lattice,
        ..DripDroopSpec::default()
    };
    // Table 1 (rate-independent): at rest after the turn, the hold stops early
    let plain = run(spec.clone());
    assert_eq!(plain.scalars["early_stopped"], 1.0, "{:?}", plain.scalars);
    assert!(plain.scalars["time_saved_s"] > 0.1);
    let why = plain.manifest.early_stop.as_deref().unwrap();
    assert!(why.starts_with("on: every contact family"), "{why}");
    // the same paste with tangential creep: looking at rest proves nothing
    let model: remora::dem::contact::ContactModelSpec = serde_json::from_value(
        serde_json::json!({"tangential": {"type": "maxwell_creep", "relaxation_time_s": 0.05}}),
    )
    .unwrap();
    let creep = run(DripDroopSpec {
        contact_model: Some(model),
        ..spec
    });
    assert_eq!(creep.scalars["early_stopped"], 0.0);
    assert!((creep.scalars["simulated_s"] - creep.scalars["planned_s"]).abs() < 1e-3);
    let why = creep.manifest.early_stop.as_deref().unwrap();
    assert!(
        why.starts_with("off: tangential maxwell_creep changes at rest"),
        "{why}"
    );
    assert!(
        creep.manifest.conventions["contact.tangential.maxwell_creep"].contains("exp(-dt/tau)")
    );
    assert!(plain
        .manifest
        .conventions
        .contains_key("contact.tangential.mindlin"));
}

#[test]
fn a_paste_whose_necks_flow_keeps_dripping_after_the_turn_where_table_1_holds() {
    // the paste poured on steel and turned upside down: with Table 1 a few
    // loose particles fall in the turn and then nothing does (the JKR bonds
    // hold under the paste's weight for ever); with viscous_creep the loaded
    // necks stretch and rupture one after another, so paste keeps leaving
    // through the hold, as real paste drips over minutes (here τ = 10 ms)
    let spec = DripDroopSpec {
        paste_mass_g: 1.0,
        tilt_deg: 180.0,
        tilt_duration_s: 0.2,
        hold_s: Some(1.5),
        ..DripDroopSpec::default()
    };
    // the mass on the plate from 0.3 s after the turn to the end
    let later_loss = |r: &SimResult| {
        let s = &r.series["residual_mass_g"];
        let turn_end = s.t_s[0] + 0.2;
        let k = s.t_s.iter().position(|t| *t > turn_end + 0.3).unwrap();
        s.values[k] - s.values.last().unwrap()
    };
    let plain = run(spec.clone());
    conserved(&plain);
    assert_eq!(later_loss(&plain), 0.0, "{:?}", plain.scalars);
    let model: remora::dem::contact::ContactModelSpec = serde_json::from_value(
        serde_json::json!({"neck": {"type": "viscous_creep", "relaxation_time_s": 0.01}}),
    )
    .unwrap();
    let creep = run(DripDroopSpec {
        contact_model: Some(model),
        ..spec
    });
    conserved(&creep);
    // at least two particles (24 mg each) leave after the turn is over
    assert!(later_loss(&creep) > 0.04, "{:?}", creep.scalars);
    assert!(creep.scalars["dropped_mass_g"] > plain.scalars["dropped_mass_g"]);
    assert_eq!(creep.scalars["early_stopped"], 0.0);
    assert!(creep.manifest.conventions["contact.neck.viscous_creep"].contains("delta_p"));
    assert!(!plain.manifest.conventions.contains_key("contact.neck.none"));
}

#[test]
fn a_hold_run_with_its_creep_sped_up_drips_when_the_full_run_does() {
    // the paste poured on steel, turned over, its necks and shear flowing
    // with tau = 30 ms: the hold of 3 s run in full, and at twice the creep's
    // pace (1.5 simulated seconds); the drips after the turn's fall come at
    // the same creep time, and the series is given in that time
    let model: remora::dem::contact::ContactModelSpec = serde_json::from_value(
        serde_json::json!({"neck": {"type": "viscous_creep", "relaxation_time_s": 0.03}}),
    )
    .unwrap();
    let spec = DripDroopSpec {
        paste_mass_g: 1.0,
        tilt_deg: 180.0,
        tilt_duration_s: 0.2,
        hold_s: Some(3.0),
        contact_model: Some(model),
        ..DripDroopSpec::default()
    };
    let late_drops = |r: &SimResult| -> Vec<f64> {
        let s = &r.series["residual_mass_g"];
        let t0 = r.scalars["turn_start_s"];
        (1..s.t_s.len())
            .filter(|&k| s.values[k] < s.values[k - 1] && s.t_s[k] > t0 + 0.7)
            .map(|k| s.t_s[k] - t0)
            .collect()
    };
    let full = run(spec.clone());
    let fast = run(DripDroopSpec {
        creep_speedup: 2.0,
        ..spec
    });
    conserved(&fast);
    let (a, b) = (late_drops(&full), late_drops(&fast));
    assert!(!a.is_empty(), "the full run drips late: {:?}", full.scalars);
    assert!(a.len().abs_diff(b.len()) <= 1, "{a:?} vs {b:?}");
    let (la, lb) = (a[a.len() - 1], b[b.len() - 1]);
    assert!((la - lb).abs() < 0.1 * la, "{a:?} vs {b:?}");
    // half the hold simulated, the series to the hold's end in creep time
    let t0 = fast.scalars["turn_start_s"];
    let held = fast.scalars["simulated_s"] - t0 - 0.2;
    assert!((held - 1.5).abs() < 0.01, "{held}");
    let s = &fast.series["residual_mass_g"];
    assert!((s.t_s.last().unwrap() - t0 - 3.2).abs() < 0.01);
    assert!((full.scalars["simulated_s"] - full.scalars["turn_start_s"] - 3.2).abs() < 0.01);
}

#[test]
fn ribbed_tape_keeps_table_1_paste_and_maps_its_thickness() {
    use remora::dem::scenarios::RibDropSpec;
    let spec = RibDropSpec {
        hold_s: Some(1.0),
        ..RibDropSpec::default()
    };
    let r = ScenarioSpec::RibDrop(spec)
        .run(2, &mut RunControl::default())
        .expect("runs");
    conserved(&r);
    let s = &r.scalars;
    assert_eq!(s["residual_fraction"], 1.0, "{s:?}");
    let map = &r.maps["thickness_mm"];
    assert_eq!((map.nx, map.ny, map.values.len()), (10, 10, 100));
    assert!(
        map.x_mm[0] > -25.0 && map.x_mm[9] < 25.0 && map.y_mm[0] < -80.0 && map.y_mm[9] > 80.0,
        "the quick window of the 200 mm tape: a 50 mm strip across its whole width"
    );
    let mean = map.values.iter().sum::<f64>() / 100.0;
    assert!((mean - s["thickness_mean_mm"]).abs() < 1e-12 && mean > 0.0);
    assert!(s["thickness_cv"].is_finite() && s["thickness_cv"] >= 0.0);
    assert_eq!(
        r.manifest.spec["window_mm"],
        serde_json::json!([50.0, 200.0])
    );
}

#[test]
fn bulk_density_of_poured_paste_is_a_loose_cohesive_packing() {
    use remora::dem::scenarios::BulkDensitySpec;
    let r = ScenarioSpec::BulkDensity(BulkDensitySpec {
        settle_s: 2.0,
        ..BulkDensitySpec::default()
    })
    .run(2, &mut RunControl::default())
    .expect("runs");
    let s = &r.scalars;
    assert!(s.values().all(|v| v.is_finite()), "{s:?}");
    assert!(
        (s["beaker_radius_mm"].powi(2) * std::f64::consts::PI * s["beaker_height_mm"] * 1e-3
            - 50.0)
            .abs()
            < 1e-6
    );
    // sticky particles poured by the factory build a loose deposit where they
    // land (ballistic deposition: 0.1–0.25 at 1.5 mm, the bed over the rim,
    // measured struck off): far below random close packing (0.64)
    let phi = s["solid_fraction"];
    assert!(phi > 0.08 && phi < 0.4, "{s:?}");
    assert!(s["overflowing_particles"] > 0.0, "{s:?}");
    assert!((s["bulk_density_kg_m3"] - phi * 1677.0).abs() < 1e-6);
}

/// A poured beaker's side ends at its rim: nothing over the rim holds the
/// stream. Until 2026-12-21 the side reached up to the factory's top, the
/// stream's outer particles stuck to it and grew towers up to the factory's
/// floor, which rose with them: from 60 mm over the rim the deposit stood
/// 106–117 mm high (seeds 1–3) and the factory rose 38.7 mm for seed 1, as
/// from 5 and 20 mm. Now the heap stands 54–59 mm high and the factory stays.
#[test]
fn a_factory_held_high_over_the_beaker_does_not_draw_the_heap_up_to_it() {
    use remora::dem::scenarios::{BulkDensitySpec, Fill};
    let r = ScenarioSpec::BulkDensity(BulkDensitySpec {
        seed: 1,
        fill: Fill::Factory {
            rate_g_s: 50.0,
            height_mm: 60.0,
            speed_m_s: 0.0,
            interval_ms: 2.0,
            max_attempts: 40,
        },
        ..BulkDensitySpec::default()
    })
    .run(2, &mut RunControl::default())
    .expect("runs");
    let s = &r.scalars;
    // the beaker is 39.9 mm high; 20 g at a solid fraction of 0.15 heaps
    // about 20 mm over it
    assert!(s["fill_height_mm"] < 80.0, "{s:?}");
    assert!(s["factory_rise_mm"] < 10.0, "{s:?}");
    assert_eq!(s["particles"], 844.0);
}

fn plates(set: MaterialSetRef) -> SimResult {
    ScenarioSpec::Pulloff(PulloffSpec {
        geometry: PulloffGeometry::Plates,
        substrate: "galvanized_steel".into(),
        speed_m_s: 0.01,
        material_set: set,
        ..PulloffSpec::default()
    })
    .run(1, &mut RunControl::default())
    .expect("runs")
}

#[test]
fn plates_bonded_by_paste_pull_apart_by_adhesion_and_split_the_layer() {
    let t1 = plates(MaterialSetRef::default());
    let s = &t1.scalars;
    assert!(s.values().all(|v| v.is_finite()), "{s:?}");
    assert_eq!(s["lost_particles"], 0.0);
    assert_eq!(s["separated"], 1.0, "the pull parts the plates: {s:?}");
    // the poured layer parts strand by strand, yet its peak is many times
    // the paste's weight (6 mN); the pull ended once the plates stayed apart
    // for 1 mm, not at pull_mm
    assert!(s["peak_force_n"] > 5.0 * 6e-3, "{s:?}");
    let pulled = *t1.series["separation_m"].values.last().unwrap();
    assert!(pulled < 9.9e-3, "stopped once apart, pulled {pulled} m");
    // the upper plate came down at once to a diameter over the paste (it
    // starts over the factory, 20 mm and more up) and pressed from there
    let press = t1
        .performance
        .phases
        .iter()
        .find(|p| p.phase == "press")
        .unwrap();
    let travel = press.steps as f64 * t1.performance.time_step_s * 0.02;
    assert!(
        travel < 10e-3 && travel > 0.0,
        "the press travelled {travel} m"
    );
    assert!(s["displacement_at_peak_m"] > 0.0 && s["work_of_separation_j"] > 0.0);
    // Table 1: paste–paste 4.57 J/m², paste–steel 3.81 J/m², but a particle–wall
    // bond (R* = r) is twice a particle–particle one (R* = r/2): the layer
    // splits inside the paste and both plates keep some (cohesive failure)
    let up = s["upper_mass_fraction"];
    assert!(up > 0.0 && up < 1.0, "both plates keep paste: {up}");
    // after separation the upper plate carries just its hanging paste
    assert!((s["final_force_n"] - s["hanging_weight_n"]).abs() < 0.1 * s["hanging_weight_n"]);
    let f = &t1.series["force_n"];
    assert_eq!(f.t_s.len(), t1.series["separation_m"].t_s.len());
    // without adhesion nothing holds the plates together
    let dry = plates(set_with(0.0, 0.0, 0.1));
    assert!(
        dry.scalars["peak_force_n"] < 0.01 * s["peak_force_n"],
        "{:?}",
        dry.scalars
    );
    assert_eq!(dry.scalars["upper_mass_fraction"], 0.0, "nothing sticks up");
    // weaker adhesion, weaker bond
    let weak = plates(set_with(1.0, 0.5, 0.1));
    let strong = plates(set_with(4.0, 2.0, 0.1));
    assert!(
        weak.scalars["peak_force_n"] < strong.scalars["peak_force_n"],
        "{} vs {}",
        weak.scalars["peak_force_n"],
        strong.scalars["peak_force_n"]
    );
}

#[test]
fn a_size_distribution_runs_the_drip_test_with_every_particle_accounted_for() {
    let r = run(DripDroopSpec {
        radius_spread: 0.3,
        ..short("galvanized_steel", 90.0)
    });
    conserved(&r);
    assert!((r.scalars["residual_mass_g"] + r.scalars["dropped_mass_g"] - 2.0).abs() < 0.01);
    // the smallest particle (0.7 mm) sets the step: 0.7 of the single-size one
    let one = run(short("galvanized_steel", 90.0));
    let ratio = r.manifest.time_step_s / one.manifest.time_step_s;
    assert!((ratio - 0.7).abs() < 1e-9, "{ratio}");
}

#[test]
fn pressing_the_paste_before_the_turn_keeps_every_particle_and_reports_the_force() {
    use remora::dem::scenarios::protocol::Press;
    use remora::dem::scenarios::RibDropSpec;
    let r = run(DripDroopSpec {
        press: Some(Press {
            to_mm: 3.0,
            ..Press::default()
        }),
        ..short("galvanized_steel", 90.0)
    });
    conserved(&r);
    assert!(r.scalars["press_force_n"] > 0.0, "{:?}", r.scalars);
    // the press plate is non-stick: all the paste stays on the substrate
    assert_eq!(r.scalars["residual_fraction"], 1.0);
    // a press into the ribs is refused, naming the field
    let bad = ScenarioSpec::RibDrop(RibDropSpec {
        press: Some(Press {
            to_mm: 5.0,
            ..Press::default()
        }),
        ..RibDropSpec::default()
    })
    .validate()
    .unwrap_err()
    .to_string();
    assert!(
        bad.starts_with("press.to_mm: must clear the rib crests"),
        "{bad}"
    );
}

/// `ScenarioSpec::scalar_names` (what a study may record, checked at POST) is
/// what the results hold: every scalar of a result is listed, and every listed
/// one is in the result but for the few that appear only in some runs.
#[test]
fn scalar_names_are_the_scalars_results_hold() {
    // short runs of every kind and geometry; the press and a broken contact
    // are the conditional scalars
    let specs = [
        r#"{"kind":"pulloff","geometry":"sphere_pair","speed_m_s":3e-3}"#,
        r#"{"kind":"pulloff","geometry":"sphere_wall","speed_m_s":3e-3}"#,
        r#"{"kind":"pulloff","geometry":"plates","paste_mass_g":0.3,"speed_m_s":0.01,"settle_s":0.05,"pull_mm":0.5}"#,
        r#"{"kind":"drip_droop","settle_s":0.05,"hold_s":0.05,"tilt_duration_s":0.05}"#,
        r#"{"kind":"rib_drop","settle_s":0.05,"hold_s":0.05,"tilt_duration_s":0.05}"#,
        r#"{"kind":"bulk_density","settle_s":0.05}"#,
    ];
    let conditional = ["press_force_n"];
    for text in specs {
        let spec = ScenarioSpec::from_json(text).unwrap();
        let names = spec.scalar_names();
        let r = spec.run(2, &mut RunControl::default()).unwrap();
        for k in r.scalars.keys() {
            assert!(names.contains(&k.as_str()), "{text}: `{k}` is not listed");
        }
        for n in &names {
            assert!(
                r.scalars.contains_key(*n) || conditional.contains(n),
                "{text}: `{n}` is listed but not in the result"
            );
        }
    }
}

/// The default pour at 1.0 mm: 20 g at a solid fraction near 0.1 is more
/// than twice the beaker, so the heap overflows it and comes up to the
/// factory, which rises with it; the whole dose is poured, the heap spills
/// over the rim without blowing up (a particle outside a tube's side used to
/// be pushed in through it), and the mass is all there. Before 2026-12-18
/// this run was refused naming `fill.height_mm`. About a minute on 2 cores.
#[test]
#[ignore = "about a minute"]
fn a_heap_that_outgrows_the_beaker_lifts_the_factory_and_is_poured_whole() {
    use remora::dem::scenarios::BulkDensitySpec;
    let r = ScenarioSpec::BulkDensity(BulkDensitySpec {
        particle_radius_mm: Some(1.0),
        seed: 1,
        ..BulkDensitySpec::default()
    })
    .run(2, &mut RunControl::default())
    .expect("the default pour at 1.0 mm runs");
    let s = &r.scalars;
    assert_eq!(s["particles"], 2847.0);
    assert!(s["factory_rise_mm"] > 5.0, "{s:?}");
    assert!(s["overflowing_particles"] > 0.0, "{s:?}");
    // a loose deposit, not an explosion: finite, and the fill line's mass is
    // between a very loose packing and a dense one
    let rho = s["bulk_density_kg_m3"];
    assert!((50.0..700.0).contains(&rho), "{s:?}");
    assert!(s["fill_height_mm"] < 300.0, "{s:?}");
}

/// The factory's placement details (how often it creates a batch, how many
/// tries it gives each particle) are numerical choices: the poured bulk
/// density must not depend on them beyond its seed-to-seed spread. Quick
/// beaker (20 g of 1.5 mm), the default pour (50 g/s from 20 mm), seeds 1–3
/// per variant; about 2 minutes on 2 cores, in the `--ignored` set.
#[test]
#[ignore = "about 2 minutes"]
fn poured_bulk_density_does_not_depend_on_the_factorys_placement_details() {
    use remora::dem::scenarios::{BulkDensitySpec, Fill};
    let density = |interval_ms: f64, max_attempts: u32| -> (f64, f64) {
        let rho: Vec<f64> = (1..=3)
            .map(|seed| {
                let r = ScenarioSpec::BulkDensity(BulkDensitySpec {
                    seed,
                    fill: Fill::Factory {
                        rate_g_s: 50.0,
                        height_mm: 20.0,
                        speed_m_s: 0.0,
                        interval_ms,
                        max_attempts,
                    },
                    ..BulkDensitySpec::default()
                })
                .run(2, &mut RunControl::default())
                .expect("runs");
                r.scalars["bulk_density_kg_m3"]
            })
            .collect();
        let mean = rho.iter().sum::<f64>() / 3.0;
        let sd = (rho.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 2.0).sqrt();
        eprintln!("interval {interval_ms} ms, {max_attempts} tries: {rho:.1?} kg/m³, mean {mean:.1} ± {sd:.1}");
        (mean, sd)
    };
    let (base, sd) = density(2.0, 40);
    for (interval, tries) in [(1.0, 40), (4.0, 40), (2.0, 5)] {
        let (m, s) = density(interval, tries);
        // two standard errors of the difference of two 3-seed means
        let limit = 2.0 * ((sd * sd + s * s) / 3.0).sqrt();
        assert!(
            (m - base).abs() < limit.max(0.02 * base),
            "interval {interval} ms, {tries} tries: {m:.1} against {base:.1} kg/m³ (limit {limit:.1})"
        );
    }
}
