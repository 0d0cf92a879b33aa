//! Text reports of a study: each response's analysis (or why there is none),
//! the optimum and the confirmation run. Used by `remora study` and the
//! service's text report (`GET /api/v1/studies/{id}/report`).

use crate::study::ResponseAnalysis;
use serde_json::Value;

pub fn short(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if (1e-3..1e6).contains(&v.abs()) {
        let s = format!("{v:.6}");
        let t = s.trim_end_matches('0').trim_end_matches('.');
        t.to_string()
    } else {
        let s = format!("{v:.5e}");
        match s.split_once('e') {
            Some((m, e)) if m.contains('.') => {
                format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
            }
            _ => s,
        }
    }
}

pub fn render_response(an: &ResponseAnalysis) -> String {
    let head = format!("== {} ==\n", an.response());
    match an {
        ResponseAnalysis::Fitted(a) => head + &super::fit::render_analysis(a, false),
        ResponseAnalysis::Constant { value, runs, .. } => format!(
            "{head}constant: all {runs} runs gave {} — no ANOVA exists (no variance to analyse), \
             and its goal cannot steer the optimum\n",
            short(*value)
        ),
        ResponseAnalysis::NotEstimable { reason, .. } => {
            format!("{head}no ANOVA: {reason}\n")
        }
    }
}

pub fn render_optimum(o: &Value) -> String {
    let mut s = String::from("== Optimum ==\n");
    for w in o["warnings"].as_array().into_iter().flatten() {
        s += &format!("warning: {}\n", w.as_str().unwrap_or_default());
    }
    let sols = o["solutions"].as_array().cloned().unwrap_or_default();
    if sols.is_empty() {
        s += &format!(
            "no solution: {}\n",
            o["reason"].as_str().unwrap_or("none found")
        );
    }
    for sol in sols.iter().take(5) {
        s += &format!(
            "Solution {}  desirability {:.4}\n",
            sol["rank"],
            sol["desirability"].as_f64().unwrap_or(f64::NAN)
        );
        let names = o["factors"].as_array().cloned().unwrap_or_default();
        for k in names.iter().filter_map(Value::as_str) {
            if let Some(v) = sol["factors"][k].as_f64() {
                s += &format!("    {k} = {}\n", short(v));
            }
        }
        for (k, v) in sol["predicted"].as_object().into_iter().flatten() {
            s += &format!(
                "    predicted {k} = {}\n",
                v.as_f64().map_or("-".into(), short)
            );
        }
    }
    s
}

pub fn render_confirmation(c: &Value) -> String {
    let status = c["status"].as_str().unwrap_or("?");
    let mut s = format!("Confirmation run: {status}");
    if let Some(f) = c["factors"].as_object() {
        let at: Vec<String> = f
            .iter()
            .map(|(k, v)| format!("{k} = {}", v.as_f64().map_or("-".into(), short)))
            .collect();
        s += &format!(" at {}", at.join(", "));
    }
    s.push('\n');
    for ch in c["checks"].as_array().into_iter().flatten() {
        let g = |k: &str| ch[k].as_f64().map_or("-".into(), short);
        s += &format!(
            "    {}: observed {}, predicted {} (95% PI {} .. {}): {}\n",
            ch["response"].as_str().unwrap_or("?"),
            g("observed_mean"),
            g("predicted"),
            g("pi_low"),
            g("pi_high"),
            if ch["inside"] == true {
                "inside"
            } else {
                "OUTSIDE"
            }
        );
    }
    if let Some(e) = c["error"].as_str() {
        s += &format!("    error: {e}\n");
    }
    s
}

/// The comparison step (`GET /api/v1/studies/{id}/comparison`): per
/// response, each arm's mean ± SD over its replicates, the optimum's
/// improvement in % of the baseline's mean with its interval, and the SD
/// reduction (the paper's "stability improved by …%").
pub fn render_comparison(c: &Value) -> String {
    let status = c["status"].as_str().unwrap_or("?");
    let name = c["baseline"]["name"].as_str().unwrap_or("baseline");
    let mut s = String::from("== Comparison ==\n");
    if status == "not_configured" {
        s += &format!(
            "none: {}\n",
            c["reason"].as_str().unwrap_or("not configured")
        );
        return s;
    }
    let level = c["level"].as_f64().unwrap_or(0.95) * 100.0;
    s += &format!(
        "the optimum against {name}: {} replicates each, {status}\n",
        c["replicates"]
    );
    for r in c["runs"].as_array().into_iter().flatten() {
        if let Some(e) = r["error"].as_str().filter(|_| r["status"] == "failed") {
            s += &format!(
                "    {} replicate {} (seed {}) failed: {e}\n",
                r["arm"].as_str().unwrap_or("?"),
                r["replicate"],
                r["seed"]
            );
        }
    }
    let Some(resp) = c["responses"].as_object() else {
        return s;
    };
    let ms = |a: &Value| {
        format!(
            "{} ± {}",
            a["mean"].as_f64().map_or("-".into(), short),
            a["std_dev"].as_f64().map_or("-".into(), short)
        )
    };
    s += &format!(
        "{:<22}{:>10}{:>24}{:>24}{:>34}{:>14}\n",
        "response",
        "goal",
        format!("{name:.20}"),
        "optimum",
        format!("improvement ({level:.0}% CI)"),
        "SD reduction"
    );
    for (k, v) in resp {
        let imp = match (
            v["improvement_percent"].as_f64(),
            v["improvement_ci"].as_array(),
        ) {
            (Some(p), Some(ci)) if ci.len() == 2 => format!(
                "{p:+.1} % ({:+.1} .. {:+.1})",
                ci[0].as_f64().unwrap_or(f64::NAN),
                ci[1].as_f64().unwrap_or(f64::NAN)
            ),
            (Some(p), _) => format!("{p:+.1} % (no CI)"),
            _ => "-".into(),
        };
        let sd = v["comparison"]["sd_reduction_percent"]
            .as_f64()
            .map_or("-".into(), |x| format!("{x:.1} %"));
        s += &format!(
            "{:<22}{:>10}{:>24}{:>24}{:>34}{:>14}\n",
            k,
            v["goal"].as_str().unwrap_or("-"),
            ms(&v["baseline"]),
            ms(&v["optimum"]),
            imp,
            sd
        );
        if let Some(why) = v["reason"].as_str() {
            s += &format!("    {k}: {why}\n");
        } else if v["significant"] == false {
            s += &format!(
                "    {k}: the difference is inside the replicates' noise ({level:.0}% CI of the difference spans 0)\n"
            );
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::short;

    #[test]
    fn numbers_print_in_six_significant_digits_without_trailing_zeros() {
        assert_eq!(short(5e-7), "5e-7");
        assert_eq!(short(1.28913e-5), "1.28913e-5");
        assert_eq!(short(12.494131262), "12.494131");
        assert_eq!(short(0.0), "0");
        assert_eq!(short(3.0), "3");
        assert_eq!(short(2.5e7), "2.5e7");
    }
}
