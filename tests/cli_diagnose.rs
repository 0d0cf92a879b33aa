//! `remora diagnose` end to end: recordings written as files, the base
//! model from a DEM run of their scenario, the JSON contract, and bad input
//! refused with one line naming the file and field.

mod common;

use serde_json::{json, Value};
use std::process::Command;

fn tempdir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("remora-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A drip test on steel as a file (`common::drip_recording`).
fn write_recording(
    dir: &std::path::Path,
    id: &str,
    seed: u64,
    loss: &dyn Fn(f64) -> f64,
) -> std::path::PathBuf {
    let p = dir.join(format!("{id}.json"));
    std::fs::write(&p, common::drip_recording(id, seed, loss).to_string()).unwrap();
    p
}

/// The three drip recordings of `common::drips_every` (read `per_s` times a
/// second) as files `drips-K.json` in `dir`.
fn write_drips(dir: &std::path::Path, per_s: i32) -> Vec<std::path::PathBuf> {
    (0..3u64)
        .map(|k| {
            let p = dir.join(format!("drips-{k}.json"));
            std::fs::write(&p, common::drips_every(k, per_s).to_string()).unwrap();
            p
        })
        .collect()
}

fn remora(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_remora"))
        .args(args)
        .output()
        .unwrap()
}

/// Runs `remora ARGS`, which must fail with one line on stderr; that line.
fn refused(args: &[&str]) -> String {
    let out = remora(args);
    assert!(!out.status.success(), "{args:?} succeeded");
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    err
}

fn diagnose_json(files: &[std::path::PathBuf], report: Option<&std::path::Path>) -> Value {
    let report = report.map(|r| r.display().to_string());
    let mut args = vec![
        "diagnose",
        "--json",
        "--bootstrap",
        "49",
        "--budget-runs",
        "1",
        "--recordings",
    ];
    let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
    args.extend(names.iter().map(String::as_str));
    if let Some(r) = &report {
        args.extend(["--report", r.as_str()]);
    }
    let out = remora(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn a_hidden_drip_is_located_and_named_and_a_null_is_left_alone() {
    let d = tempdir("diagnose-cli");
    // three drips of 40-70 mg in each recording, at different times
    let files = write_drips(&d, 1);
    let report = d.join("report");
    let v = diagnose_json(&files, Some(&report));
    for key in [
        "verdict",
        "mismatch",
        "missing_physics",
        "confounded_with",
        "calibrated_parameters",
        "fit_before",
        "fit_after",
        "dem_runs",
        "wall_s",
    ] {
        assert!(v.get(key).is_some(), "no `{key}` in {v}");
    }
    for key in ["located", "p_value", "where"] {
        assert!(v["mismatch"].get(key).is_some(), "no mismatch.{key}");
    }
    for key in ["rmse", "heldout_rmse", "nll"] {
        assert!(
            v["fit_before"][key].is_number() && v["fit_after"][key].is_number(),
            "fit.{key}"
        );
    }
    assert_eq!(v["verdict"], "identified", "{v:#}");
    assert_eq!(v["missing_physics"][0]["name"], "bond_rupture");
    let w = &v["mismatch"]["where"][0];
    assert_eq!(w["observable"], "residual_mass_g");
    assert!(
        w["effect_sigma"].as_f64().unwrap() < 0.0,
        "a loss is negative: {w}"
    );
    assert!(v["fit_after"]["rmse"].as_f64() < v["fit_before"]["rmse"].as_f64());
    assert_eq!(v["dem_runs"], 1);
    // the report: the verdict and the physics found, one residual plot per
    // recording with the model after the fix, the same on one HTML page
    let md = std::fs::read_to_string(report.join("report.md")).unwrap();
    assert!(md.contains("**Verdict: `identified`.**"), "{md}");
    assert!(md.contains("| `bond_rupture` |"), "{md}");
    // what the saved model leaves out: the found physics, with why (here
    // --budget-runs 1 leaves no runs for the creep's DEM refit)
    assert!(md.contains("## The model it leaves"), "{md}");
    assert!(
        md.contains("| `bond_rupture` | its DEM counterpart (the paste's creep"),
        "{md}"
    );
    let html = std::fs::read_to_string(report.join("report.html")).unwrap();
    assert!(html.contains("<strong>Verdict: <code>identified</code>.</strong>"));
    assert_eq!(html.matches("<svg ").count(), 3, "one plot per recording");
    for k in 0..3 {
        let name = format!("residual-{k:02}-drips-{k}.svg");
        assert!(md.contains(&format!("]({name})")), "{md}");
        let svg = std::fs::read_to_string(report.join(&name)).unwrap();
        assert!(svg.starts_with("<svg ") && svg.trim_end().ends_with("</svg>"));
        // residual dots, the recalibrated base (dashed) and the model after the fix
        assert_eq!(svg.matches("<polyline").count(), 2, "{svg}");
        assert!(svg.matches("<circle").count() > 300);
    }

    let nulls: Vec<_> = (0..3u64)
        .map(|k| write_recording(&d, &format!("null-{k}"), 50 + k, &|_| 0.0))
        .collect();
    let null_report = d.join("null-report");
    let v = diagnose_json(&nulls, Some(&null_report));
    assert_eq!(v["verdict"], "no_mismatch", "{v:#}");
    assert_eq!(v["mismatch"]["located"], false);
    assert_eq!(v["missing_physics"], json!([]));
    let md = std::fs::read_to_string(null_report.join("report.md")).unwrap();
    assert!(md.contains("**Verdict: `no_mismatch`.**"), "{md}");
    assert!(!md.contains("## Missing physics"));
    let svg = std::fs::read_to_string(null_report.join("residual-00-null-0.svg")).unwrap();
    assert_eq!(svg.matches("<polyline").count(), 1, "nothing added: {svg}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_input_is_refused_with_one_line_naming_the_file_and_field() {
    let d = tempdir("diagnose-cli-bad");
    // a pull-off recording has no mass series
    let root = env!("CARGO_MANIFEST_DIR");
    let out = remora(&[
        "diagnose",
        "--recordings",
        &format!("{root}/examples/recordings/plates-r1.json"),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("scenario.kind"), "{err}");

    let rec = write_recording(&d, "r", 1, &|_| 0.0);
    let model = d.join("model.json");
    std::fs::write(&model, r#"{"tilt_deg": "ninety"}"#).unwrap();
    let out = remora(&[
        "diagnose",
        "--model",
        model.to_str().unwrap(),
        "--recordings",
        rec.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("model.json") && err.contains("tilt_deg"),
        "{err}"
    );

    let out = remora(&[
        "diagnose",
        "--bootstrap",
        "5",
        "--recordings",
        rec.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--bootstrap"));

    // a model to save into a folder that is not there: refused before any run
    let err = refused(&[
        "diagnose",
        "--save-model",
        "/nonexistent/remora/model.json",
        "--recordings",
        rec.to_str().unwrap(),
    ]);
    assert!(
        err.contains("--save-model") && err.contains("no folder"),
        "{err}"
    );
    // recordings of two material sets leave no one model to save
    let mut other = common::drip_recording("other", 2, &|_| 0.0);
    other["scenario"]["contact_model"] = json!({"normal": "hertz"});
    let other_file = d.join("other.json");
    std::fs::write(&other_file, other.to_string()).unwrap();
    let err = refused(&[
        "diagnose",
        "--save-model",
        d.join("m.json").to_str().unwrap(),
        "--recordings",
        rec.to_str().unwrap(),
        other_file.to_str().unwrap(),
    ]);
    assert!(err.contains("differ in `contact_model`"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_saved_model_carries_the_recalibrated_energy_and_reads_back_as_a_model() {
    use remora::dem::materials::{MaterialSet, PASTE};
    let d = tempdir("diagnose-save");
    // a paste that barely holds on steel: the recordings move with that
    // pair's energy (a quarter of it lets paste go), not with the paste's own
    let mut set = MaterialSet::paper_table_1();
    set.interaction_mut(PASTE, "galvanized_steel")
        .unwrap()
        .jkr_surface_energy_j_m2 = 0.3;
    let model = d.join("weak.json");
    std::fs::write(&model, json!({ "material_set": set }).to_string()).unwrap();
    let recs: Vec<_> = (0..2u64)
        .map(|k| write_recording(&d, &format!("flat-{k}"), 70 + k, &|_| 0.0))
        .collect();
    let saved = d.join("saved.json");
    let mut args: Vec<String> = [
        "diagnose",
        "--json",
        "--bootstrap",
        "49",
        "--budget-runs",
        "3",
    ]
    .map(String::from)
    .to_vec();
    args.extend([
        "--model".into(),
        model.display().to_string(),
        "--save-model".into(),
        saved.display().to_string(),
        "--recordings".into(),
    ]);
    args.extend(recs.iter().map(|r| r.display().to_string()));
    let out = remora(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("1 recalibrated parameter(s) written"), "{err}");
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["verdict"], "no_mismatch", "{v:#}");
    let steel = format!("pair.{PASTE}/galvanized_steel.jkr_surface_energy_j_m2");
    let own = format!("pair.{PASTE}/{PASTE}.jkr_surface_energy_j_m2");
    let cal = &v["calibrated_parameters"];
    assert_eq!(cal[&steel]["sensitive"], true, "{cal}");
    assert_eq!(cal[&own]["sensitive"], false, "{cal}");
    // recordings at the base model recalibrate it to itself, within noise
    let est = cal[&steel]["value"].as_f64().unwrap();
    assert!((est - 0.3).abs() < 0.03, "{est}");
    let am = &v["augmented_model"];
    assert_eq!(am["written"][&steel].as_f64(), Some(est));
    assert_eq!(am["not_written"][0]["name"], own.as_str(), "{am}");
    // the file is the model as scenario keys: the set inline with the estimate
    let file: Value = serde_json::from_slice(&std::fs::read(&saved).unwrap()).unwrap();
    assert_eq!(file, am["model"]);
    let back: MaterialSet = serde_json::from_value(file["material_set"].clone()).unwrap();
    let i = back.interaction(PASTE, "galvanized_steel").unwrap();
    assert_eq!(i.jkr_surface_energy_j_m2, est);
    assert_eq!(
        back.interaction(PASTE, PASTE)
            .unwrap()
            .jkr_surface_energy_j_m2,
        4.57
    );
    // and `--model` takes it back
    let out = remora(&[
        "diagnose",
        "--bootstrap",
        "19",
        "--budget-runs",
        "1",
        "--model",
        saved.to_str().unwrap(),
        "--recordings",
        recs[0].to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// Concealed creep, found and modelled in the DEM: three drip tests whose
/// paste really creeps (DEM runs of the creep's families with τ = 20 ms, at
/// another speedup and other seeds than the diagnosis runs, with a load
/// cell's noise), diagnosed as a user would. The loss is located and named,
/// the DEM refit gives τ back inside its interval, the rescaling check
/// passes, and the saved model, run again, keeps what the recordings keep.
/// About 4 minutes on 2 cores.
#[test]
#[ignore]
fn a_concealed_creep_is_refitted_in_the_dem_and_the_saved_model_reproduces_it() {
    let d = tempdir("diagnose-creep");
    let truth = 0.02;
    let scenario = common::drip_scenario();
    let simulate = |spec: Value, name: &str| common::spawn_simulate(&d, spec, name);
    let files: Vec<_> = common::creep_recordings(&d, truth)
        .into_iter()
        .map(|rec| {
            let p = d.join(format!("{}.json", rec["id"].as_str().unwrap()));
            std::fs::write(&p, rec.to_string()).unwrap();
            p
        })
        .collect();
    let saved = d.join("model.json");
    let mut args = vec!["diagnose", "--json", "--bootstrap", "49", "--recordings"];
    let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
    args.extend(names.iter().map(String::as_str));
    let saved_arg = saved.display().to_string();
    args.extend(["--save-model", saved_arg.as_str()]);
    let out = remora(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["verdict"], "identified", "{v:#}");
    assert!(v["mismatch"]["located"].as_bool().unwrap());
    let tau = common::check_creep_refit(&v, truth);
    let r = &v["dem_refit"];
    let runs = v["dem_runs"].as_u64().unwrap();
    assert!(
        runs <= 150 && runs >= r["dem_runs"].as_u64().unwrap(),
        "{runs}"
    );
    assert!(v["wall_s"].as_f64().unwrap() < 600.0);
    // the saved model: the creep with its speedup; run again on a new seed,
    // it keeps about what the recordings keep at the end of the hold
    let m: Value = serde_json::from_str(&std::fs::read_to_string(&saved).unwrap()).unwrap();
    assert_eq!(m["contact_model"]["neck"]["relaxation_time_s"], tau);
    assert_eq!(m["creep_speedup"], r["creep_speedup"]);
    let mut again = scenario.clone();
    for (k, x) in m.as_object().unwrap() {
        again[k] = x.clone();
    }
    again["seed"] = json!(11);
    let rerun: Value =
        serde_json::from_slice(&simulate(again, "again").wait_with_output().unwrap().stdout)
            .unwrap();
    let kept = rerun["scalars"]["residual_mass_g"].as_f64().unwrap();
    let recorded: Vec<f64> = files
        .iter()
        .map(|f| {
            let rec: Value = serde_json::from_str(&std::fs::read_to_string(f).unwrap()).unwrap();
            let y = rec["channels"]["residual_mass_g"]["values"]
                .as_array()
                .unwrap()
                .clone();
            y[y.len() - 10..]
                .iter()
                .map(|x| x.as_f64().unwrap())
                .sum::<f64>()
                / 10.0
        })
        .collect();
    let mean = recorded.iter().sum::<f64>() / 3.0;
    assert!(mean < 1.5, "the recordings lost paste: {recorded:?}");
    eprintln!("the saved model keeps {kept:.3} g; the recordings {recorded:?}");
    assert!(
        (kept - mean).abs() < 0.25,
        "kept {kept} g vs recorded {recorded:?}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// A load cell read at 10 Hz is diagnosed on its 1 s means: the drips are
/// named as at 1 Hz, and the noise report says how many readings it took.
#[test]
fn a_load_cell_read_at_ten_hertz_is_diagnosed_on_its_one_second_means() {
    let d = tempdir("diagnose-10hz");
    let files = write_drips(&d, 10);
    let report = d.join("report");
    let v = diagnose_json(&files, Some(&report));
    assert_eq!(v["verdict"], "identified", "{v:#}");
    assert_eq!(v["missing_physics"][0]["name"], "bond_rupture");
    for n in v["noise"].as_array().unwrap() {
        assert_eq!(n["recorded_readings"], 3301, "{n}");
        assert_eq!(n["readings"], 331, "{n}");
    }
    let md = std::fs::read_to_string(report.join("report.md")).unwrap();
    assert!(md.contains("| 331 (1 s means of 3301) |"), "{md}");
    let _ = std::fs::remove_dir_all(&d);
}
