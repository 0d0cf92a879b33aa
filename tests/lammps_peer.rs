//! Long comparisons with the peer, run by `.ci/run` with `cargo test --release -- --ignored`:
//! LAMMPS itself (Debian package `lammps`, binary `lmp`) on the project's decks in
//! `benches/data`, and the 14,000-particle bed. They fail, not skip, without `lmp`.

mod common;

use remora::dem::lammps_data;
use remora::dem::scenarios::{bed, BulkDensitySpec, PulloffSpec, ScenarioSpec};
use remora::dem::world::{with_threads, Flow, RunControl};
use std::path::PathBuf;
use std::process::Command;

fn deck_dir() -> PathBuf {
    let src = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("benches/data");
    let dir = std::env::temp_dir().join(format!(
        "remora-lammps-{}-{:?}",
        std::process::id(),
        std::thread::current().id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    for e in std::fs::read_dir(src).unwrap() {
        let e = e.unwrap();
        if e.path().is_file() {
            std::fs::copy(e.path(), dir.join(e.file_name())).unwrap();
        }
    }
    dir
}

fn lmp(dir: &PathBuf, args: &[&str]) -> String {
    let out = Command::new("lmp")
        .current_dir(dir)
        .args(args)
        .args(["-log", "none"])
        .output()
        .expect("LAMMPS (`lmp`) must be installed: apt-get install -y lammps");
    assert!(
        out.status.success(),
        "lmp failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
#[ignore = "runs LAMMPS"]
fn live_lammps_pulloff_agrees_with_the_engine() {
    let dir = deck_dir();
    // LAMMPS moves each sphere at vpull: relative speed 2·vpull
    lmp(
        &dir,
        &[
            "-in",
            "in.pulloff",
            "-var",
            "vpull",
            "1.0e-5",
            "-var",
            "e",
            "0.03",
        ],
    );
    let trace = std::fs::read_to_string(dir.join("pulloff_trace.txt")).unwrap();
    let fmin = trace
        .lines()
        .filter(|l| !l.starts_with('#'))
        .filter_map(|l| {
            l.split_whitespace()
                .nth(1)
                .and_then(|v| v.parse::<f64>().ok())
        })
        .fold(f64::INFINITY, f64::min);
    let ours = ScenarioSpec::Pulloff(PulloffSpec {
        speed_m_s: 2e-5,
        ..PulloffSpec::default()
    })
    .run(1, &mut RunControl::default())
    .unwrap();
    let peak = ours.scalars["peak_force_n"];
    assert!(
        (peak + fmin).abs() / peak < 1e-3,
        "engine {peak} N, LAMMPS {} N",
        -fmin
    );
}

/// One beaker fill of LAMMPS's protocol (`benches/data/bulk`, from
/// `peers/lammps/bulk`) in both codes: a random loose column at rest (solid
/// fraction 0.25) of `n` spheres of radius `r_mm` collapsing into the 50 mL
/// steel beaker, JKR walls, `sds` rolling with the deck's k_r, γ_r, μ_r.
/// Returns (LAMMPS, Remora) of (bulk density: the mass of the centres below
/// the 50 mL line over 50 mL; core solid fraction: `analyze_beaker.py`'s).
fn beaker_fill(r_mm: f64, n: usize, seed: u64, ranks: usize) -> ([f64; 2], [f64; 2]) {
    let here = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("benches/data/bulk");
    let work = std::env::temp_dir().join(format!(
        "remora-beaker-{}-{r_mm}-{seed}",
        std::process::id()
    ));
    let out = Command::new("sh")
        .arg(here.join("run_beaker.sh"))
        .arg(format!("{}", r_mm * 1e-3))
        .arg(n.to_string())
        .arg(ranks.to_string())
        .arg("0.25")
        .arg(seed.to_string())
        .arg(&work)
        .output()
        .expect("sh");
    assert!(
        out.status.success(),
        "run_beaker.sh failed (LAMMPS `lmp` and `mpirun` must be installed): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let res: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(work.join("res.json")).unwrap()).unwrap();
    let lammps = [
        res["rho_bulk_centres"].as_f64().unwrap(),
        res["phi_core"].as_f64().unwrap(),
    ];
    let spec: BulkDensitySpec = serde_json::from_value(serde_json::json!({
        "particle_radius_mm": r_mm,
        "paste_mass_g": n as f64 * 1677.0 * 4.0 / 3.0 * std::f64::consts::PI * (r_mm * 1e-3).powi(3) * 1e3,
        "seed": seed,
        "fill": {"type": "loose_column", "solid_fraction": 0.25},
        "contact_model": {"rolling": "spring_dashpot", "twisting": "none"}
    }))
    .unwrap();
    let ours = ScenarioSpec::BulkDensity(spec)
        .run(2, &mut RunControl::default())
        .unwrap();
    assert_eq!(ours.scalars["particles"], n as f64);
    let remora = [
        ours.scalars["bulk_density_kg_m3"],
        ours.scalars["core_solid_fraction"],
    ];
    eprintln!(
        "r {r_mm} mm, seed {seed}: bulk density LAMMPS {:.1}, Remora {:.1} kg/m³; core solid fraction LAMMPS {:.4}, Remora {:.4}",
        lammps[0], remora[0], lammps[1], remora[1]
    );
    (lammps, remora)
}

/// The target for both figures, at both radii. Measured on
/// 2026-12-18: at 1.5 mm the 3-seed means differ by +0.3 % (bulk density)
/// and −0.2 % (core solid fraction), while one seed of each code differs by
/// up to 2.5 % (LAMMPS's own seeds spread ±1.8 %); at 0.8 mm one seed
/// differs by −0.4 % and +0.1 %.
const TOLERANCE_15: f64 = 0.02;
const TOLERANCE_08: f64 = 0.02;

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// The beaker-fill protocol at 1.5 mm (1,840 spheres, 43.6 g) in both codes
/// over seeds 1–3 (each code draws its own column from the seed): the mean
/// bulk density and the mean core solid fraction agree within 2 %.
#[test]
#[ignore = "runs LAMMPS"]
fn live_lammps_beaker_fill_agrees_on_bulk_density() {
    let runs: Vec<_> = (1..=3)
        .map(|seed| beaker_fill(1.5, 1840, seed, 1))
        .collect();
    for (k, what) in ["bulk density", "core solid fraction"].iter().enumerate() {
        let l = mean(&runs.iter().map(|r| r.0[k]).collect::<Vec<_>>());
        let o = mean(&runs.iter().map(|r| r.1[k]).collect::<Vec<_>>());
        let gap = (o - l) / l;
        assert!(
            gap.abs() < TOLERANCE_15,
            "{what}: Remora {o:.4}, LAMMPS {l:.4} ({:+.2} %)",
            100.0 * gap
        );
    }
}

/// The same at 0.8 mm, the paper fidelity's radius (12,129 spheres, one seed:
/// its spread is a third of 1.5 mm's; about 2 minutes of LAMMPS on 2 ranks and
/// 4 of Remora on 2 threads).
#[test]
#[ignore = "runs LAMMPS"]
fn live_lammps_beaker_fill_agrees_on_bulk_density_at_08_mm() {
    let (l, o) = beaker_fill(0.8, 12129, 1, 2);
    for (k, what) in ["bulk density", "core solid fraction"].iter().enumerate() {
        let gap = (o[k] - l[k]) / l[k];
        assert!(
            gap.abs() < TOLERANCE_08,
            "{what}: Remora {:.4}, LAMMPS {:.4} ({:+.2} %)",
            o[k],
            l[k],
            100.0 * gap
        );
    }
}

#[test]
#[ignore = "runs LAMMPS"]
fn live_lammps_bed556_keeps_the_same_contact_number() {
    let dir = deck_dir();
    let log = lmp(
        &dir,
        &[
            "-in",
            "in.bench",
            "-var",
            "data",
            "bed556.data",
            "-var",
            "nsteps",
            "4000",
            "-var",
            "dtfac",
            "0.05",
        ],
    );
    // thermo: step time atoms ke cn_avg; take the last row
    let cn_lammps: f64 = log
        .lines()
        .rev()
        .find(|l| l.split_whitespace().count() == 5 && l.trim_start().starts_with(char::is_numeric))
        .and_then(|l| l.split_whitespace().nth(4).and_then(|v| v.parse().ok()))
        .expect("LAMMPS thermo output");
    let data = lammps_data::parse(include_str!("../benches/data/bed556.data")).unwrap();
    let spec = bed::BedSpec {
        time_step_fraction: 0.05,
        keep_velocities: true,
        damping_integration: Default::default(),
    };
    let cn = with_threads(2, || {
        let (mut sim, _) = bed::build(&data, &spec).unwrap();
        sim.run(4000, 1000, &mut RunControl::default(), |_| Flow::Continue);
        sim.contact_stats().coordination_number
    })
    .unwrap();
    assert!(
        (cn - cn_lammps).abs() / cn_lammps < 0.02,
        "engine {cn}, LAMMPS {cn_lammps}"
    );
}

#[test]
#[ignore = "long: 14,000 particles"]
fn bed14000_rests_like_lammps() {
    let data = lammps_data::parse(include_str!("../benches/data/bed14000_L60.data")).unwrap();
    let pos: Vec<_> = data.atoms.iter().map(|a| a.pos).collect();
    let rad: Vec<_> = data.atoms.iter().map(|a| 0.5 * a.diameter).collect();
    let peer = bed::bed_stats(&pos, &rad);
    let spec = bed::BedSpec {
        time_step_fraction: 0.1,
        keep_velocities: true,
        damping_integration: Default::default(),
    };
    let ours = with_threads(2, || {
        let (mut sim, ts) = bed::build(&data, &spec).unwrap();
        sim.run(
            (0.03 / ts.dt_s) as u64,
            1000,
            &mut RunControl::default(),
            |_| Flow::Continue,
        );
        bed::bed_stats(&sim.state.particles.pos, &sim.state.particles.radius)
    })
    .unwrap();
    for (a, b, what) in [
        (
            ours.coordination_number,
            peer.coordination_number,
            "coordination",
        ),
        (ours.height_m, peer.height_m, "height"),
        (ours.mean_z_m, peer.mean_z_m, "mean z"),
    ] {
        assert!((a - b).abs() / b < 0.02, "{what}: engine {a}, LAMMPS {b}");
    }
}

/// `remora export lammps SPEC DIR`, LAMMPS on `ranks` MPI ranks in DIR, and
/// `remora import lammps DIR --json`: the run as LAMMPS computed it.
fn lammps_run(tag: &str, spec: &serde_json::Value, ranks: usize) -> serde_json::Value {
    let dir = std::env::temp_dir().join(format!("remora-export-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let spec_path = dir.join("spec.json");
    std::fs::write(&spec_path, spec.to_string()).unwrap();
    let deck = dir.join("deck");
    let remora_cli = |args: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_remora"))
            .args(args)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "remora {args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        o.stdout
    };
    remora_cli(&[
        "export",
        "lammps",
        spec_path.to_str().unwrap(),
        deck.to_str().unwrap(),
    ]);
    let o = Command::new("mpirun")
        .current_dir(&deck)
        .args([
            "--allow-run-as-root",
            "--oversubscribe",
            "-np",
            &ranks.to_string(),
        ])
        .args(["lmp", "-in", "in.remora", "-screen", "none"])
        .output()
        .expect("LAMMPS (`lmp`) and `mpirun` must be installed: apt-get install -y lammps");
    assert!(
        o.status.success(),
        "LAMMPS failed: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let lammps: serde_json::Value = serde_json::from_slice(&remora_cli(&[
        "import",
        "lammps",
        deck.to_str().unwrap(),
        "--json",
    ]))
    .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    lammps
}

/// [`lammps_run`], and the same spec run by the engine on 2 threads.
fn exported_and_engine(
    tag: &str,
    spec: &serde_json::Value,
    ranks: usize,
) -> (serde_json::Value, remora::dem::scenarios::SimResult) {
    let lammps = lammps_run(tag, spec, ranks);
    let ours = ScenarioSpec::from_json(&spec.to_string())
        .unwrap()
        .run(2, &mut RunControl::default())
        .unwrap();
    (lammps, ours)
}

/// A beaker fill exported to LAMMPS (the loose column of 1.5 mm particles,
/// 20 g, both codes from the same placed particles) and read back agrees
/// with the engine's run of the same spec within 2 % on bulk density and
/// core solid fraction, with the spring–dashpot rolling family (LAMMPS's
/// sds) and with the paper's constant torque (EDEM type A, exported as the
/// sds of the same torques). Measured 2026-12-22 and 2026-12-23: see
/// README, "LAMMPS export".
#[test]
#[ignore = "runs LAMMPS"]
fn an_exported_beaker_fill_runs_in_lammps_and_agrees() {
    for rolling in ["spring_dashpot", "constant_torque"] {
        let spec = serde_json::json!({
            "kind": "bulk_density", "particle_radius_mm": 1.5, "paste_mass_g": 20, "settle_s": 0.6,
            "seed": 1, "fill": {"type": "loose_column", "solid_fraction": 0.25},
            "contact_model": {"rolling": rolling, "twisting": "marshall"}
        });
        let (lammps, ours) = exported_and_engine(&format!("beaker-{rolling}"), &spec, 2);
        for key in [
            "bulk_density_kg_m3",
            "core_solid_fraction",
            "fill_height_mm",
        ] {
            let l = lammps["scalars"][key].as_f64().unwrap();
            let o = ours.scalars[key];
            eprintln!(
                "{rolling} {key}: LAMMPS {l:.4}, Remora {o:.4} ({:+.2} %)",
                100.0 * (o - l) / l
            );
            assert!(
                (o - l).abs() / l < 0.02,
                "{rolling} {key}: LAMMPS {l}, Remora {o}"
            );
        }
        assert_eq!(lammps["scalars"]["particles"], ours.scalars["particles"]);
    }
}

/// The drip test exported to LAMMPS (a 2 g lattice bed on the 30 × 30 mm
/// steel plate, turned by 90° in 0.5 s and held 1 s) and read back: with
/// Table 1 both codes keep the whole dose; without paste–plate adhesion
/// both lose it (the deck's turning plate, drop line and mass series at
/// work). Residual masses agree within 2 % of the dose.
#[test]
#[ignore = "runs LAMMPS"]
fn an_exported_drip_test_runs_in_lammps_and_agrees() {
    let spec = serde_json::json!({
        "kind": "drip_droop", "seed": 1, "hold_s": 1.0, "tilt_duration_s": 0.5, "settle_s": 0.3,
        "fill": {"type": "lattice"},
        "contact_model": {"rolling": "spring_dashpot", "twisting": "marshall"}
    });
    let mut control = spec.clone();
    remora::study::set_number(
        &mut control,
        "pair.polymer/galvanized_steel.jkr_surface_energy_j_m2",
        0.0,
    )
    .unwrap();
    for (tag, spec, kept) in [("drip", &spec, true), ("drip-control", &control, false)] {
        let (lammps, ours) = exported_and_engine(tag, spec, 2);
        let dose = ours.scalars["residual_mass_g"] + ours.scalars["dropped_mass_g"];
        let l = lammps["scalars"]["residual_mass_g"].as_f64().unwrap();
        let o = ours.scalars["residual_mass_g"];
        eprintln!("{tag}: residual LAMMPS {l:.4} g, Remora {o:.4} g of {dose:.4} g");
        assert!(
            (o - l).abs() < 0.02 * dose,
            "{tag}: LAMMPS {l} g, Remora {o} g"
        );
        if kept {
            assert!(o > 0.98 * dose, "Table 1 keeps the paste: {o} of {dose}");
        } else {
            assert!(o < 0.5 * dose, "no adhesion to the plate: {o} of {dose}");
        }
        let series = lammps["series"]["residual_mass_g"]["values"]
            .as_array()
            .unwrap();
        assert!(series.len() > 100, "the deck's mass series");
    }
}

/// The pull-off exported to LAMMPS (`fix move variable`: the spheres driven
/// in and out in one run, the probe's force traced at every step) and read
/// back: the pair agrees with the engine within 0.1 % on the pull-off force,
/// the zero-load overlap and the break separation; the sphere on the
/// fibre-board wall on the pull-off force and the zero-load overlap, while
/// this LAMMPS's JKR wall still pulls where JKR's contact has broken (no
/// break within the engine's retraction). Measured 2026-12-23: see README,
/// "LAMMPS export".
#[test]
#[ignore = "runs LAMMPS"]
fn an_exported_pulloff_runs_in_lammps_and_agrees() {
    for geometry in ["sphere_pair", "sphere_wall"] {
        let spec = serde_json::json!({
            "kind": "pulloff", "geometry": geometry, "contact_model": {"rolling": "spring_dashpot"}
        });
        let (lammps, ours) = exported_and_engine(geometry, &spec, 1);
        let mut keys = vec![
            "peak_force_n",
            "zero_load_overlap_m",
            "max_compressive_force_n",
        ];
        if geometry == "sphere_pair" {
            keys.push("break_separation_m");
        } else {
            assert!(lammps["scalars"].get("break_separation_m").is_none());
            assert!(ours.scalars.contains_key("break_separation_m"));
        }
        for key in keys {
            let l = lammps["scalars"][key].as_f64().unwrap();
            let o = ours.scalars[key];
            eprintln!(
                "{geometry} {key}: LAMMPS {l:.6e}, Remora {o:.6e} ({:+.3} %)",
                100.0 * (o - l) / l
            );
            assert!(
                (o - l).abs() < 1e-3 * l,
                "{geometry} {key}: LAMMPS {l}, Remora {o}"
            );
        }
        let th = ours.scalars["pulloff_theory_n"];
        let l = lammps["scalars"]["peak_force_n"].as_f64().unwrap();
        assert!((l - th).abs() < 1e-3 * th, "LAMMPS {l} against 3πγR* {th}");
        assert!(
            lammps["series"]["force_n"]["values"]
                .as_array()
                .unwrap()
                .len()
                > 1000
        );
    }
}

/// The drip test with its press exported to LAMMPS: the non-stick plate
/// (a moving region wall there) comes down on the settled 2 g lattice bed
/// to 2.5 mm, holds 0.05 s and lifts, then the plate turns by 90°; both
/// codes feel the same largest force on the press plate within 2 % and
/// keep the same paste within 2 % of the dose. Measured 2026-12-23: see
/// README, "LAMMPS export".
#[test]
#[ignore = "runs LAMMPS"]
fn an_exported_pressed_drip_test_runs_in_lammps_and_agrees() {
    let spec = serde_json::json!({
        "kind": "drip_droop", "seed": 1, "hold_s": 0.5, "tilt_duration_s": 0.5, "settle_s": 0.3,
        "fill": {"type": "lattice"}, "press": {"to_mm": 2.5},
        "contact_model": {"rolling": "spring_dashpot", "twisting": "marshall"}
    });
    let (lammps, ours) = exported_and_engine("drip-press", &spec, 2);
    let s = |k: &str| (lammps["scalars"][k].as_f64().unwrap(), ours.scalars[k]);
    let (lf, of) = s("press_force_n");
    let (l, o) = s("residual_mass_g");
    let dose = ours.scalars["residual_mass_g"] + ours.scalars["dropped_mass_g"];
    eprintln!(
        "press force LAMMPS {lf:.3} N, Remora {of:.3} N; residual {l:.4} / {o:.4} g of {dose:.4} g"
    );
    assert!(of > 1.0, "the press squeezes the bed: {of} N");
    assert!(
        (of - lf).abs() < 0.02 * lf,
        "press force: LAMMPS {lf}, Remora {of}"
    );
    assert!(
        (o - l).abs() < 0.02 * dose,
        "residual: LAMMPS {l}, Remora {o}"
    );
}

/// The ribbed tape exported to LAMMPS as a layer of frozen spheres (a
/// 50 × 60 mm window of the quick tape with its 14 mm pleats, a 3.7 g
/// lattice bed, turned upside down in 1 s by `fix move rotate` and held 1 s)
/// and read back: with Table 1 both codes keep the whole dose and agree on
/// the coating's thickness map (mean within 3 %, its coefficient of
/// variation within 0.03); without paste–tape adhesion both lose it alike;
/// at γ = 0.1 J/m² on the tape, where a quarter of the dose falls, both
/// keep the same within 5 % of the dose (nearer the threshold they part:
/// README, "LAMMPS export").
/// Measured 2026-12-23: see README, "LAMMPS export".
#[test]
#[ignore = "runs LAMMPS"]
fn an_exported_rib_drop_runs_in_lammps_and_agrees() {
    let spec = serde_json::json!({
        "kind": "rib_drop", "seed": 1, "window_mm": [50, 60], "hold_s": 1.0, "settle_s": 0.4,
        "fill": {"type": "lattice"},
        "contact_model": {"rolling": "spring_dashpot", "twisting": "marshall"}
    });
    let mut control = spec.clone();
    remora::study::set_number(
        &mut control,
        "pair.polymer/fiberboard_tape.jkr_surface_energy_j_m2",
        0.0,
    )
    .unwrap();
    let mut weak = spec.clone();
    remora::study::set_number(
        &mut weak,
        "pair.polymer/fiberboard_tape.jkr_surface_energy_j_m2",
        0.1,
    )
    .unwrap();
    for (tag, spec, kept) in [
        ("ribs", &spec, Some(true)),
        ("ribs-control", &control, Some(false)),
        ("ribs-weak", &weak, None),
    ] {
        let (lammps, ours) = exported_and_engine(tag, spec, 1);
        let dose = ours.scalars["residual_mass_g"] + ours.scalars["dropped_mass_g"];
        let s = |k: &str| (lammps["scalars"][k].as_f64().unwrap(), ours.scalars[k]);
        let (l, o) = s("residual_mass_g");
        let (lt, ot) = s("thickness_mean_mm");
        let (lc, oc) = s("thickness_cv");
        eprintln!(
            "{tag}: residual LAMMPS {l:.4} g, Remora {o:.4} g of {dose:.4} g; thickness mean {lt:.3} / {ot:.3} mm, CV {lc:.3} / {oc:.3}"
        );
        let tol = if kept.is_some() { 0.02 } else { 0.05 };
        assert!(
            (o - l).abs() < tol * dose,
            "{tag}: LAMMPS {l} g, Remora {o} g"
        );
        if kept == Some(true) {
            assert!(o > 0.98 * dose, "Table 1 keeps the paste: {o} of {dose}");
            assert!(
                (ot - lt).abs() < 0.03 * lt,
                "thickness: LAMMPS {lt}, Remora {ot}"
            );
            assert!(
                (oc - lc).abs() < 0.03,
                "thickness CV: LAMMPS {lc}, Remora {oc}"
            );
        } else if kept == Some(false) {
            assert!(o < 0.5 * dose, "no adhesion to the tape: {o} of {dose}");
        } else {
            assert!(
                o > 0.5 * dose && o < 0.95 * dose,
                "some falls: {o} of {dose}"
            );
        }
    }
}

/// The service's side of a run too big for it: a server that only queues
/// (`--workers 0`) takes a simulation; its spec goes to LAMMPS (export, run,
/// import) and the imported run is posted back as the job's result, which
/// the job then serves with LAMMPS named as its integrator.
#[test]
#[ignore = "runs LAMMPS"]
fn a_queued_job_is_computed_in_lammps_and_posted_back() {
    let tmp = common::TempDir::new("lammps-post");
    let srv = common::Server::start(&tmp.path().join("r.db"), &["--workers", "0"], &[]);
    let body = serde_json::json!({
        "kind": "bulk_density", "particle_radius_mm": 1.5, "paste_mass_g": 8, "settle_s": 0.4,
        "seed": 2, "fill": {"type": "loose_column", "solid_fraction": 0.25},
        "contact_model": {"rolling": "spring_dashpot", "twisting": "marshall"}
    });
    let r = srv.post("/api/v1/simulations", &body.to_string(), &[]);
    assert_eq!(r.status, 201, "{}", r.body);
    let id = r.json()["id"].as_str().unwrap().to_string();
    let spec = srv.get(&format!("/api/v1/jobs/{id}/spec")).json();
    let imported = lammps_run("post", &spec, 2);
    let r = srv.post(
        &format!("/api/v1/jobs/{id}/result"),
        &imported.to_string(),
        &[],
    );
    assert_eq!(r.status, 200, "{}", r.body);
    assert_eq!(r.json()["status"], "succeeded");
    let stored = srv.get(&format!("/api/v1/jobs/{id}/result")).json();
    assert_eq!(stored["scalars"], imported["scalars"]);
    let integrator = stored["manifest"]["integrator"].as_str().unwrap();
    assert!(integrator.contains("LAMMPS"), "{integrator}");
    let rho = stored["scalars"]["bulk_density_kg_m3"].as_f64().unwrap();
    assert!((400.0..800.0).contains(&rho), "bulk density {rho}");
}
