//! A diagnosis's report (`remora diagnose --report DIR`): the verdict, where
//! the mismatch is, the missing physics with its parameters and evidence,
//! the fit before and after, every screened candidate and why each other one
//! was not, as Markdown (`report.md` with SVG files beside it) and as one
//! self-contained HTML page (`report.html`, the plots inline). Pure: file
//! names and texts out.

use super::plot::{esc, g, polyline, svg, Frame, PAD};
use crate::calib::diagnose::{Curves, Diagnosis};
use std::fmt::Write;

/// One block of the report, written as Markdown or HTML.
enum Block {
    Heading(String),
    Para(String),
    Table(Vec<String>, Vec<Vec<String>>),
    /// File name, SVG text, caption.
    Figure(String, String, String),
}

/// What each verdict means, in a sentence.
fn verdict_text(d: &Diagnosis) -> String {
    match d.verdict {
        "no_mismatch" => format!(
            "The simulation and the recordings agree within the noise: no window of the scan \
             and no candidate's matched fit departs from the base model (family-wise p = {}, \
             α = 0.05 over {} bootstrap draws). Nothing is added to the model.",
            g(d.mismatch.p_value),
            d.bootstrap
        ),
        "identified" => format!(
            "The recordings depart from the base model (family-wise p = {}) and {} explains the \
             departure: it passed every gate, and the residuals left are noise.",
            g(d.mismatch.p_value),
            d.missing_physics
                .iter()
                .map(|p| format!("`{}`", p.name))
                .collect::<Vec<_>>()
                .join(" with ")
        ),
        "not_identifiable" => {
            format!(
            "The recordings depart from the base model (family-wise p = {}), but {} explain it \
             equally well; these recordings cannot tell them apart.{}",
            g(d.mismatch.p_value),
            d.confounded_with
                .iter()
                .map(|n| format!("`{n}`"))
                .collect::<Vec<_>>()
                .join(", "),
            d.separating_experiment
                .as_ref()
                .map_or(String::new(), |e| format!(" An experiment that would: {e}."))
        )
        }
        _ => format!(
            "The recordings depart from the base model (family-wise p = {}), and no physics in \
             the library explains the departure through every gate. A generic smooth \
             correction is fitted instead: a hypothesis to look at, not physics.",
            g(d.mismatch.p_value)
        ),
    }
}

/// Seconds, to the precision a window needs.
fn sec(v: f64) -> String {
    if v.abs() >= 10.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.1}")
    }
}

fn fmt_interval(i: Option<&[f64; 2]>) -> String {
    i.map_or("–".into(), |[a, b]| format!("[{}, {}]", g(*a), g(*b)))
}

/// The residual of one recording against the base model (dots), what the
/// nuisance explains (grey) and the model with the found physics (blue).
fn curves_svg(c: &Curves, after_label: &str) -> String {
    let mut ys = c.residual.clone();
    ys.extend(&c.before);
    if let Some(a) = &c.after {
        ys.extend(a);
    }
    let f = Frame::new(&c.t, &ys);
    let mut b = String::new();
    f.axes(&mut b, "t, s", "recorded − base model, g");
    let step = (c.t.len() / 400).max(1);
    for (x, y) in c.t.iter().zip(&c.residual).step_by(step) {
        let _ = write!(
            b,
            r##"<circle cx="{:.1}" cy="{:.1}" r="1.6" fill="#d95f02"/>"##,
            f.px(*x),
            f.py(*y)
        );
    }
    b.push_str(&polyline(
        &f,
        &c.t,
        &c.before,
        r##"stroke="#777" stroke-width="1.5" stroke-dasharray="5 3""##,
    ));
    if let Some(a) = &c.after {
        b.push_str(&polyline(
            &f,
            &c.t,
            a,
            r##"stroke="#08519c" stroke-width="1.8""##,
        ));
    }
    let legend = if c.after.is_some() {
        format!("recorded − base (dots), base recalibrated (dashed), {after_label} (line)")
    } else {
        "recorded − base (dots), base recalibrated (dashed)".to_string()
    };
    let _ = write!(
        b,
        r#"<text x="{PAD}" y="18" font-size="12">{}: {}</text>"#,
        esc(&c.id),
        esc(&legend)
    );
    svg(&b, &format!("{} residual", c.id))
}

