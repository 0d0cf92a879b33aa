//! `remora export lammps` and `remora import lammps` end to end without
//! LAMMPS: the deck's files and manifest, refusals in one line naming the
//! field, and a run read back (a dump and log written here stand in for
//! LAMMPS's; `tests/lammps_peer.rs` runs LAMMPS itself, `--ignored`).

use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn tempdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("remora-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn remora(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_remora"))
        .args(args)
        .output()
        .unwrap()
}

fn stderr_line(o: &Output) -> String {
    let e = String::from_utf8_lossy(&o.stderr).trim().to_string();
    assert_eq!(e.lines().count(), 1, "one line: {e}");
    e
}

fn write_spec(dir: &Path, v: Value) -> PathBuf {
    let p = dir.join("spec.json");
    std::fs::write(&p, v.to_string()).unwrap();
    p
}

fn beaker() -> Value {
    json!({"kind": "bulk_density", "particle_radius_mm": 1.5, "paste_mass_g": 5, "settle_s": 0.2,
           "fill": {"type": "loose_column", "solid_fraction": 0.25},
           "contact_model": {"rolling": "spring_dashpot", "twisting": "marshall"}})
}

/// Stands in for LAMMPS: a dump of the data file's atoms where they were
/// placed, less the ids in `drop`, and a log of one finished run.
fn fake_run(dir: &Path, drop: &[u64]) {
    let data = std::fs::read_to_string(dir.join("particles.data")).unwrap();
    let mut atoms = Vec::new();
    let mut in_atoms = false;
    for l in data.lines() {
        if l.starts_with("Atoms") {
            in_atoms = true;
            continue;
        }
        if l.starts_with("Velocities") {
            break;
        }
        let w: Vec<&str> = l.split_whitespace().collect();
        if in_atoms && w.len() == 7 {
            let id: u64 = w[0].parse().unwrap();
            if !drop.contains(&id) {
                atoms.push(format!(
                    "{} {} {} {} {} 0 0 0",
                    w[0], w[1], w[4], w[5], w[6]
                ));
            }
        }
    }
    let dump = format!(
        "ITEM: TIMESTEP\n25590\nITEM: NUMBER OF ATOMS\n{}\nITEM: BOX BOUNDS ff ff ff\n-1 1\n-1 1\n-1 1\nITEM: ATOMS id type x y z vx vy vz\n{}\n",
        atoms.len(),
        atoms.join("\n")
    );
    std::fs::write(dir.join("final.dump"), dump).unwrap();
    std::fs::write(
        dir.join("log.lammps"),
        "LAMMPS (29 Sep 2021 - Update 2)\nStep Time Atoms v_mres c_ke CPU \n       0            0      71 0.005 0 0\n   25590          0.2      71 0.005 0 1.5\nLoop time of 1.5 on 1 procs for 25590 steps with 71 atoms\n",
    )
    .unwrap();
}

/// The export writes the deck, the placed paste and a manifest a script
/// reads; a run read back is the scenario's result, measured by Remora.
#[test]
fn export_writes_a_deck_and_import_reads_its_run_back() {
    let dir = tempdir("lammps-export");
    let spec = write_spec(&dir, beaker());
    let out = dir.join("deck");
    let o = remora(&[
        "export",
        "lammps",
        spec.to_str().unwrap(),
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let m: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(m["format"], "remora.lammps-export/1");
    assert_eq!(m["kind"], "bulk_density");
    assert_eq!(m["files"], json!(["in.remora", "particles.data"]));
    let atoms = m["atoms"].as_u64().unwrap();
    assert!(atoms > 50, "{m}");
    assert!(m["approximations"]
        .as_array()
        .unwrap()
        .iter()
        .any(|a| a.as_str().unwrap().contains("tsuji")));
    let on_disk: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("remora-export.json")).unwrap())
            .unwrap();
    assert_eq!(on_disk, m);
    let deck = std::fs::read_to_string(out.join("in.remora")).unwrap();
    assert!(deck.contains("read_data particles.data"));
    assert!(deck.contains(&format!("run {}", m["steps"])));

    // before LAMMPS ran: named, one line
    let o = remora(&["import", "lammps", out.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr_line(&o).contains("final.dump"));

    // as if LAMMPS had kept the paste where it was put, but for two particles
    fake_run(&out, &[1, 2]);
    let o = remora(&["import", "lammps", out.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(r["kind"], "bulk_density");
    assert_eq!(r["scalars"]["particles"].as_f64(), Some(atoms as f64));
    assert_eq!(r["scalars"]["simulated_s"], 0.2);
    assert!(r["scalars"]["bulk_density_kg_m3"].as_f64().unwrap() > 0.0);
    assert!(r["manifest"]["integrator"]
        .as_str()
        .unwrap()
        .starts_with("LAMMPS (29 Sep 2021"));
    assert_eq!(r["performance"]["steps"], 25590);

    // exporting again clears the earlier run, so it cannot be read back as this one's
    let o = remora(&[
        "export",
        "lammps",
        spec.to_str().unwrap(),
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    assert!(!out.join("final.dump").exists() && !out.join("log.lammps").exists());
}

/// What LAMMPS cannot express, and files that are not an export, are
/// refused with a non-zero exit and one line naming the field or file.
#[test]
fn what_the_deck_cannot_express_is_refused_in_one_line() {
    let dir = tempdir("lammps-refuse");
    let out = dir.join("deck");
    let example = dir.join("example.json");
    let o = remora(&["scenario", "example", "drip_droop"]);
    std::fs::write(&example, &o.stdout).unwrap();
    // `remora export lammps SPEC` fails with one line and writes no deck
    let refused = |spec: &Path| {
        let o = remora(&[
            "export",
            "lammps",
            spec.to_str().unwrap(),
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(1));
        assert!(!out.join("in.remora").exists());
        stderr_line(&o)
    };
    let e = refused(&example);
    assert!(e.contains("fill") && e.contains("loose_column"), "{e}");

    let mut v = beaker();
    v["contact_model"]["jkr_break"] = "edem_eq3".into();
    assert!(refused(&write_spec(&dir, v)).contains("contact_model.jkr_break"));

    // a hold whose creep is sped up has no LAMMPS form
    let spec = write_spec(
        &dir,
        serde_json::json!({"kind": "drip_droop", "fill": {"type": "lattice"}, "creep_speedup": 2}),
    );
    assert!(refused(&spec).starts_with("error: creep_speedup:"));

    let o = remora(&["import", "lammps", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr_line(&o).contains("remora-export.json"));
    std::fs::write(dir.join("remora-export.json"), r#"{"format": "other/1"}"#).unwrap();
    let o = remora(&["import", "lammps", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr_line(&o).contains("remora.lammps-export/1"));
}
