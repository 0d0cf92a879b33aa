//! `remora calibrate`: a user's calibration from a recordings file, its
//! JSON and report, a resumed state; bad arguments exit 1 with one line.

use remora::calib::params;
use remora::dem::scenarios::ScenarioSpec;
use remora::dem::world::RunControl;
use serde_json::{json, Value};
use std::path::Path;
use std::process::Command;

const GAMMA: &str = "pair.polymer/polymer.jkr_surface_energy_j_m2";

fn remora(args: &[&str], dir: &Path) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_remora"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn tempdir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("remora-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A sphere-pair pull-off recorded at γ = 2.5: the engine's pull branch on
/// 120 points, plus a tare and white noise of 0.2 mN (a fixed pseudo-random
/// sequence).
fn write_recording(dir: &Path) {
    let mut s = json!({"kind": "pulloff", "geometry": "sphere_pair"});
    params::set_number(&mut s, GAMMA, 2.5).unwrap();
    let res = ScenarioSpec::from_value(s)
        .unwrap()
        .run(1, &mut RunControl::default())
        .unwrap();
    let x: Vec<f64> = res.series["separation_m"]
        .values
        .iter()
        .map(|m| m * 1e3)
        .collect();
    let f = &res.series["force_n"].values;
    let k0 = (0..x.len()).min_by(|a, b| x[*a].total_cmp(&x[*b])).unwrap();
    let (xa, xb) = (x[k0], x[x.len() - 1]);
    let mut state = 12345u64;
    let mut noise = || {
        // the sum of 12 uniforms, centred: close to a standard normal
        (0..12)
            .map(|_| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (state >> 11) as f64 / (1u64 << 53) as f64
            })
            .sum::<f64>()
            - 6.0
    };
    let mut xs = Vec::new();
    let mut vs = Vec::new();
    for i in 0..120 {
        let v = xa + (xb - xa) * (i as f64 + 0.5) / 120.0;
        let j = (k0..x.len() - 1).find(|&j| x[j + 1] >= v).unwrap();
        let t = ((v - x[j]) / (x[j + 1] - x[j])).clamp(0.0, 1.0);
        xs.push(v);
        vs.push(f[j] + t * (f[j + 1] - f[j]) + 3e-4 + 2e-4 * noise());
    }
    let rec = json!({
        "format": "remora.recording/1", "id": "pair-1",
        "scenario": {"kind": "pulloff", "geometry": "sphere_pair"},
        "channels": {"force_n": {"displacement_mm": xs, "values": vs}},
        "scalars": {"peak_force_n": res.scalars["peak_force_n"]}
    });
    std::fs::write(dir.join("pair.json"), rec.to_string()).unwrap();
}