/// A file name for a recording's figure (its id, made safe).
fn figure_name(i: usize, id: &str) -> String {
    let safe: String = id
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .take(60)
        .collect();
    format!("residual-{i:02}-{safe}.svg")
}

fn blocks(d: &Diagnosis) -> Vec<Block> {
    use Block::*;
    let mut out = vec![
        Heading("Diagnosis".into()),
        Para(format!("**Verdict: `{}`.** {}", d.verdict, verdict_text(d))),
        Para(format!(
            "Recordings: {}; DEM runs: {}; wall time {:.1} s.",
            d.curves.len().max(d.noise.len()),
            d.dem_runs,
            d.wall_s
        )),
        Heading("Mismatch".into()),
        Table(
            vec![
                "located".into(),
                "p (family-wise)".into(),
                "max |z|".into(),
                "critical |z|".into(),
                "onset, s".into(),
            ],
            vec![vec![
                d.mismatch.located.to_string(),
                g(d.mismatch.p_value),
                format!("{:.2}", d.mismatch.statistic),
                format!("{:.2}", d.mismatch.critical_value),
                d.mismatch.onset_s.map_or("–".into(), sec),
            ]],
        ),
    ];
    if !d.mismatch.where_.is_empty() {
        out.push(Para("Where the residual departs (the scan's cells at or above its critical value, strongest first):".into()));
        out.push(Table(
            vec![
                "observable".into(),
                "recordings".into(),
                "window, s".into(),
                "factor".into(),
                "effect, σ".into(),
            ],
            d.mismatch
                .where_
                .iter()
                .map(|w| {
                    vec![
                        w.observable.clone(),
                        w.scenario_ids.join(", "),
                        format!("{}–{}", sec(w.window_s[0]), sec(w.window_s[1])),
                        w.factor.clone().unwrap_or_else(|| "–".into()),
                        format!("{:+.2}", w.effect_sigma),
                    ]
                })
                .collect(),
        ));
    }
    if !d.missing_physics.is_empty() {
        out.push(Heading("Missing physics".into()));
        let mut rows = Vec::new();
        for p in &d.missing_physics {
            for (k, v) in &p.parameters {
                rows.push(vec![
                    format!("`{}`", p.name),
                    k.clone(),
                    g(*v),
                    fmt_interval(p.interval90.get(k)),
                ]);
            }
        }
        out.push(Table(
            vec![
                "physics".into(),
                "parameter".into(),
                "value".into(),
                "90 % interval".into(),
            ],
            rows,
        ));
    }
    if let Some(gc) = &d.generic_correction {
        out.push(Heading(
            "Generic correction (a hypothesis, not physics)".into(),
        ));
        out.push(Table(
            vec!["where".into(), "g".into()],
            gc.iter().map(|(k, v)| vec![k.clone(), g(*v)]).collect(),
        ));
    }
    out.push(Heading("Fit".into()));
    out.push(Table(
        vec![
            "".into(),
            "RMSE, g".into(),
            "held-out RMSE, g".into(),
            "NLL".into(),
        ],
        [("before", &d.fit_before), ("after", &d.fit_after)]
            .iter()
            .map(|(n, f)| vec![n.to_string(), g(f.rmse), g(f.heldout_rmse), g(f.nll)])
            .collect(),
    ));
    if !d.calibrated_parameters.is_empty() {
        out.push(Para(
            "Base parameters recalibrated with it (the nuisance the mismatch must survive):".into(),
        ));
        out.push(Table(
            vec![
                "parameter".into(),
                "base".into(),
                "recalibrated".into(),
                "recordings move with it".into(),
            ],
            d.calibrated_parameters
                .iter()
                .map(|(k, c)| vec![k.clone(), g(c.base), g(c.value), c.sensitive.to_string()])
                .collect(),
        ));
    }
    if let Some(r) = &d.dem_refit {
        out.push(Heading("The found loss in the DEM".into()));
        let tau = r.parameters["relaxation_time_s"];
        let [lo, hi] = r.interval90["relaxation_time_s"];
        out.push(Para(format!(
            "The DEM counterpart of {}: the paste's creep, {}, fitted by {} DEM runs ({} seeds per τ, the hold time-rescaled). τ = {} s (90 %: {}–{} s{}), run at creep_speedup {}. RMSE {} g (held out {} g) against the base model's {} g; LRT {} — {}.",
            r.explains.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", "),
            r.family,
            r.dem_runs,
            r.replicates,
            g(tau),
            g(lo),
            g(hi),
            if r.at_grid_edge { ", open at the runs' end" } else { "" },
            g(r.creep_speedup),
            g(r.fit.rmse),
            g(r.fit.heldout_rmse),
            g(r.fit_base.rmse),
            g(r.lrt),
            if r.improves {
                "it improves the fit, and the saved model carries it"
            } else {
                "it does not improve the fit, and the saved model leaves it out"
            }
        )));
        if let Some(c) = &r.rescaling_check {
            out.push(Para(format!(
                "Rescaling check: τ = {} s at creep_speedup {} against {}: at most {} g apart, RMS {} in units of the DEM's spread and the noise.",
                g(c.relaxation_time_s),
                g(c.halved_speedup),
                g(c.creep_speedup),
                g(c.max_abs_diff_g),
                g(c.rms_diff_sigma)
            )));
        }
        out.push(Table(
            vec!["τ (s)".into(), "nll".into(), "RMSE (g)".into()],
            r.runs
                .iter()
                .map(|x| vec![g(x.relaxation_time_s), g(x.nll), g(x.rmse)])
                .collect(),
        ));
    }
    if let Some(m) = &d.augmented_model {
        out.push(Heading("The model it leaves".into()));
        out.push(Para(format!(
            "`--save-model` writes the recalibrated base model: {} parameter(s) written{}.",
            m.written.len(),
            if m.written.is_empty() {
                String::new()
            } else {
                format!(
                    " ({})",
                    m.written
                        .iter()
                        .map(|(k, v)| format!("`{k}` = {}", g(*v)))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            }
        )));
        if !m.not_written.is_empty() {
            out.push(Table(
                vec!["not in it".into(), "why".into()],
                m.not_written
                    .iter()
                    .map(|n| vec![format!("`{}`", n.name), n.reason.clone()])
                    .collect(),
            ));
        }
    }
    let after_label = match d.verdict {
        "identified" => "with the missing physics",
        _ => "with the generic correction",
    };
    if !d.curves.is_empty() {
        out.push(Heading("Residuals".into()));
        for (i, c) in d.curves.iter().enumerate() {
            out.push(Figure(
                figure_name(i, &c.id),
                curves_svg(c, after_label),
                format!("{}: recorded minus the base model", c.id),
            ));
        }
    }
    if !d.candidates.is_empty() {
        out.push(Heading("Candidates screened".into()));
        out.push(Table(
            vec![
                "physics".into(),
                "LRT".into(),
                "dof".into(),
                "p (adjusted)".into(),
                "ΔBIC".into(),
                "held-out gap closed".into(),
                "gates passed".into(),
                "gates failed".into(),
            ],
            d.candidates
                .iter()
                .map(|c| {
                    let e = &c.evidence;
                    vec![
                        format!("`{}`", c.name),
                        format!("{:.1}", e.lrt),
                        e.dof.to_string(),
                        g(e.p_adjusted),
                        format!("{:.1}", e.delta_bic),
                        e.heldout_gap_closed
                            .map_or("–".into(), |v| format!("{:.0} %", 100.0 * v)),
                        e.passed.join("; "),
                        e.failed.join("; "),
                    ]
                })
                .collect(),
        ));
    }
    if !d.not_screened.is_empty() {
        out.push(Heading("Not screened".into()));
        out.push(Table(
            vec!["physics".into(), "why".into()],
            d.not_screened
                .iter()
                .map(|n| vec![format!("`{}`", n.name), n.reason.clone()])
                .collect(),
        ));
    }
    out.push(Heading("Noise per recording".into()));
    out.push(Table(
        vec![
            "recording".into(),
            "σ white, g".into(),
            "σ AR(1), g".into(),
            "τ, s".into(),
            "readings".into(),
            "spikes dropped".into(),
            "effective readings".into(),
        ],
        d.noise
            .iter()
            .map(|n| {
                vec![
                    n.id.clone(),
                    g(n.sigma_white_g),
                    g(n.sigma_ar_g),
                    g(n.tau_s),
                    if n.readings == n.recorded_readings {
                        n.readings.to_string()
                    } else {
                        format!("{} (1 s means of {})", n.readings, n.recorded_readings)
                    },
                    n.spikes_dropped.to_string(),
                    format!("{:.0}", n.n_eff),
                ]
            })
            .collect(),
    ));
    out.push(Para(format!(
        "Baselines without the gates: AIC with i.i.d. noise would name {}, BIC {}.",
        d.baselines
            .aic_iid
            .as_deref()
            .map_or("nothing".into(), |n| format!("`{n}`")),
        d.baselines
            .bic_iid
            .as_deref()
            .map_or("nothing".into(), |n| format!("`{n}`")),
    )));
    out
}

