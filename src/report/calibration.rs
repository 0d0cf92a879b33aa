//! A calibration's report: Markdown with SVG plots (recorded against
//! simulated at the estimate with the noise band, the parameters' 90 %
//! intervals against their priors, the error per recording). Pure: file
//! names and texts out.

use crate::calib::calibrate::Report;
use crate::calib::compare::Comparison;
use crate::calib::flows::{ContactsReport, RadiusReport, Verdict};
use std::fmt::Write;

use super::plot::{esc, g, polyline, svg, Frame, PAD, W};

/// One channel: the recording (dots), the simulation at the estimate (line)
/// and its band: the simulation plus the fitted tare and drift, ± 2 SD of the
/// fitted noise.
fn channel_svg(
    id: &str,
    ch: &crate::calib::compare::ChannelComparison,
    x: &[f64],
    rec: &[f64],
) -> String {
    let (sd, tare, drift) = ch.noise.map_or((ch.rmse, 0.0, 0.0), |n| {
        (
            (n.model.sigma_white.powi(2) + n.model.sigma_ar.powi(2)).sqrt(),
            n.model.tare,
            n.model.drift_per_s,
        )
    });
    let centre: Vec<f64> = ch
        .simulated
        .iter()
        .zip(x)
        .map(|(s, t)| s + tare + drift * t)
        .collect();
    let hi: Vec<f64> = centre.iter().map(|c| c + 2.0 * sd).collect();
    let lo: Vec<f64> = centre.iter().map(|c| c - 2.0 * sd).collect();
    let mut ys = rec.to_vec();
    ys.extend(&hi);
    ys.extend(&lo);
    let f = Frame::new(x, &ys);
    let mut b = String::new();
    f.axes(&mut b, ch.axis, &ch.channel);
    let band: Vec<String> = x
        .iter()
        .zip(&hi)
        .map(|(a, v)| format!("{:.1},{:.1}", f.px(*a), f.py(*v)))
        .chain(
            x.iter()
                .zip(&lo)
                .rev()
                .map(|(a, v)| format!("{:.1},{:.1}", f.px(*a), f.py(*v))),
        )
        .collect();
    let _ = write!(
        b,
        r##"<polygon fill="#9ecae1" fill-opacity="0.5" stroke="none" points="{}"/>"##,
        band.join(" ")
    );
    b.push_str(&polyline(
        &f,
        x,
        &centre,
        r##"stroke="#08519c" stroke-width="1.5""##,
    ));
    let step = (x.len() / 400).max(1);
    for (a, v) in x.iter().zip(rec).step_by(step) {
        let _ = write!(
            b,
            r##"<circle cx="{:.1}" cy="{:.1}" r="1.6" fill="#d95f02"/>"##,
            f.px(*a),
            f.py(*v)
        );
    }
    let _ = write!(
        b,
        r##"<text x="{}" y="18" font-size="12">{}: recorded (dots), simulated at the estimate + tare/drift (line), ±2 SD noise (band)</text>"##,
        PAD,
        esc(id)
    );
    svg(&b, &format!("{id} {}", ch.channel))
}

/// The parameters' intervals (bars) inside their ranges, on each one's scale.
fn params_svg(r: &Report) -> String {
    let n = r.parameters.len().max(1);
    let h = 40.0 + 50.0 * n as f64;
    let mut b = String::new();
    for (k, p) in r.parameters.iter().enumerate() {
        let range = p.prior["range"]
            .as_array()
            .map(|a| (a[0].as_f64().unwrap_or(0.0), a[1].as_f64().unwrap_or(1.0)))
            .unwrap_or((0.0, 1.0));
        let log = range.0 > 0.0 && range.1 / range.0 >= 3.0 || p.prior["kind"] == "lognormal";
        let u = |v: f64| {
            if log {
                (v / range.0).ln() / (range.1 / range.0).ln()
            } else {
                (v - range.0) / (range.1 - range.0)
            }
        };
        let px = |v: f64| PAD + u(v).clamp(0.0, 1.0) * (W - 2.0 * PAD);
        let y = 40.0 + 50.0 * k as f64;
        let _ = write!(
            b,
            r##"<text x="{PAD}" y="{}" font-size="12">{} ({}{})</text><line x1="{PAD}" x2="{}" y1="{y}" y2="{y}" stroke="#bbb" stroke-width="6"/><line x1="{:.1}" x2="{:.1}" y1="{y}" y2="{y}" stroke="#08519c" stroke-width="6"/><circle cx="{:.1}" cy="{y}" r="5" fill="#d95f02"/><text x="{PAD}" y="{}" font-size="10">{}</text><text x="{}" y="{}" font-size="10" text-anchor="end">{}</text>"##,
            y - 10.0,
            esc(&p.name),
            if log { "log scale" } else { "linear" },
            if p.informed { "" } else { ", not informed" },
            W - PAD,
            px(p.interval90[0]),
            px(p.interval90[1]),
            px(p.estimate),
            y + 16.0,
            g(range.0),
            W - PAD,
            y + 16.0,
            g(range.1)
        );
    }
    format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{h}" viewBox="0 0 {W} {h}"><title>parameters</title><rect width="100%" height="100%" fill="white"/>{b}</svg>
"#
    )
}