#[test]
fn a_calibration_gives_its_estimate_interval_fit_report_and_resumes() {
    let d = tempdir("calib-cli");
    write_recording(&d);
    let free = format!("{GAMMA}=1:12");
    let args = [
        "calibrate",
        "--recordings",
        "pair.json",
        "--free",
        &free,
        "--json",
        "--report",
        "rep",
        "--state",
        "state.json",
    ];
    let (code, out, err) = remora(&args, &d);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    let p = &v["parameters"][0];
    assert_eq!(p["name"], GAMMA);
    let (lo, hi) = (
        p["interval90"][0].as_f64().unwrap(),
        p["interval90"][1].as_f64().unwrap(),
    );
    assert!(lo <= 2.5 && 2.5 <= hi && hi / lo < 1.5, "{p}");
    assert!(p["estimate"].as_f64().unwrap() > lo);
    assert_eq!(p["prior"]["kind"], "uniform");
    assert_eq!(p["informed"], true);
    let r = &v["recordings"][0];
    assert_eq!(r["id"], "pair-1");
    for k in ["white", "ar1_rho", "drift", "tare", "offset_s"] {
        assert!(r["noise"][k].is_number(), "noise.{k}: {r}");
    }
    assert!(r["rmse"].as_f64().unwrap() < 1e-3, "{r}");
    assert!(r["nll"].is_number());
    let runs = v["dem_runs"].as_u64().unwrap();
    assert!((6..=14).contains(&runs), "{runs} runs");
    assert!(v["wall_s"].is_number() && v["converged"].is_boolean());
    // the peak is read off the force curve: said, not counted twice
    let notes = v["notes"].as_array().unwrap();
    assert!(notes
        .iter()
        .any(|n| n.as_str().unwrap().contains("not counted twice")));
    // the report: Markdown and its plots
    let md = std::fs::read_to_string(d.join("rep/report.md")).unwrap();
    assert!(md.contains(GAMMA) && md.contains("90 % interval"), "{md}");
    let svgs: Vec<_> = std::fs::read_dir(d.join("rep"))
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().extension().is_some_and(|x| x == "svg"))
        .collect();
    assert!(svgs.len() >= 2, "{} plots", svgs.len());
    for s in &svgs {
        let t = std::fs::read_to_string(s.path()).unwrap();
        assert!(t.starts_with("<svg") && t.trim_end().ends_with("</svg>"));
    }
    // resumed from its finished state: no run again, the same answer
    let (code, out2, err2) = remora(&args, &d);
    assert_eq!(code, 0, "{err2}");
    assert!(err2.contains("resuming"), "{err2}");
    assert!(!err2.contains("  run "), "{err2}");
    let v2: Value = serde_json::from_str(&out2).unwrap();
    // (the state is JSON: its numbers come back to within a few ulps)
    let a = &v2["parameters"][0];
    for k in 0..2 {
        let (x, y) = (
            a["interval90"][k].as_f64().unwrap(),
            p["interval90"][k].as_f64().unwrap(),
        );
        assert!((x - y).abs() < 1e-6 * y, "{a} vs {p}");
    }
    assert_eq!(v2["dem_runs"], v["dem_runs"]);
}

#[test]
fn bad_arguments_exit_1_with_one_line() {
    let d = tempdir("calib-cli-bad");
    write_recording(&d);
    let free = format!("{GAMMA}=1:12");
    for (args, says) in [
        (vec!["--recordings", "pair.json"], "--free NAME=LOW:HIGH"),
        (
            vec!["--recordings", "pair.json", "--free", "gamma"],
            "NAME=LOW:HIGH",
        ),
        (
            vec![
                "--recordings",
                "pair.json",
                "--free",
                "pair.polymer/unobtainium.static_friction=0.1:1",
            ],
            "unobtainium",
        ),
        (
            vec![
                "--recordings",
                "pair.json",
                "--free",
                "pair.polymer/polymer.static_friction=0.9:0.1",
            ],
            "must be below",
        ),
        (
            vec![
                "--recordings",
                "pair.json",
                "--free",
                &free,
                "--budget-runs",
                "2",
            ],
            "--budget-runs 2",
        ),
        (
            vec![
                "--recordings",
                "pair.json",
                "--free",
                &free,
                "--prior",
                "particle_radius_mm=uniform",
            ],
            "not a free parameter",
        ),
        (
            vec![
                "--recordings",
                "pair.json",
                "--free",
                &free,
                "--prior",
                &format!("{GAMMA}=lognormal:40:0.3"),
            ],
            "outside the free range",
        ),
        (
            vec!["--recordings", "missing.json", "--free", &free],
            "missing.json",
        ),
        (
            vec!["radius", "--recordings", "pair.json"],
            "pair-1: a pulloff recording; the radius flow reads bulk-density recordings",
        ),
        (
            vec!["contacts", "--recordings", "pair.json"],
            "the contacts flow reads drip-test recordings",
        ),
        (
            vec!["radius", "--recordings", "pair.json", "--free", &free],
            "--free does not apply to the radius flow",
        ),
        (
            vec!["contacts", "--recordings", "pair.json", "--radii", "1.0"],
            "--radii does not apply to the contacts flow",
        ),
        (
            vec!["contacts", "--recordings", "pair.json", "--set", "gamma"],
            "--set `gamma`: write NAME=VALUE",
        ),
        (
            vec!["--recordings", "pair.json", "--free", &free, "--set", "a=1"],
            "--set belongs to the radius and contacts flows",
        ),
        (
            vec!["--recordings", "pair.json", "--free", &free, "--beds", "2"],
            "--beds: cannot share settled beds: pair-1: a `pulloff` run has no settled bed",
        ),
        (
            vec!["radius", "--recordings", "pair.json", "--beds", "2"],
            "--beds does not apply to the radius flow",
        ),
    ] {
        let mut a = vec!["calibrate"];
        a.extend(args.iter().copied());
        let (code, out, err) = remora(&a, &d);
        assert_eq!(code, 1, "{a:?}: {out} {err}");
        assert!(err.contains(says), "{a:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{a:?}: {err}");
    }
}