fn md_cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// Markdown's `**b**` and `` `c` `` as HTML (the only marks the report uses),
/// the rest escaped.
fn html_inline(s: &str) -> String {
    let mut out = String::new();
    let (mut bold, mut code) = (false, false);
    let mut it = s.chars().peekable();
    while let Some(c) = it.next() {
        match c {
            '*' if it.peek() == Some(&'*') && !code => {
                it.next();
                out.push_str(if bold { "</strong>" } else { "<strong>" });
                bold = !bold;
            }
            '`' => {
                out.push_str(if code { "</code>" } else { "<code>" });
                code = !code;
            }
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            c => out.push(c),
        }
    }
    out
}

/// The report's files: `report.md`, `report.html` and one SVG per recording.
pub fn render(d: &Diagnosis) -> Vec<(String, String)> {
    let blocks = blocks(d);
    let mut md = String::new();
    let mut html = String::from(
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>Remora diagnosis</title>\
         <style>body{font-family:sans-serif;max-width:60em;margin:2em auto;padding:0 1em}\
         table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:.2em .5em;text-align:left}\
         figure{margin:1em 0}</style></head><body>\n",
    );
    let mut files = Vec::new();
    let mut first = true;
    for b in &blocks {
        match b {
            Block::Heading(h) => {
                let _ = writeln!(md, "{} {h}\n", if first { "#" } else { "##" });
                let tag = if first { "h1" } else { "h2" };
                let _ = writeln!(html, "<{tag}>{}</{tag}>", html_inline(h));
                first = false;
            }
            Block::Para(p) => {
                let _ = writeln!(md, "{p}\n");
                let _ = writeln!(html, "<p>{}</p>", html_inline(p));
            }
            Block::Table(head, rows) => {
                let _ = writeln!(
                    md,
                    "| {} |\n|{}|",
                    head.iter()
                        .map(|h| md_cell(h))
                        .collect::<Vec<_>>()
                        .join(" | "),
                    head.iter().map(|_| "---").collect::<Vec<_>>().join("|")
                );
                html.push_str("<table><tr>");
                for h in head {
                    let _ = write!(html, "<th>{}</th>", html_inline(h));
                }
                html.push_str("</tr>\n");
                for r in rows {
                    let _ = writeln!(
                        md,
                        "| {} |",
                        r.iter().map(|c| md_cell(c)).collect::<Vec<_>>().join(" | ")
                    );
                    html.push_str("<tr>");
                    for c in r {
                        let _ = write!(html, "<td>{}</td>", html_inline(c));
                    }
                    html.push_str("</tr>\n");
                }
                md.push('\n');
                html.push_str("</table>\n");
            }
            Block::Figure(name, svg, caption) => {
                let _ = writeln!(md, "![{}]({name})\n", md_cell(caption));
                let _ = writeln!(
                    html,
                    "<figure>{svg}<figcaption>{}</figcaption></figure>",
                    html_inline(caption)
                );
                files.push((name.clone(), svg.clone()));
            }
        }
    }
    html.push_str("</body></html>\n");
    files.insert(0, ("report.html".into(), html));
    files.insert(0, ("report.md".into(), md));
    files
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inline_marks_become_html_and_the_rest_is_escaped() {
        assert_eq!(
            html_inline("**Verdict: `a<b`.** x & y"),
            "<strong>Verdict: <code>a&lt;b</code>.</strong> x &amp; y"
        );
        assert_eq!(md_cell("a|b"), "a\\|b");
        assert_eq!(figure_name(3, "drip 1/a"), "residual-03-drip_1_a.svg");
    }
}
