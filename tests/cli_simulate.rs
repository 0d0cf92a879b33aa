//! CLI contract of the engine commands: `remora simulate`, `scenario example`, `bench dem`.

use std::process::Command;

fn remora() -> Command {
    Command::new(env!("CARGO_BIN_EXE_remora"))
}

fn write_spec(name: &str, body: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("remora-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, body).unwrap();
    p
}

#[test]
fn simulate_json_has_the_contract_keys() {
    let spec = write_spec(
        "pp.json",
        r#"{"kind":"pulloff","geometry":"sphere_pair","speed_m_s":1e-4}"#,
    );
    let out = remora()
        .args([
            "simulate",
            spec.to_str().unwrap(),
            "--json",
            "--threads",
            "1",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(v["kind"], "pulloff");
    let f = v["scalars"]["peak_force_n"].as_f64().unwrap();
    assert!((f - 0.0172285).abs() / 0.0172285 < 0.005, "{f}");
    let s = &v["series"]["force_n"];
    assert_eq!(
        s["t_s"].as_array().unwrap().len(),
        s["values"].as_array().unwrap().len()
    );
    for k in [
        "steps",
        "particles",
        "wall_s",
        "particle_steps_per_s",
        "time_step_s",
    ] {
        assert!(v["performance"][k].is_number(), "performance.{k}");
    }
    let m = &v["manifest"];
    for k in [
        "engine_version",
        "seed",
        "time_step_s",
        "time_step_fraction",
        "wall_time_s",
        "particle_steps_per_s",
    ] {
        assert!(!m[k].is_null(), "manifest.{k}");
    }
    assert!(m["conventions"]["jkr_surface_energy"]
        .as_str()
        .unwrap()
        .contains("work of adhesion 2 gamma"));
    assert_eq!(
        m["contact_models"][0]["model"]["friction_load"],
        "normal_plus2_pulloff"
    );
}

#[test]
fn simulate_without_json_prints_a_summary() {
    let spec = write_spec(
        "pw.json",
        r#"{"kind":"pulloff","geometry":"sphere_wall","substrate":"galvanized_steel"}"#,
    );
    let out = remora()
        .args(["simulate", spec.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("peak_force_n") && text.contains("particle-steps/s"),
        "{text}"
    );
}

fn fails_naming(body: &str, needle: &str) {
    let spec = write_spec("bad.json", body);
    let out = remora()
        .args(["simulate", spec.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(!out.status.success(), "{body} must fail");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.contains(needle), "`{needle}` named in: {err}");
    assert!(out.stdout.is_empty());
}

#[test]
fn bad_specs_exit_non_zero_with_one_line_naming_the_field() {
    fails_naming(r#"{"kind":"pulloff","speed_m_s":-1}"#, "speed_m_s");
    fails_naming(r#"{"kind":"pulloff","sped_m_s":1e-4}"#, "sped_m_s");
    fails_naming(
        r#"{"kind":"pulloff","geometry":"sphere_wall","substrate":"glass"}"#,
        "substrate",
    );
    fails_naming(r#"{"kind":"pulloff","geometry":"cube"}"#, "cube");
    fails_naming(r#"{"kind":"teleport"}"#, "teleport");
    fails_naming(
        r#"{"kind":"pulloff","time_step_fraction":0}"#,
        "time_step_fraction",
    );
    fails_naming(
        r#"{"kind":"pulloff","material_set":"nope"}"#,
        "material_set",
    );
    fails_naming(r#"{"kind":"pulloff""#, "spec");
}

#[test]
fn scenario_example_prints_a_spec_that_runs() {
    let out = remora()
        .args(["scenario", "example", "pulloff"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["kind"], "pulloff");
    assert_eq!(v["geometry"], "sphere_pair");
    let spec = write_spec("ex.json", &String::from_utf8_lossy(&out.stdout));
    assert!(remora()
        .args(["simulate", spec.to_str().unwrap(), "--json"])
        .output()
        .unwrap()
        .status
        .success());
    let bad = remora()
        .args(["scenario", "example", "nope"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
}

#[test]
fn bench_dem_reports_its_figures() {
    let out = remora()
        .args([
            "bench",
            "dem",
            "--particles",
            "556",
            "--threads",
            "1",
            "--steps",
            "50",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in [
        "particles",
        "threads",
        "steps",
        "time_step_s",
        "contacts_per_particle",
        "particle_steps_per_s",
    ] {
        assert!(v[k].is_number(), "{k}");
    }
    assert_eq!(v["particles"], 556);
    let c = v["contacts_per_particle"].as_f64().unwrap();
    assert!(c > 2.0 && c < 3.5, "a dense resting bed: {c}");
    let bad = remora()
        .args(["bench", "dem", "--particles", "123"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
}

#[test]
fn bench_scenarios_times_each_kind_beside_the_bed() {
    let out = remora()
        .args(["bench", "scenarios", "--kinds", "pulloff", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["bed"]["particles"], 14000);
    let rows = v["scenarios"].as_array().unwrap();
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0]["kind"], "pulloff");
    assert_eq!(rows[0]["particles"], 2);
    let (rate, share) = (
        rows[0]["particle_steps_per_s"].as_f64().unwrap(),
        rows[0]["share_of_bed_rate"].as_f64().unwrap(),
    );
    let bed = v["bed"]["particle_steps_per_s"].as_f64().unwrap();
    assert!(
        rate > 0.0 && (share - rate / bed).abs() < 1e-9 * share,
        "{v}"
    );
    // the phases add up to the run, the parts of the step to no more than it
    let phases = rows[0]["phases"].as_array().unwrap();
    let names: Vec<&str> = phases
        .iter()
        .map(|p| p["phase"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["approach", "pull"], "{v}");
    let steps: u64 = phases.iter().map(|p| p["steps"].as_u64().unwrap()).sum();
    assert_eq!(steps, rows[0]["steps"].as_u64().unwrap());
    let wall: f64 = phases.iter().map(|p| p["wall_s"].as_f64().unwrap()).sum();
    let run_wall = rows[0]["wall_s"].as_f64().unwrap();
    assert!((wall - run_wall).abs() <= 1e-9 * run_wall, "{v}");
    let parts = &rows[0]["step_parts_s"];
    let sum: f64 = ["neighbor_s", "pairs_s", "walls_s", "sum_s", "integrate_s"]
        .iter()
        .map(|k| parts[*k].as_f64().unwrap())
        .sum();
    assert!(sum > 0.0 && sum <= run_wall, "{v}");
    let bad = remora()
        .args(["bench", "scenarios", "--kinds", "nope"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.contains("--kinds") && err.trim().lines().count() == 1,
        "{err}"
    );
}

#[test]
fn every_listed_kind_has_an_example_that_validates() {
    let out = remora().args(["scenario", "list"]).output().unwrap();
    let kinds = String::from_utf8_lossy(&out.stdout).to_string();
    let kinds: Vec<&str> = kinds.lines().collect();
    for k in ["pulloff", "drip_droop", "rib_drop"] {
        assert!(kinds.contains(&k), "{k} listed: {kinds:?}");
    }
    for k in kinds {
        let ex = remora().args(["scenario", "example", k]).output().unwrap();
        assert!(ex.status.success());
        let text = String::from_utf8_lossy(&ex.stdout);
        let spec =
            remora::dem::scenarios::ScenarioSpec::from_json(&text).expect("the example validates");
        assert_eq!(spec.kind(), k);
        assert!(spec.particle_count().is_some_and(|n| n >= 1));
    }
}

#[test]
fn simulate_out_writes_paraview_frames_of_particles_and_turning_walls() {
    let spec = write_spec(
        "drip-out.json",
        r#"{"kind":"drip_droop","tilt_duration_s":0.1,"hold_s":0.05,"settle_s":0.1,"steady":{"full_hold":true}}"#,
    );
    let dir = std::env::temp_dir().join(format!("remora-out-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = remora()
        .args(["simulate", spec.to_str().unwrap(), "--threads", "1"])
        .args(["--out", dir.to_str().unwrap(), "--snapshot-every", "0.04"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let result: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap();
    let n = result["performance"]["particles"].as_u64().unwrap();
    let end = result["scalars"]["simulated_s"].as_f64().unwrap();
    let pvd = std::fs::read_to_string(dir.join("remora.pvd")).unwrap();
    let mut times = Vec::new();
    let mut wall_files = std::collections::BTreeSet::new();
    let mut counts = Vec::new();
    for line in pvd.lines().filter(|l| l.starts_with("<DataSet")) {
        let attr = |k: &str| {
            let at = line.find(&format!("{k}=\"")).unwrap() + k.len() + 2;
            line[at..at + line[at..].find('"').unwrap()].to_string()
        };
        let file = attr("file");
        let text = std::fs::read_to_string(dir.join(&file)).expect("listed file exists");
        assert!(text.starts_with("<?xml") && text.trim_end().ends_with("</VTKFile>"));
        if attr("part") == "0" {
            times.push(attr("timestep").parse::<f64>().unwrap());
            // the factory pours the paste over time: a frame holds the
            // particles created by then, never more than the run's
            let at = text.find("NumberOfPoints=\"").unwrap() + 16;
            let points: u64 = text[at..at + text[at..].find('"').unwrap()]
                .parse()
                .unwrap();
            assert!(points <= n, "{file}: {points} points of {n}");
            counts.push(points);
        } else {
            assert!(text.contains("NumberOfPolys=\"2\""), "{file}: the plate");
            wall_files.insert(file);
        }
    }
    assert!(times.len() >= 6, "{times:?}");
    assert!(counts.windows(2).all(|w| w[1] >= w[0]), "{counts:?}");
    assert_eq!(
        counts.last(),
        Some(&n),
        "the last frame holds every particle"
    );
    assert_eq!(times[0], 0.0);
    assert!(times.windows(2).all(|w| w[1] > w[0]), "{times:?}");
    assert!((times.last().unwrap() - end).abs() < 1e-9, "the last state");
    assert!(
        wall_files.len() >= 3,
        "the turning plate is written as it moves"
    );
    let bad = remora()
        .args(["simulate", spec.to_str().unwrap(), "--out", "/proc/no/such"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.starts_with("error: --out") && err.lines().count() == 1,
        "{err}"
    );
}

#[test]
fn geometry_tape_exports_stl_that_inspect_reads_back_in_any_units() {
    let dir = std::env::temp_dir().join(format!("remora-geo-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let json = |args: &[&str]| -> serde_json::Value {
        let out = remora().args(args).arg("--json").output().unwrap();
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let bin = dir.join("tape.stl");
    let asc = dir.join("tape-m.stl");
    let a = json(&[
        "geometry",
        "tape",
        "--strip-depth-mm",
        "18",
        "--resolution-mm",
        "2",
        "--out",
        bin.to_str().unwrap(),
    ]);
    // 200 x 200 mm at 2 mm: 100 x 100 squares of two triangles
    assert_eq!(a["triangles"], 20000);
    assert_eq!(a["bbox_max_mm"][0], 100.0);
    let top = a["bbox_max_mm"][2].as_f64().unwrap();
    assert!(
        top > 18.0 && top <= 19.2 + 1e-9,
        "18 mm lamellae + 1.2 mm pleats: {top}"
    );
    let b = json(&["geometry", "inspect", bin.to_str().unwrap()]);
    assert_eq!(b["encoding"], "binary");
    assert_eq!(b["vertices"], 101 * 101, "shared corners welded");
    assert_eq!(
        b["boundary_edges"], 400,
        "an open sheet: only its rim is boundary"
    );
    assert!((b["area_mm2"].as_f64().unwrap() - a["area_mm2"].as_f64().unwrap()).abs() < 1e-2);
    json(&[
        "geometry",
        "tape",
        "--resolution-mm",
        "2",
        "--units",
        "m",
        "--ascii",
        "--out",
        asc.to_str().unwrap(),
    ]);
    let c = json(&["geometry", "inspect", asc.to_str().unwrap(), "--units", "m"]);
    assert_eq!(c["encoding"], "ascii");
    assert_eq!(c["bbox_min_mm"][1], -100.0);
    // bad input: one line naming what is wrong
    for (args, needle) in [
        (
            vec!["geometry", "tape", "--strip-depth-mm=-1", "--out", "x.stl"],
            "ribs.strip_depth_mm",
        ),
        (vec!["geometry", "inspect", "/no/such.stl"], "cannot read"),
    ] {
        let out = remora().args(&args).output().unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(needle) && err.lines().count() == 1,
            "{args:?}: {err}"
        );
    }
}

#[test]
fn simulate_sweep_reports_bulk_density_at_each_radius() {
    let spec = write_spec(
        "bd-sweep.json",
        r#"{"kind":"bulk_density","paste_mass_g":4}"#,
    );
    let out = remora()
        .args([
            "simulate",
            spec.to_str().unwrap(),
            "--threads",
            "1",
            "--json",
        ])
        .args(["--sweep", "particle_radius_mm=1.2,1.5"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["key"], "particle_radius_mm");
    assert_eq!(v["values"], serde_json::json!([1.2, 1.5]));
    let runs = v["results"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    let mut counts = Vec::new();
    for (r, radius) in runs.iter().zip([1.2, 1.5]) {
        assert_eq!(r["manifest"]["spec"]["particle_radius_mm"], radius);
        let rho = r["scalars"]["bulk_density_kg_m3"].as_f64().unwrap();
        let phi = r["scalars"]["solid_fraction"].as_f64().unwrap();
        // the default factory pour: a loose deposit (0.1–0.25 at 1.2–1.5 mm)
        assert!(rho > 0.0 && (0.05..0.7).contains(&phi), "{rho} {phi}");
        counts.push(r["scalars"]["particles"].as_f64().unwrap());
    }
    // the same 4 g in bigger particles: fewer of them, as (1.2/1.5)^3
    assert!(
        (counts[1] / counts[0] - (1.2f64 / 1.5).powi(3)).abs() < 0.02,
        "{counts:?}"
    );
    // a bad value is refused before anything runs
    let bad = remora()
        .args(["simulate", spec.to_str().unwrap()])
        .args(["--sweep", "particle_radius_mm=1.2,-1"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.contains("particle_radius_mm") && err.lines().count() == 1,
        "{err}"
    );
    assert!(bad.stdout.is_empty(), "nothing ran");
}

/// The paper's radii in one command, README's (about 7 minutes on 2 cores:
/// the 0.6 mm run holds 13,000 particles), from LAMMPS's loose column
/// (`examples/bulk_density_loose_column.json`; the default pour at these radii
/// is in README); in the `--ignored` set that `.ci/run` runs.
#[test]
#[ignore]
fn bulk_density_at_the_papers_radii_in_one_command() {
    let spec = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/bulk_density_loose_column.json"
    );
    let out = remora()
        .args(["simulate", spec, "--json"])
        .args(["--sweep", "particle_radius_mm=0.6,0.8,1.0,1.2,1.5"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let runs = v["results"].as_array().unwrap();
    assert_eq!(runs.len(), 5);
    let mut line = Vec::new();
    for r in runs {
        let s = &r["scalars"];
        let rho = s["bulk_density_kg_m3"].as_f64().unwrap();
        let phi = s["solid_fraction"].as_f64().unwrap();
        assert!(
            (0.25..0.64).contains(&phi),
            "a cohesive loose packing: {phi}"
        );
        assert_eq!(s["overflowing_particles"], 0.0);
        line.push(format!("{rho:.0}"));
    }
    eprintln!(
        "bulk density (kg/m³) at 0.6, 0.8, 1.0, 1.2, 1.5 mm: {}",
        line.join(", ")
    );
}

#[test]
fn every_scenario_file_in_examples_validates_at_both_fidelities() {
    let mut seen = 0;
    for e in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/examples")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "json") {
            continue;
        }
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
        if p.to_str().unwrap().ends_with("-model.json") {
            // a model (`study run --model`): its keys on the rib test's example
            let mut rib: serde_json::Value =
                serde_json::from_str(include_str!("../examples/rib_drop.json")).unwrap();
            for (k, x) in v.as_object().unwrap() {
                rib[k] = x.clone();
            }
            remora::dem::scenarios::ScenarioSpec::from_json(&rib.to_string())
                .unwrap_or_else(|e| panic!("{} on rib_drop.json: {e}", p.display()));
            continue;
        }
        if v.get("kind").is_none() {
            continue; // a study, not a scenario
        }
        for fidelity in ["quick", "paper"] {
            v["fidelity"] = serde_json::json!(fidelity);
            let spec = remora::dem::scenarios::ScenarioSpec::from_json(&v.to_string())
                .unwrap_or_else(|e| panic!("{} ({fidelity}): {e}", p.display()));
            assert!(spec.particle_count().is_some_and(|n| n >= 1));
        }
        seen += 1;
    }
    assert!(seen >= 7, "{seen} scenario examples");
}

/// Runs `remora simulate SPEC --json --threads 1 ARGS`; the result's JSON.
fn simulate_json(spec: &std::path::Path, args: &[&str]) -> serde_json::Value {
    let out = remora()
        .args([
            "simulate",
            spec.to_str().unwrap(),
            "--json",
            "--threads",
            "1",
        ])
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

#[test]
fn a_saved_settled_bed_continues_bit_for_bit_and_serves_branches() {
    const DRIP: &str = r#""kind":"drip_droop","paste_mass_g":1.5,"tilt_duration_s":0.1,"hold_s":0.05,"settle_s":0.15,"steady":{"full_hold":true}"#;
    let spec = write_spec("state-drip.json", &format!("{{{DRIP}}}"));
    let state = spec.with_file_name("drip.state");
    let _ = std::fs::remove_file(&state);
    let whole = simulate_json(&spec, &[]);
    let saving = simulate_json(&spec, &["--save-state", state.to_str().unwrap()]);
    let bytes = std::fs::read(&state).expect("the state file");
    assert!(bytes.starts_with(b"RMRSTATE"), "magic");
    let resumed = simulate_json(&spec, &["--from-state", state.to_str().unwrap()]);
    // saving disturbs nothing; continuing the bed is the unbroken run, bit for bit
    for r in [&saving, &resumed] {
        assert_eq!(r["scalars"], whole["scalars"]);
        assert_eq!(r["series"], whole["series"]);
    }
    assert!(whole["manifest"].get("started_from").is_none());
    let from = resumed["manifest"]["started_from"].as_str().unwrap();
    assert!(from.contains("settled `drip_droop` bed"), "{from}");
    // one settle, many branches: the hold swept from the same bed (with
    // Table 1 nothing drips at any tilt, so the tilt would show nothing)
    let state_arg = state.to_str().unwrap();
    let sweep = simulate_json(
        &spec,
        &["--from-state", state_arg, "--sweep", "hold_s=0.02,0.05"],
    );
    let runs = sweep["results"].as_array().unwrap();
    assert_eq!(
        runs[1]["scalars"], whole["scalars"],
        "hold 0.05 s is the saved run"
    );
    let (short, long) = (&runs[0]["scalars"], &whole["scalars"]);
    assert_eq!(short["settle_end_s"], long["settle_end_s"]);
    let d = long["simulated_s"].as_f64().unwrap() - short["simulated_s"].as_f64().unwrap();
    assert!(
        (d - 0.03).abs() < 1e-3,
        "the short branch held 0.03 s less: {d}"
    );

    // what a branch may not change is refused, naming it, before anything runs
    let refused = |body: &str, needle: &str| {
        let other = write_spec("state-other.json", body);
        let out = remora()
            .args(["simulate", other.to_str().unwrap(), "--json"])
            .args(["--from-state", state.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(!out.status.success(), "{body} must be refused");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
        assert!(err.contains(needle), "`{needle}` in: {err}");
    };
    refused(
        &format!("{{{DRIP},\"seed\":2}}"),
        "from_state: the bed settled with seed = 1, this spec has 2",
    );
    refused(
        r#"{"kind":"bulk_density"}"#,
        "is the settled stage of a `drip_droop` run",
    );
    refused(
        r#"{"kind":"pulloff","geometry":"sphere_pair"}"#,
        "has no settled bed to continue",
    );
    let not_state = write_spec("not.state", "{}");
    let out = remora()
        .args(["simulate", spec.to_str().unwrap(), "--from-state"])
        .arg(&not_state)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a Remora state file"));
    // --save-state keeps one run's bed
    let out = remora()
        .args([
            "simulate",
            spec.to_str().unwrap(),
            "--sweep",
            "tilt_deg=30,90",
        ])
        .args(["--save-state", state.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--save-state"));
}

#[test]
fn a_sweep_writes_whole_numbers_as_integers_and_refuses_a_non_numeric_key() {
    // series_points takes whole numbers: the sweep's patcher writes 40, not 40.0
    let spec = write_spec(
        "sweep-int.json",
        r#"{"kind":"pulloff","geometry":"sphere_pair","speed_m_s":1e-4}"#,
    );
    let v = simulate_json(&spec, &["--sweep", "series_points=40,60"]);
    assert_eq!(v["results"][1]["manifest"]["spec"]["series_points"], 60);
    let out = remora()
        .args([
            "simulate",
            spec.to_str().unwrap(),
            "--sweep",
            "substrate=1,2",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("`substrate` holds a string in the spec, not a number"),
        "{err}"
    );
}

/// The scalars `keys` of the analytic plate's run `a` and the STL's `b` agree
/// to 1e-6 (relative; absolute below 1e-3).
fn same_scalars(a: &serde_json::Value, b: &serde_json::Value, keys: &[&str]) {
    for k in keys {
        let (x, y) = (
            a["scalars"][k].as_f64().unwrap(),
            b["scalars"][k].as_f64().unwrap(),
        );
        assert!(
            (x - y).abs() <= 1e-6 * x.abs().max(1e-3),
            "{k}: plate {x}, stl {y}"
        );
    }
}

/// A 30 × 30 mm plate as a binary STL in mm, off the origin and raised (the
/// substrate is placed by its footprint and lowest point).
fn plate_stl(dir: &std::path::Path) -> std::path::PathBuf {
    let m = remora::dem::walls::mesh::grid_plane(0.085, 0.115, 0.035, 0.065, 0.007, 3, 3);
    let p = dir.join("plate.stl");
    std::fs::write(&p, m.to_stl_binary_scaled(1e3)).unwrap();
    p
}

#[test]
fn a_users_stl_is_a_drip_tests_substrate_and_a_flat_one_drips_as_the_plate_does() {
    let plate = write_spec("drip_plate.json", r#"{"kind":"drip_droop"}"#);
    let dir = plate.parent().unwrap().to_path_buf();
    plate_stl(&dir);
    let stl = write_spec(
        "drip_stl.json",
        r#"{"kind":"drip_droop","surface":{"type":"stl","path":"plate.stl","units":"mm"}}"#,
    );
    let (a, b) = (simulate_json(&plate, &[]), simulate_json(&stl, &[]));
    // the same plate, as triangles: the same test to rounding
    same_scalars(
        &a,
        &b,
        &[
            "residual_mass_g",
            "particles",
            "droop_length_mm",
            "settle_end_s",
            "simulated_s",
        ],
    );
    // the manifest keeps the file's name beside its bytes
    let surface = &b["manifest"]["spec"]["surface"];
    assert_eq!(surface["type"], "stl");
    assert_eq!(surface["path"], "plate.stl");
    assert!(surface["data_base64"].as_str().unwrap().len() > 100);

    // what is wrong with a file is said in one line, naming the field
    for (body, needle) in [
        (
            r#"{"kind":"drip_droop","surface":{"type":"stl","path":"nope.stl"}}"#,
            "surface.path: cannot read",
        ),
        (
            r#"{"kind":"drip_droop","surface":{"type":"stl","path":"plate.stl","units":"m"}}"#,
            "surface.units",
        ),
        (
            r#"{"kind":"rib_drop","surface":{"type":"st1","path":"plate.stl"}}"#,
            "surface: must be",
        ),
    ] {
        let spec = write_spec("drip_bad.json", body);
        let out = remora()
            .args(["simulate", spec.to_str().unwrap()])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{body}: {err}");
        assert!(
            err.contains(needle) && err.lines().count() == 1,
            "{body}: {err}"
        );
    }
}

#[test]
fn a_users_stl_is_the_lower_plate_of_the_plates_pulloff() {
    let flat = write_spec(
        "plates_flat.json",
        r#"{"kind":"pulloff","geometry":"plates","plate_mm":[30,30],"speed_m_s":0.01,"substrate":"galvanized_steel"}"#,
    );
    let dir = flat.parent().unwrap().to_path_buf();
    plate_stl(&dir);
    let stl = write_spec(
        "plates_stl.json",
        r#"{"kind":"pulloff","geometry":"plates","speed_m_s":0.01,"substrate":"galvanized_steel",
            "surface":{"type":"stl","path":"plate.stl","units":"mm"}}"#,
    );
    let (a, b) = (simulate_json(&flat, &[]), simulate_json(&stl, &[]));
    // the 30 mm plate as triangles (its footprint sets the upper plate): the
    // same test to rounding
    same_scalars(
        &a,
        &b,
        &[
            "peak_force_n",
            "tensile_strength_pa",
            "layer_m",
            "particles",
            "upper_mass_fraction",
            "settle_end_s",
        ],
    );
    assert_eq!(b["manifest"]["spec"]["surface"]["path"], "plate.stl");
    for (body, needle) in [
        (
            r#"{"kind":"pulloff","surface":{"type":"stl","path":"plate.stl","units":"mm"}}"#,
            "surface: applies to `plates` only",
        ),
        (
            r#"{"kind":"pulloff","geometry":"plates","layer_mm":0.5,"surface":{"type":"stl","path":"plate.stl","units":"mm"}}"#,
            "layer_mm: must be at least one particle diameter",
        ),
    ] {
        let spec = write_spec("plates_bad.json", body);
        let out = remora()
            .args(["simulate", spec.to_str().unwrap()])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{body}: {err}");
        assert!(
            err.contains(needle) && err.lines().count() == 1,
            "{body}: {err}"
        );
    }
}
