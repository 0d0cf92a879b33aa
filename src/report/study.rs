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
