//! `remora calibrate radius|contacts`: the paper's replicate-comparison
//! flows (`calib::flows` plans and judges; the runs run here side by side).

use super::calibrate::{jobs, run_side_by_side, save_state, CalibrateArgs, Flow as CliFlow};
use crate::calib::flows::{ContactsReport, Flow, FlowKind, RadiusReport, Verdict};
use crate::calib::recordings::Recording;
use anyhow::{anyhow, bail, Context, Result};
use std::time::Instant;

/// Reads `--set NAME=VALUE` options.
fn overrides(set: &[String]) -> Result<Vec<(String, f64)>> {
    set.iter()
        .map(|s| {
            let (n, v) = s
                .split_once('=')
                .ok_or_else(|| anyhow!("--set `{s}`: write NAME=VALUE"))?;
            let v: f64 = v
                .trim()
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| anyhow!("--set {n}: `{}` is not a number", v.trim()))?;
            Ok((n.trim().to_string(), v))
        })
        .collect()
}

pub fn run(a: &CalibrateArgs, recs: &[Recording]) -> Result<()> {
    let kind = match a.flow {
        Some(CliFlow::Radius) => FlowKind::Radius,
        Some(CliFlow::Contacts) => FlowKind::Contacts,
        _ => unreachable!("only the replicate flows come here"),
    };
    let flow_name = match kind {
        FlowKind::Radius => "radius",
        FlowKind::Contacts => "contacts",
    };
    for (given, flag) in [
        (!a.free.is_empty(), "--free"),
        (!a.prior.is_empty(), "--prior"),
        (a.budget_runs.is_some(), "--budget-runs"),
        (a.beds.is_some(), "--beds"),
        (kind == FlowKind::Contacts && !a.radii.is_empty(), "--radii"),
        (kind == FlowKind::Radius && !a.set.is_empty(), "--set"),
    ] {
        if given {
            bail!("{flag} does not apply to the {flow_name} flow");
        }
    }
    let fresh = match kind {
        FlowKind::Radius => Flow::radius(
            recs,
            &a.radii,
            a.replicates,
            a.seed,
            a.tolerance_pct / 100.0,
        ),
        FlowKind::Contacts => Flow::contacts(recs, a.replicates, a.seed, overrides(&a.set)?),
    }
    .map_err(|e| anyhow!(e))?;
    let mut flow = match a.state.as_deref().filter(|p| p.exists()) {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read --state {}", p.display()))?;
            let st: Flow = serde_json::from_str(&text).with_context(|| {
                format!("--state {}: not a {flow_name} flow's state", p.display())
            })?;
            // (compared by what is exact through JSON: a float may come
            // back a few ulps off)
            let ids = |f: &Flow| -> Vec<(String, Vec<String>)> {
                f.groups
                    .iter()
                    .map(|g| (g.label.clone(), g.recordings.clone()))
                    .collect()
            };
            if st.kind != fresh.kind
                || ids(&st) != ids(&fresh)
                || st.runs != fresh.runs
                || st.radii_mm.len() != fresh.radii_mm.len()
            {
                bail!(
                    "--state {}: it holds another flow (other recordings, radii, replicates or seed); remove it or give the same",
                    p.display()
                );
            }
            eprintln!(
                "resuming {}: {} DEM run(s) already told",
                p.display(),
                st.dem_runs()
            );
            st
        }
        None => fresh,
    };
    let asks = flow.ask();
    if !a.allow_extreme {
        for r in &asks {
            crate::dem::scenarios::limits::check_plausible(&r.spec).map_err(|e| {
                anyhow!("{}: scenario.{e} (give --allow-extreme to run it)", r.label)
            })?;
        }
    }
    let start = Instant::now();
    eprintln!(
        "{flow_name}: {} DEM run(s) to do ({} told)",
        asks.len(),
        flow.dem_runs()
    );
    // Side by side in chunks of `jobs`, so `--state` is saved as they end.
    let jobs = jobs(a.jobs);
    for chunk in asks.chunks(jobs) {
        let runs: Vec<_> = chunk
            .iter()
            .map(|r| (&r.spec, r.label.clone(), None))
            .collect();
        let results = run_side_by_side(&runs, jobs, a.threads);
        for (r, res) in chunk.iter().zip(results) {
            flow.tell(r.index, res.as_ref().map_err(|e| e.to_string()))
                .map_err(|e| anyhow!(e))?;
        }
        if let Some(p) = &a.state {
            save_state(p, &flow)?;
        }
    }
    let wall_s = start.elapsed().as_secs_f64();
    let (value, files) = match kind {
        FlowKind::Radius => {
            let r = flow.radius_report().map_err(|e| anyhow!(e))?;
            if !a.json {
                print_radius(&r, wall_s);
            }
            (
                serde_json::to_value(&r)?,
                crate::report::calibration::render_radius(&r, wall_s),
            )
        }
        FlowKind::Contacts => {
            let r = flow.contacts_report().map_err(|e| anyhow!(e))?;
            if !a.json {
                print_contacts(&r, wall_s);
            }
            (
                serde_json::to_value(&r)?,
                crate::report::calibration::render_contacts(&r, wall_s),
            )
        }
    };
    if let Some(dir) = &a.report {
        super::calibrate::write_report(dir, files)?;
    }
    if a.json {
        let mut v = value;
        v["flow"] = flow_name.into();
        v["wall_s"] = wall_s.into();
        println!("{}", serde_json::to_string_pretty(&v)?);
    }
    Ok(())
}

