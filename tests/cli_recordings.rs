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