/// The files of a calibration report: `report.md` and its SVGs.
pub fn render(
    r: &Report,
    comparisons: &[Comparison],
    recorded: &[(String, String, Vec<f64>, Vec<f64>)],
    wall_s: f64,
) -> Vec<(String, String)> {
    let mut files = Vec::new();
    let mut md = String::from("# Calibration\n\n");
    let _ = writeln!(
        md,
        "{} DEM run(s), {:.1} s wall; {}.\n",
        r.dem_runs,
        wall_s,
        if r.converged {
            "converged (the emulator's uncertainty is under one deviance unit inside the plausible region)"
        } else {
            "**not converged**: the budget ended first; the intervals include the emulator's uncertainty"
        }
    );
    for n in &r.notes {
        let _ = writeln!(md, "- note: {n}");
    }
    if !r.notes.is_empty() {
        md.push('\n');
    }
    md.push_str("## Parameters\n\n| parameter | estimate | 90 % interval | prior | informed |\n|---|---|---|---|---|\n");
    for p in &r.parameters {
        let _ = writeln!(
            md,
            "| `{}` | {} | [{}, {}] | {} | {} |",
            p.name,
            g(p.estimate),
            g(p.interval90[0]),
            g(p.interval90[1]),
            p.prior,
            if p.informed {
                "yes"
            } else {
                "no: keeps the prior's width"
            }
        );
    }
    md.push_str("\n![parameters](parameters.svg)\n\n");
    files.push(("parameters.svg".to_string(), params_svg(r)));
    md.push_str("## Recordings at the estimate\n\n| recording | rmse | nll | white | AR(1) | ρ | drift /s | tare | offset s |\n|---|---|---|---|---|---|---|---|---|\n");
    for f in &r.recordings {
        match &f.noise {
            Some(n) => {
                let _ = writeln!(
                    md,
                    "| {} | {} | {:.2} | {} | {} | {:.3} | {} | {} | {:.3} |",
                    f.id,
                    g(f.rmse),
                    f.nll,
                    g(n.white),
                    g(n.ar1),
                    n.ar1_rho,
                    g(n.drift),
                    g(n.tare),
                    n.offset_s
                );
            }
            None => {
                let _ = writeln!(
                    md,
                    "| {} | {} | {:.2} | | | | | | |",
                    f.id,
                    g(f.rmse),
                    f.nll
                );
            }
        }
    }
    md.push_str("\n| observable | DEM run-to-run SD | replicate SD |\n|---|---|---|\n");
    for o in &r.observables {
        let _ = writeln!(
            md,
            "| {} | {} | {} |",
            o.observable,
            g(o.simulation_sd),
            g(o.replicate_sd)
        );
    }
    md.push('\n');
    for (k, c) in comparisons.iter().enumerate() {
        for ch in &c.channels {
            let Some((_, _, x, y)) = recorded
                .iter()
                .find(|(id, name, _, _)| *id == c.id && *name == ch.channel)
            else {
                continue;
            };
            let name = format!("series-{k}-{}.svg", ch.channel);
            files.push((name.clone(), channel_svg(&c.id, ch, x, y)));
            let _ = writeln!(md, "![{} {}]({name})\n", c.id, ch.channel);
        }
        for s in &c.scalars {
            if let (Some(sim), Some(res)) = (s.simulated, s.residual) {
                let _ = writeln!(
                    md,
                    "- {} `{}`: recorded {}, simulated {}, residual {}",
                    c.id,
                    s.name,
                    g(s.recorded),
                    g(sim),
                    g(res)
                );
            }
        }
    }
    md.push_str("\n## Runs\n\n| wave | values | deviance |\n|---|---|---|\n");
    for p in &r.points {
        let v: Vec<String> = p.values.iter().map(|v| g(*v)).collect();
        let _ = writeln!(
            md,
            "| {}{} | {} | {} |",
            p.wave,
            if p.confirm { " (confirmation)" } else { "" },
            v.join(", "),
            match (&p.deviance, &p.failed) {
                (_, Some(f)) => format!("failed: {f}"),
                (Some(d), None) => format!("{d:.3}"),
                _ => String::new(),
            }
        );
    }
    files.insert(0, ("report.md".to_string(), md));
    files
}