/// Two drip tests on steel made by the engine (seeds 901, 902) and read by
/// a balance with 2 mg of noise; the scalar is the balance's last reading.
fn write_drip_recordings(dir: &Path) {
    let mut state = 99u64;
    let mut noise = move || {
        (0..12)
            .map(|_| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (state >> 11) as f64 / (1u64 << 53) as f64
            })
            .sum::<f64>()
            - 6.0
    };
    for k in 1..=2 {
        let s = json!({"kind": "drip_droop", "substrate": "galvanized_steel", "seed": 900 + k});
        let res = ScenarioSpec::from_value(s)
            .unwrap()
            .run(1, &mut RunControl::default())
            .unwrap();
        let m = &res.series["residual_mass_g"];
        let v: Vec<f64> = m
            .values
            .iter()
            .map(|x| (x + 0.002 * noise()).max(0.0))
            .collect();
        let rec = json!({
            "format": "remora.recording/1", "id": format!("droop-{k}"),
            "scenario": {"kind": "drip_droop", "substrate": "galvanized_steel"},
            "channels": {"residual_mass_g": {"t_s": m.t_s, "values": v}},
            "scalars": {"residual_mass_g": v.last().unwrap()}
        });
        std::fs::write(dir.join(format!("droop-{k}.json")), rec.to_string()).unwrap();
    }
}

#[test]
fn the_contacts_flow_gives_a_verdict_per_substrate_a_report_and_resumes() {
    let d = tempdir("calib-cli-contacts");
    write_drip_recordings(&d);
    let args = [
        "calibrate",
        "contacts",
        "--recordings",
        "droop-1.json",
        "droop-2.json",
        "--replicates",
        "1",
        "--json",
        "--report",
        "rep",
        "--state",
        "state.json",
    ];
    let (code, out, err) = remora(&args, &d);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["flow"], "contacts");
    assert_eq!(v["observable"], "residual_mass_g");
    assert_eq!(v["dem_runs"], 1);
    assert!(v["wall_s"].is_number());
    let row = &v["substrates"][0];
    assert_eq!(row["substrate"], "galvanized_steel");
    // (whether it is within noise is tests/calib_flows.rs's matter; here
    // the verdict follows the interval it prints)
    let di = &row["difference"]["interval90"];
    let holds0 = di[0].as_f64().unwrap() <= 0.0 && 0.0 <= di[1].as_f64().unwrap();
    let want = if holds0 { "within_noise" } else { "outside" };
    assert_eq!(row["verdict"], want, "{row}");
    assert_eq!(row["measured"]["n"], 2);
    for k in ["measured", "simulated"] {
        assert!(row[k]["interval90"][1].as_f64() >= row[k]["interval90"][0].as_f64());
    }
    // one replicate: said
    let notes = v["notes"].as_array().unwrap();
    assert!(notes
        .iter()
        .any(|n| n.as_str().unwrap().contains("one replicate")));
    let md = std::fs::read_to_string(d.join("rep/report.md")).unwrap();
    assert!(
        md.contains("galvanized_steel") && md.contains("| verdict |"),
        "{md}"
    );
    let svg = std::fs::read_to_string(d.join("rep/contacts.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    // resumed: nothing runs again, the same verdict
    let (code, out2, err2) = remora(&args, &d);
    assert_eq!(code, 0, "{err2}");
    assert!(
        err2.contains("resuming") && err2.contains("0 DEM run(s) to do"),
        "{err2}"
    );
    let v2: Value = serde_json::from_str(&out2).unwrap();
    assert_eq!(v2["substrates"][0]["verdict"], row["verdict"]);
}
