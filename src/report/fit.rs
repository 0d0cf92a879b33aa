//! Text reports of a response-surface fit in Design-Expert's layout: the
//! ANOVA table, the fit statistics, the coded and actual equations, the
//! fit summary, the diagnostics and Box–Cox. Used by `remora fit`, `remora
//! study` and the service's text report; the JSON view is the analysis's own
//! (`Analysis::json`).

use crate::doe::{self, fit::FitResult, Analysis};
use std::fmt::Write as _;

pub fn num(v: Option<f64>, w: usize) -> String {
    match v {
        None => format!("{:>w$}", ""),
        Some(x) if !x.is_finite() => format!("{:>w$}", "-"),
        Some(x) => {
            let a = x.abs();
            if a != 0.0 && !(1e-4..1e6).contains(&a) {
                format!("{x:>w$.4e}")
            } else {
                format!("{x:>w$.6}")
            }
        }
    }
}

pub fn pfmt(p: Option<f64>) -> String {
    match p {
        None => format!("{:>10}", ""),
        Some(p) if p < 0.0001 => format!("{:>10}", "< 0.0001"),
        Some(p) => format!("{p:>10.4}"),
    }
}

fn letter_label(fit: &FitResult, source: &str) -> String {
    // "A-Name" for main effects, as Design-Expert prints them.
    let k = fit.factors.len();
    match doe::Term::parse(source, k) {
        Ok(t) if t.order() == 1 && source.len() == 1 => {
            let i = t.powers.iter().position(|&e| e == 1).unwrap_or(0);
            format!("{source}-{}", fit.factors[i].name)
        }
        _ => source.to_string(),
    }
}