/// Rows of intervals on one horizontal scale: `(label, estimate, low,
/// high, colour)`, with vertical reference lines at `refs` (dashed).
fn intervals_svg(
    title: &str,
    xlabel: &str,
    rows: &[(String, f64, f64, f64, &str)],
    refs: &[f64],
) -> String {
    let n = rows.len().max(1);
    let h = 60.0 + 34.0 * n as f64;
    let mut xs: Vec<f64> = rows.iter().flat_map(|r| [r.1, r.2, r.3]).collect();
    xs.extend_from_slice(refs);
    xs.retain(|v| v.is_finite());
    // A margin of 5 % each side, so no bar ends on the frame.
    let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if hi > lo {
        xs.extend([lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo)]);
    }
    let f = Frame::new(&xs, &[0.0, 1.0]);
    let left = 190.0;
    let px = |v: f64| left + (v - f.x0) / (f.x1 - f.x0) * (W - left - 20.0);
    let mut b = String::new();
    for r in refs {
        let _ = write!(
            b,
            r##"<line x1="{x:.1}" x2="{x:.1}" y1="20" y2="{}" stroke="#999" stroke-dasharray="4 3"/>"##,
            h - 30.0,
            x = px(*r)
        );
    }
    for (k, (label, est, lo, hi, colour)) in rows.iter().enumerate() {
        let y = 36.0 + 34.0 * k as f64;
        let _ = write!(
            b,
            r##"<text x="{}" y="{}" font-size="11" text-anchor="end">{}</text><line x1="{:.1}" x2="{:.1}" y1="{y}" y2="{y}" stroke="{colour}" stroke-width="4"/><circle cx="{:.1}" cy="{y}" r="4.5" fill="{colour}"/>"##,
            left - 8.0,
            y + 4.0,
            esc(label),
            px(*lo),
            px(*hi),
            px(*est)
        );
    }
    let _ = write!(
        b,
        r#"<text x="{left}" y="{y}" font-size="11">{}</text><text x="{}" y="{y}" font-size="11" text-anchor="end">{}</text><text x="{}" y="{}" font-size="12" text-anchor="middle">{}</text>"#,
        g(f.x0),
        W - 20.0,
        g(f.x1),
        (left + W - 20.0) / 2.0,
        h - 6.0,
        esc(xlabel),
        y = h - 20.0
    );
    format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{h}" viewBox="0 0 {W} {h}"><title>{}</title><rect width="100%" height="100%" fill="white"/>{b}</svg>
"#,
        esc(title)
    )
}