fn print_radius(r: &RadiusReport, wall_s: f64) {
    for m in &r.measured {
        println!(
            "measured {} ({}): {:.4e} kg/m³ [{:.4e}, {:.4e}] from {} recording(s)",
            r.observable,
            m.group,
            m.measured.mean,
            m.measured.interval90[0],
            m.measured.interval90[1],
            m.measured.n
        );
    }
    println!(
        "{:>10} {:>12} {:>24} {:>10} {:>10} {:>10}",
        "radius mm", "error %", "90 % interval %", "within", "particles", "s a run"
    );
    for row in &r.radii {
        let (e, i) = (
            row.error_pct.unwrap_or(f64::NAN),
            row.interval90_pct.unwrap_or([f64::NAN; 2]),
        );
        println!(
            "{:>10} {:>+12.2} [{:>+9.2}, {:>+9.2}] {:>10} {:>10} {:>10.1}",
            row.radius_mm,
            e,
            i[0],
            i[1],
            if row.acceptable { "yes" } else { "no" },
            row.particles,
            row.wall_s_per_run
        );
    }
    match r.chosen_mm {
        Some(c) => println!("chosen radius: {c} mm ({})", r.reason),
        None => println!("no radius chosen: {}", r.reason),
    }
    for n in &r.notes {
        println!("note: {n}");
    }
    println!("{} DEM run(s), {wall_s:.1} s", r.dem_runs);
}

fn print_contacts(r: &ContactsReport, wall_s: f64) {
    println!(
        "{:<28} {:>22} {:>22} {:>30}  verdict",
        "substrate", "measured (g)", "simulated (g)", "measured - simulated [90 %]"
    );
    for row in &r.substrates {
        let sim = row
            .simulated
            .as_ref()
            .map(|s| format!("{:.4} ± {:.4} (n {})", s.mean, s.sd, s.n))
            .unwrap_or_else(|| "no run".into());
        let d = row
            .difference
            .as_ref()
            .map(|d| {
                format!(
                    "{:+.4} [{:+.4}, {:+.4}]",
                    d.estimate, d.interval90[0], d.interval90[1]
                )
            })
            .unwrap_or_default();
        println!(
            "{:<28} {:>22} {:>22} {:>30}  {}",
            row.substrate,
            format!(
                "{:.4} ± {:.4} (n {})",
                row.measured.mean, row.measured.sd, row.measured.n
            ),
            sim,
            d,
            match row.verdict {
                Verdict::WithinNoise => "within the recordings' noise",
                Verdict::Outside => "OUTSIDE the recordings' noise",
                Verdict::Unknown => "unknown (no scatter to judge by)",
            }
        );
    }
    for n in &r.notes {
        println!("note: {n}");
    }
    println!("{} DEM run(s), {wall_s:.1} s", r.dem_runs);
}