pub fn render_fit(fit: &FitResult, diagnostics: bool) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Response: {}   ({} runs, {} distinct points, model terms: {})",
        fit.response,
        fit.n,
        fit.n_distinct_points,
        fit.terms[1..].join(" ")
    );
    let _ = writeln!(s, "Factors (coded -1..+1):");
    for (i, f) in fit.factors.iter().enumerate() {
        let u = if f.unit.is_empty() {
            String::new()
        } else {
            format!(" [{}]", f.unit)
        };
        let _ = writeln!(
            s,
            "  {} = {}{}: {} .. {}",
            doe::factor::letter(i),
            f.name,
            u,
            f.low,
            f.high
        );
    }
    let _ = writeln!(
        s,
        "\nANOVA for the response surface model (Type III partial sums of squares)"
    );
    let _ = writeln!(
        s,
        "{:<28}{:>16}{:>5}{:>16}{:>14}{:>10}",
        "Source", "Sum of Squares", "df", "Mean Square", "F-value", "p-value"
    );
    for r in &fit.anova {
        let sig = match (r.source.as_str(), r.p_value) {
            // F = MS / 0: the replicates measured no noise to test against
            ("Lack of Fit", Some(p)) if p.is_nan() => "not testable (pure error 0)",
            (_, Some(p)) if p.is_nan() => "",
            ("Lack of Fit", Some(p)) => {
                if p < 0.05 {
                    "significant"
                } else {
                    "not significant"
                }
            }
            (_, Some(p)) if r.source == "Model" => {
                if p < 0.05 {
                    "significant"
                } else {
                    "not significant"
                }
            }
            _ => "",
        };
        let _ = writeln!(
            s,
            "{:<28}{}{:>5}{}{}{}  {}",
            letter_label(fit, &r.source),
            num(r.sum_of_squares, 16),
            r.df.map(|d| d.to_string()).unwrap_or_default(),
            num(r.mean_square, 16),
            num(r.f_value, 14),
            pfmt(r.p_value),
            sig
        );
    }
    if !fit.block_effects.0.is_empty() {
        let _ = writeln!(
            s,
            "Block effects (sum to zero; predictions are at the average block): {}",
            fit.block_effects
                .0
                .iter()
                .map(|(b, e)| format!("{b}: {e:.6}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let st = &fit.fit_statistics;
    let _ = writeln!(s, "\nFit statistics");
    let _ = writeln!(
        s,
        "  Std. Dev.   {:>12.6}    R²            {:>10.6}",
        st.std_dev, st.r_squared
    );
    let _ = writeln!(
        s,
        "  Mean        {:>12.6}    Adjusted R²   {:>10.6}",
        st.mean, st.adj_r_squared
    );
    let _ = writeln!(
        s,
        "  C.V. %      {:>12.6}    Predicted R²  {:>10.6}",
        st.cv_percent, st.pred_r_squared
    );
    let _ = writeln!(
        s,
        "  PRESS       {:>12.6}    Adeq Precision{:>10.6}",
        st.press, st.adeq_precision
    );
    let _ = writeln!(s, "\nCoefficients in coded units");
    let _ = writeln!(
        s,
        "{:<12}{:>14}{:>5}{:>14}{:>14}{:>14}{:>10}{:>10}",
        "Term", "Estimate", "df", "Std. Error", "95% CI Low", "95% CI High", "p-value", "VIF"
    );
    for c in &fit.coefficients {
        let _ = writeln!(
            s,
            "{:<12}{}{:>5}{}{}{}{}{}",
            c.term,
            num(Some(c.estimate), 14),
            1,
            num(Some(c.std_error), 14),
            num(Some(c.ci_low), 14),
            num(Some(c.ci_high), 14),
            pfmt(Some(c.p_value)),
            c.vif.map(|v| format!("{v:>10.4}")).unwrap_or_default()
        );
    }
    let _ = writeln!(
        s,
        "\nEquation in coded units\n  {} =\n{}",
        fit.response,
        equation_lines(&fit.equation_coded.0)
    );
    let _ = writeln!(
        s,
        "Equation in actual units\n  {} =\n{}",
        fit.response,
        equation_lines(&fit.equation_actual.0)
    );
    if let Some(c) = &fit.canonical {
        let _ = writeln!(s, "Canonical analysis");
        let _ = writeln!(
            s,
            "  eigenvalues: {}",
            c.eigenvalues
                .iter()
                .map(|v| format!("{v:.6}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        match (
            &c.stationary_point_coded,
            &c.stationary_point_actual,
            c.predicted_at_stationary,
        ) {
            (Some(xc), Some(xa), Some(p)) => {
                let _ = writeln!(
                    s,
                    "  stationary point ({}{}):",
                    c.nature,
                    if c.inside_cube {
                        ", inside the cube"
                    } else {
                        ", outside the cube"
                    }
                );
                for (i, f) in fit.factors.iter().enumerate() {
                    let _ = writeln!(s, "    {} = {:.6} (coded {:.6})", f.name, xa[i], xc[i]);
                }
                let _ = writeln!(s, "  predicted there: {p:.6}");
            }
            _ => {
                let _ = writeln!(s, "  no unique stationary point ({})", c.nature);
            }
        }
    }
    if diagnostics {
        let _ = writeln!(s, "\nDiagnostics");
        let _ = writeln!(
            s,
            "{:>4}{:>14}{:>14}{:>14}{:>10}{:>12}{:>12}{:>10}{:>10}",
            "Run",
            "Actual",
            "Predicted",
            "Residual",
            "Leverage",
            "Int.Stud.",
            "Ext.Stud.",
            "Cook's D",
            "DFFITS"
        );
        for d in &fit.diagnostics {
            let _ = writeln!(
                s,
                "{:>4}{}{}{}{:>10.4}{:>12.4}{:>12.4}{:>10.4}{:>10.4}",
                d.run,
                num(Some(d.actual), 14),
                num(Some(d.predicted), 14),
                num(Some(d.residual), 14),
                d.leverage,
                d.internally_studentized,
                d.externally_studentized,
                d.cooks_distance,
                d.dffits
            );
        }
    }
    s
}

fn equation_lines(eq: &[(String, f64)]) -> String {
    let mut s = String::new();
    for (i, (t, c)) in eq.iter().enumerate() {
        let sign = if *c < 0.0 {
            "-"
        } else if i == 0 {
            " "
        } else {
            "+"
        };
        let term = if t == "Intercept" {
            String::new()
        } else {
            format!(" * {t}")
        };
        let _ = writeln!(s, "    {sign} {:.6}{term}", c.abs());
    }
    s
}

pub fn render_analysis(an: &Analysis, diagnostics: bool) -> String {
    let mut s = String::new();
    if let Some(fs) = &an.fit_summary {
        let _ = writeln!(s, "Fit summary (suggested model: {})", fs.suggested);
        let _ = writeln!(s, "  ({})", fs.note);
        let _ = writeln!(
            s,
            "{:<24}{:>16}{:>5}{:>16}{:>14}{:>10}",
            "Sequential SS", "Sum of Squares", "df", "Mean Square", "F-value", "p-value"
        );
        for r in &fs.sequential {
            let _ = writeln!(
                s,
                "{:<24}{}{:>5}{}{}{}{}",
                r.source,
                num(Some(r.sum_of_squares), 16),
                r.df,
                num(r.mean_square, 16),
                num(r.f_value, 14),
                pfmt(r.p_value),
                if r.aliased { "  aliased" } else { "" }
            );
        }
        let _ = writeln!(
            s,
            "{:<24}{:>16}{:>5}{:>16}{:>14}{:>10}",
            "Lack of fit", "Sum of Squares", "df", "Mean Square", "F-value", "p-value"
        );
        for r in &fs.lack_of_fit {
            let _ = writeln!(
                s,
                "{:<24}{}{:>5}{}{}{}{}",
                r.source,
                num(Some(r.sum_of_squares), 16),
                r.df,
                num(r.mean_square, 16),
                num(r.f_value, 14),
                pfmt(r.p_value),
                if r.aliased { "  aliased" } else { "" }
            );
        }
        let _ = writeln!(
            s,
            "{:<24}{:>12}{:>12}{:>12}{:>14}{:>14}",
            "Model summary", "Std. Dev.", "R²", "Adj. R²", "Pred. R²", "PRESS"
        );
        for r in &fs.model_summary {
            let _ = writeln!(
                s,
                "{:<24}{:>12.6}{:>12.6}{:>12.6}{:>14.6}{:>14.6}",
                r.source, r.std_dev, r.r_squared, r.adj_r_squared, r.pred_r_squared, r.press
            );
        }
        s.push('\n');
    }
    if let Some(red) = &an.reduction {
        let _ = writeln!(
            s,
            "Backward elimination (alpha to exit {}, hierarchy kept)",
            red.alpha_out
        );
        for st in &red.steps {
            let _ = writeln!(s, "  removed {:<8} p = {:.4}", st.removed, st.p_value);
        }
        let _ = writeln!(s, "  final terms: {}\n", red.final_terms.join(" "));
    }
    s.push_str(&render_fit(&an.fit, diagnostics));
    if let Some(r) = &an.ridge {
        let _ = writeln!(s, "\nRidge analysis (stationary point outside the cube)");
        let _ = writeln!(
            s,
            "{:>8}  {:>14}  {:>14}",
            "radius", "max predicted", "min predicted"
        );
        for (a, d) in r.ascent.iter().zip(&r.descent) {
            let _ = writeln!(
                s,
                "{:>8.3}  {:>14.6}  {:>14.6}",
                a.radius, a.predicted, d.predicted
            );
        }
    }
    if let Some(b) = &an.box_cox {
        let _ = writeln!(
            s,
            "\nBox-Cox: best lambda {:.3} (95% CI {:.2} .. {:.2}); recommended transform: {}",
            b.best_lambda, b.ci_low, b.ci_high, b.recommendation
        );
    }
    if let Some(n) = &an.noise {
        let _ = writeln!(s, "\nReplicate noise: {}", n.verdict);
    }
    s
}

// ---------------------------------------------------------------- optimize