/// The radius flow's report: `report.md` and `radius.svg` (the error per
/// radius with its 90 % interval, the tolerance dashed).
pub fn render_radius(r: &RadiusReport, wall_s: f64) -> Vec<(String, String)> {
    let mut md = String::from("# Particle radius from bulk density\n\n");
    let _ = writeln!(
        md,
        "{} DEM run(s), {wall_s:.1} s wall. **Chosen radius: {}** — {}.\n",
        r.dem_runs,
        r.chosen_mm
            .map_or_else(|| "none".to_string(), |c| format!("{c} mm")),
        r.reason
    );
    md.push_str("| scenario | recordings | measured bulk density (kg/m³) | 90 % interval |\n|---|---|---|---|\n");
    for m in &r.measured {
        let _ = writeln!(
            md,
            "| {} | {} | {} | [{}, {}] |",
            m.group,
            m.recordings.join(", "),
            g(m.measured.mean),
            g(m.measured.interval90[0]),
            g(m.measured.interval90[1])
        );
    }
    let _ = writeln!(
        md,
        "\n| radius (mm) | simulated (kg/m³) | error % | 90 % interval % | within {} % | particles | s a run |\n|---|---|---|---|---|---|---|",
        r.tolerance_pct
    );
    let mut rows = Vec::new();
    for row in &r.radii {
        let sim = row
            .groups
            .iter()
            .map(|x| g(x.simulated.mean))
            .collect::<Vec<_>>()
            .join(", ");
        let (e, i) = (
            row.error_pct.unwrap_or(f64::NAN),
            row.interval90_pct.unwrap_or([f64::NAN; 2]),
        );
        let _ = writeln!(
            md,
            "| {} | {sim} | {e:+.2} | [{:+.2}, {:+.2}] | {} | {} | {:.1} |",
            row.radius_mm,
            i[0],
            i[1],
            if row.acceptable { "yes" } else { "no" },
            row.particles,
            row.wall_s_per_run
        );
        if row.error_pct.is_some() {
            rows.push((
                format!("{} mm", row.radius_mm),
                e,
                i[0],
                i[1],
                if Some(row.radius_mm) == r.chosen_mm {
                    "#d95f02"
                } else {
                    "#08519c"
                },
            ));
        }
    }
    md.push_str("\n![error per radius](radius.svg)\n");
    for n in &r.notes {
        let _ = writeln!(md, "\n- note: {n}");
    }
    vec![
        ("report.md".to_string(), md),
        (
            "radius.svg".to_string(),
            intervals_svg(
                "bulk-density error per radius",
                "error of the simulated bulk density (%), 90 % intervals; dashed: the tolerance",
                &rows,
                &[-r.tolerance_pct, 0.0, r.tolerance_pct],
            ),
        ),
    ]
}

/// The contacts flow's report: `report.md` and `contacts.svg` (measured and
/// simulated residual mass per substrate with 90 % intervals, as the
/// paper's Figure 10).
pub fn render_contacts(r: &ContactsReport, wall_s: f64) -> Vec<(String, String)> {
    let mut md = String::from("# Contact parameters checked by drip tests\n\n");
    let _ = writeln!(md, "{} DEM run(s), {wall_s:.1} s wall.", r.dem_runs);
    if !r.overrides.is_empty() {
        md.push_str("\nSet on every run:\n\n");
        for (k, v) in &r.overrides {
            let _ = writeln!(md, "- `{k}` = {}", g(*v));
        }
    }
    md.push_str("\n| substrate | recordings | measured (g) | simulated (g) | measured − simulated [90 %] | noise units | verdict |\n|---|---|---|---|---|---|---|\n");
    let mut rows = Vec::new();
    for row in &r.substrates {
        let sim = row.simulated.as_ref().map_or_else(
            || "no run".to_string(),
            |s| {
                format!(
                    "{} [{}, {}] (n {})",
                    g(s.mean),
                    g(s.interval90[0]),
                    g(s.interval90[1]),
                    s.n
                )
            },
        );
        let d = row.difference.as_ref().map_or_else(String::new, |d| {
            format!(
                "{} [{}, {}]",
                g(d.estimate),
                g(d.interval90[0]),
                g(d.interval90[1])
            )
        });
        let _ = writeln!(
            md,
            "| {} | {} | {} [{}, {}] (n {}) | {sim} | {d} | {} | {} |",
            row.substrate,
            row.recordings.join(", "),
            g(row.measured.mean),
            g(row.measured.interval90[0]),
            g(row.measured.interval90[1]),
            row.measured.n,
            row.noise_units
                .map_or_else(String::new, |z| format!("{z:+.2}")),
            match row.verdict {
                Verdict::WithinNoise => "within noise",
                Verdict::Outside => "**outside**",
                Verdict::Unknown => "unknown",
            }
        );
        let m = &row.measured;
        rows.push((
            format!("{} measured", row.substrate),
            m.mean,
            m.interval90[0],
            m.interval90[1],
            "#d95f02",
        ));
        if let Some(s) = &row.simulated {
            rows.push((
                format!("{} simulated", row.substrate),
                s.mean,
                s.interval90[0],
                s.interval90[1],
                "#08519c",
            ));
        }
    }
    md.push_str("\n![residual mass per substrate](contacts.svg)\n");
    for n in &r.notes {
        let _ = writeln!(md, "\n- note: {n}");
    }
    vec![
        ("report.md".to_string(), md),
        (
            "contacts.svg".to_string(),
            intervals_svg(
                "residual mass per substrate",
                "residual mass (g), means with 90 % intervals",
                &rows,
                &[],
            ),
        ),
    ]
}
