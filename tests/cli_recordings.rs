//! `remora recordings check`: recordings files read as a user writes them;
//! a bad file exits non-zero with one line naming the file, line and field.

use std::path::Path;
use std::process::Command;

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

#[test]
fn json_and_csv_recordings_are_checked_and_converted() {
    let d = tempdir("rec-cli");
    std::fs::write(
        d.join("pull.json"),
        r#"[{"format": "remora.recording/1", "id": "pull-1",
  "scenario": {"kind": "pulloff", "geometry": "plates"},
  "scalars": {"peak_force_n": 0.08}}]"#,
    )
    .unwrap();
    std::fs::write(
        d.join("r1.csv"),
        "t_s,residual_mass_g\n0,2.0\n0.5,1.99\n1.0,1.98\n",
    )
    .unwrap();
    std::fs::write(
        d.join("r1.json"),
        r#"{"kind": "drip_droop", "substrate": "fiberboard_tape"}"#,
    )
    .unwrap();
    let (rc, out, err) = remora(&["recordings", "check", "pull.json", "r1.csv"], &d);
    assert_eq!(rc, 0, "{err}");
    assert!(
        out.contains("pull-1") && out.contains("r1") && out.contains("2 recording(s) read"),
        "{out}"
    );
    // --json converts: the CSV becomes a recording that reads back
    let (rc, out, _) = remora(&["recordings", "check", "r1.csv", "--json"], &d);
    assert_eq!(rc, 0);
    std::fs::write(d.join("r1-converted.json"), &out).unwrap();
    let (rc, _, err) = remora(&["recordings", "check", "r1-converted.json"], &d);
    assert_eq!(rc, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v[0]["channels"]["residual_mass_g"]["values"][2], 1.98);
    // the same id in two files is refused
    let (rc, _, err) = remora(&["recordings", "check", "r1.csv", "r1-converted.json"], &d);
    assert_eq!(rc, 1);
    assert!(err.contains("r1"), "{err}");
}

#[test]
fn a_bad_file_exits_one_with_its_line_and_field() {
    let d = tempdir("rec-cli-bad");
    std::fs::write(
        d.join("drip.json"),
        "{\n  \"format\": \"remora.recording/1\",\n  \"id\": \"d1\",\n  \"scenario\": {\"kind\": \"drip_droop\"},\n  \"channels\": {\n    \"residual_mass_g\": {\"t_s\": [0, 1, 2],\n      \"values\": [2.0, 1.9]}\n  }\n}\n",
    )
    .unwrap();
    let (rc, _, err) = remora(&["recordings", "check", "drip.json"], &d);
    assert_eq!(rc, 1);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("drip.json:7: channels.residual_mass_g.values"),
        "{err}"
    );
    std::fs::write(d.join("m.csv"), "t_s,residual_mass_g\n0,2\n1,oops\n").unwrap();
    let (rc, _, err) = remora(&["recordings", "check", "m.csv"], &d);
    assert_eq!(rc, 1);
    assert!(
        err.contains("m.json"),
        "a CSV without its scenario says where it looked: {err}"
    );
    std::fs::write(d.join("m.json"), r#"{"kind": "drip_droop"}"#).unwrap();
    let (rc, _, err) = remora(&["recordings", "check", "m.csv"], &d);
    assert_eq!(rc, 1);
    assert!(err.contains("m.csv:3: residual_mass_g"), "{err}");
}

#[test]
fn the_example_recordings_read() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let (rc, out, err) = remora(
        &[
            "recordings",
            "check",
            "examples/recordings/droop-steel-r1.json",
            "examples/recordings/plates-r1.csv",
        ],
        root,
    );
    assert_eq!(rc, 0, "{err}");
    assert!(out.contains("force_n (7 pts)"), "{out}");
}

/// A recording made from the engine's own run of the drip test (its residual
/// mass plus a 3 mg tare and 0.5 mg of noise) is simulated back: the same
/// scalar to the last digit (the same seed and threads), the tare found, the
/// whitened residuals of unit size.
#[test]
fn simulating_a_recording_of_the_engine_itself_gives_back_its_tare_and_noise() {
    let d = tempdir("rec-sim");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let spec = root.join("examples/drip_droop.json");
    let (rc, out, err) = remora(
        &[
            "simulate",
            spec.to_str().unwrap(),
            "--json",
            "--threads",
            "1",
        ],
        &d,
    );
    assert_eq!(rc, 0, "{err}");
    let res: serde_json::Value = serde_json::from_str(&out).unwrap();
    let residual = res["scalars"]["residual_mass_g"].as_f64().unwrap();
    let scenario: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&spec).unwrap()).unwrap();
    // readings every 20 ms over the first 1.2 s of the turn
    let mut state = 12345u64;
    let mut noise = || {
        // a linear congruential stream, summed to a near-normal value (SD 0.5 mg)
        let mut s = 0.0;
        for _ in 0..12 {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            s += (state >> 11) as f64 / (1u64 << 53) as f64;
        }
        (s - 6.0) * 0.0005
    };
    let t: Vec<f64> = (0..60).map(|i| i as f64 * 0.02).collect();
    let v: Vec<f64> = t.iter().map(|_| residual + 0.003 + noise()).collect();
    let rec = serde_json::json!({
        "format": "remora.recording/1", "id": "self-1", "scenario": scenario,
        "channels": {"residual_mass_g": {"t_s": t, "values": v}},
        "scalars": {"residual_mass_g": residual}
    });
    std::fs::write(d.join("self.json"), rec.to_string()).unwrap();
    let (rc, out, err) = remora(
        &[
            "recordings",
            "simulate",
            "self.json",
            "--json",
            "--threads",
            "1",
        ],
        &d,
    );
    assert_eq!(rc, 0, "{err}");
    let c: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(c["dem_runs"], 1);
    let r = &c["recordings"][0];
    assert_eq!(r["scalars"][0]["residual"], 0.0, "{r}");
    let ch = &r["channels"][0];
    let tare = ch["noise"]["model"]["tare"].as_f64().unwrap();
    assert!((tare - 0.003).abs() < 3e-4, "{ch}");
    let w: Vec<f64> = ch["whitened"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let rms = (w.iter().map(|x| x * x).sum::<f64>() / w.len() as f64).sqrt();
    assert!((rms - 1.0).abs() < 0.25, "whitened rms {rms}");
}
