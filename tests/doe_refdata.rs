//! The reference analyses in `../shared/refdata/rsm/ref_*.json` (statsmodels 0.15,
//! scipy 1.17) as cargo tests against the `doe` library: every ANOVA row, fit
//! statistic, coefficient (estimate, SE, t, p, CI, VIF), both equations, fitted
//! values, leverages, the canonical analysis, the fit summary and backward
//! elimination agree to 1e-6 relative. A missing reference file fails the test.

use remora::doe::{
    dist::f_sf, fit::fit_terms, reduce::backward_elimination, summary::fit_summary, Factor,
    FitResult, ModelSpec, Observations, Term,
};
use serde_json::Value;
use std::path::PathBuf;

const REL: f64 = 1e-6;
const ABS: f64 = 1e-9;

fn refdir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/refdata/rsm")
}

fn load(name: &str) -> Value {
    let p = refdir().join(name);
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| {
        panic!(
            "reference file {} is missing or unreadable: {e}",
            p.display()
        )
    });
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: not JSON: {e}", p.display()))
}

struct Checker {
    label: String,
    bad: Vec<String>,
    count: usize,
}

impl Checker {
    fn new(label: &str) -> Checker {
        Checker {
            label: label.into(),
            bad: vec![],
            count: 0,
        }
    }
    fn num(&mut self, what: &str, got: f64, want: &Value) {
        let Some(w) = want.as_f64() else { return };
        self.count += 1;
        let ok = (got - w).abs() <= ABS.max(REL * got.abs().max(w.abs()));
        if !ok {
            self.bad
                .push(format!("{}: {what}: got {got}, reference {w}", self.label));
        }
    }
    fn opt(&mut self, what: &str, got: Option<f64>, want: &Value) {
        match (got, want.is_null()) {
            (Some(g), false) => self.num(what, g, want),
            (None, true) => {}
            (g, _) => {
                self.count += 1;
                self.bad.push(format!(
                    "{}: {what}: got {g:?}, reference {want}",
                    self.label
                ));
            }
        }
    }
    fn finish(self) {
        assert!(self.count > 0, "{}: nothing compared", self.label);
        assert!(
            self.bad.is_empty(),
            "{} of {} numbers disagree:\n{}",
            self.bad.len(),
            self.count,
            self.bad.join("\n")
        );
    }
}

fn observations(r: &Value) -> Observations {
    let factors: Vec<Factor> = r["factors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            Factor::new(
                f["name"].as_str().unwrap(),
                f["unit"].as_str().unwrap_or(""),
                f["low"].as_f64().unwrap(),
                f["high"].as_f64().unwrap(),
            )
            .unwrap()
        })
        .collect();
    let runs: Vec<Vec<f64>> = r["design_coded_standard_order"]
        .as_array()
        .unwrap()
        .iter()
        .map(|row| {
            row.as_array()
                .unwrap()
                .iter()
                .zip(&factors)
                .map(|(c, f)| f.to_actual(c.as_f64().unwrap()))
                .collect()
        })
        .collect();
    let y: Vec<f64> = r["response"]["values"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    Observations::new(factors, runs, r["response"]["name"].as_str().unwrap(), y).unwrap()
}

fn analysis(r: &Value) -> &Value {
    if r["analysis"].is_object() {
        &r["analysis"]
    } else {
        &r["analysis_of_reconstructed_data"]
    }
}

fn terms_of(names: &Value, k: usize) -> Vec<Term> {
    let mut v = vec![Term::intercept(k)];
    for n in names.as_array().unwrap() {
        v.push(Term::parse(n.as_str().unwrap(), k).unwrap());
    }
    v
}

/// Compares one fitted model with a reference model block (full_quadratic or final_model).
fn check_model(c: &mut Checker, fit: &FitResult, m: &Value) {
    assert_eq!(
        fit.terms[1..].to_vec(),
        m["terms"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| t.as_str().unwrap().to_string())
            .collect::<Vec<_>>(),
        "{}: term order",
        c.label
    );
    for row in m["anova_type3"].as_array().unwrap() {
        let src = row["source"].as_str().unwrap();
        let Some(g) = fit.anova_row(src) else {
            c.bad.push(format!("{}: ANOVA row {src} missing", c.label));
            continue;
        };
        c.opt(&format!("anova[{src}].ss"), g.sum_of_squares, &row["ss"]);
        c.opt(
            &format!("anova[{src}].df"),
            g.df.map(|d| d as f64),
            &row["df"],
        );
        if !row["ms"].is_null() {
            c.opt(&format!("anova[{src}].ms"), g.mean_square, &row["ms"]);
        }
        if !row["f"].is_null() || g.f_value.is_some() {
            c.opt(&format!("anova[{src}].f"), g.f_value, &row["f"]);
            c.opt(&format!("anova[{src}].p"), g.p_value, &row["p"]);
        }
    }
    let fs = &m["fit_statistics"];
    let s = &fit.fit_statistics;
    for (k, v) in [
        ("std_dev", s.std_dev),
        ("mean", s.mean),
        ("cv_percent", s.cv_percent),
        ("r2", s.r_squared),
        ("adj_r2", s.adj_r_squared),
        ("pred_r2", s.pred_r_squared),
        ("press", s.press),
        ("adeq_precision", s.adeq_precision),
    ] {
        c.num(&format!("fit_statistics.{k}"), v, &fs[k]);
    }
    let coefs = m["coefficients_coded"].as_array().unwrap();
    assert_eq!(
        fit.coefficients.len(),
        coefs.len(),
        "{}: number of coefficients",
        c.label
    );
    assert_eq!(fit.coefficients[0].term, "Intercept");
    for (g, w) in fit.coefficients.iter().zip(coefs) {
        let t = w["term"].as_str().unwrap();
        assert_eq!(g.term, t, "{}: coefficient order", c.label);
        c.num(&format!("coef[{t}].estimate"), g.estimate, &w["coef"]);
        c.num(&format!("coef[{t}].se"), g.std_error, &w["se"]);
        c.num(&format!("coef[{t}].t"), g.t_value, &w["t"]);
        c.num(&format!("coef[{t}].p"), g.p_value, &w["p"]);
        c.num(&format!("coef[{t}].ci_low"), g.ci_low, &w["ci95_low"]);
        c.num(&format!("coef[{t}].ci_high"), g.ci_high, &w["ci95_high"]);
        c.opt(&format!("coef[{t}].vif"), g.vif, &w["vif"]);
    }
    for (t, w) in m["equation_coded"].as_object().unwrap() {
        c.opt(
            &format!("equation_coded[{t}]"),
            fit.equation_coded.get(t),
            w,
        );
    }
    let ea = m["equation_actual"]["coefficients"].as_object().unwrap();
    assert_eq!(
        fit.equation_actual.0.len(),
        ea.len(),
        "{}: actual equation terms",
        c.label
    );
    for (t, w) in ea {
        // Actual-unit coefficients are recovered by statsmodels from an ill-conditioned
        // actual-unit fit; compare to the precision that fit carries.
        let g = fit.equation_actual.get(t);
        match (g, w.as_f64()) {
            (Some(g), Some(w)) => {
                c.count += 1;
                if (g - w).abs() > 1e-8_f64.max(1e-6 * w.abs()) {
                    c.bad.push(format!(
                        "{}: equation_actual[{t}]: got {g}, reference {w}",
                        c.label
                    ));
                }
            }
            _ => c
                .bad
                .push(format!("{}: equation_actual[{t}] missing", c.label)),
        }
    }
    for (i, d) in fit.diagnostics.iter().enumerate() {
        c.num(&format!("fitted[{i}]"), d.predicted, &m["fitted"][i]);
        c.num(&format!("residual[{i}]"), d.residual, &m["residuals"][i]);
        c.num(&format!("leverage[{i}]"), d.leverage, &m["leverage"][i]);
    }
    c.num(
        "n_distinct_points",
        fit.n_distinct_points as f64,
        &m["n_distinct_points"],
    );
    let can = &m["canonical"];
    let g = fit.canonical.as_ref().expect("canonical analysis");
    let mut ev: Vec<f64> = can["eigenvalues"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    ev.sort_by(|a, b| b.total_cmp(a));
    for (i, w) in ev.iter().enumerate() {
        c.num(
            &format!("eigenvalue[{i}]"),
            g.eigenvalues[i],
            &Value::from(*w),
        );
    }
    if can["stationary_point_coded"].is_array() {
        let xs = g.stationary_point_coded.as_ref().expect("stationary point");
        let xa = g.stationary_point_actual.as_ref().unwrap();
        for i in 0..xs.len() {
            c.num(
                &format!("stationary_coded[{i}]"),
                xs[i],
                &can["stationary_point_coded"][i],
            );
            c.num(
                &format!("stationary_actual[{i}]"),
                xa[i],
                &can["stationary_point_actual"][i],
            );
        }
        c.opt(
            "predicted_at_stationary",
            g.predicted_at_stationary,
            &can["predicted_at_stationary"],
        );
        assert_eq!(
            g.nature,
            can["nature"].as_str().unwrap(),
            "{}: nature",
            c.label
        );
        assert_eq!(
            g.inside_cube,
            can["inside_cube"].as_bool().unwrap(),
            "{}: inside_cube",
            c.label
        );
        c.opt(
            "distance_from_center",
            g.distance_from_center,
            &can["distance_from_center_coded"],
        );
    } else {
        assert!(
            g.stationary_point_coded.is_none(),
            "{}: B should be singular",
            c.label
        );
        assert_eq!(g.nature, "B singular");
    }
}

fn check_file(name: &str) {
    let r = load(name);
    let obs = observations(&r);
    let k = obs.factors.len();
    let an = analysis(&r);
    let fq = &an["full_quadratic"];

    let mut c = Checker::new(&format!("{name} full quadratic"));
    let fit = remora::doe::fit::fit(&obs, &ModelSpec::Quadratic).unwrap();
    check_model(&mut c, &fit, fq);
    c.finish();

    // Fit summary.
    let mut c = Checker::new(&format!("{name} fit summary"));
    let fs = fit_summary(&obs).unwrap();
    let des = &an["design_expert_fit_summary"];
    for w in des["sequential_model_ss_type1"].as_array().unwrap() {
        let src = w["source"].as_str().unwrap();
        let g = fs
            .sequential
            .iter()
            .find(|r| r.source == src)
            .unwrap_or_else(|| panic!("{name}: sequential row {src} missing"));
        c.num(&format!("seq[{src}].ss"), g.sum_of_squares, &w["ss"]);
        c.num(&format!("seq[{src}].df"), g.df as f64, &w["df"]);
        if !w["ms"].is_null() {
            c.opt(&format!("seq[{src}].ms"), g.mean_square, &w["ms"]);
        }
        if !w["f"].is_null() {
            c.opt(&format!("seq[{src}].f"), g.f_value, &w["f"]);
            c.opt(&format!("seq[{src}].p"), g.p_value, &w["p"]);
        }
        if let Some(a) = w["aliased"].as_bool() {
            assert_eq!(g.aliased, a, "{name}: seq[{src}].aliased");
        }
    }
    for w in des["lack_of_fit_tests"].as_array().unwrap() {
        let src = w["source"].as_str().unwrap();
        let g = fs
            .lack_of_fit
            .iter()
            .find(|r| r.source == src)
            .unwrap_or_else(|| panic!("{name}: LOF row {src} missing"));
        c.num(&format!("lof[{src}].ss"), g.sum_of_squares, &w["ss"]);
        c.num(&format!("lof[{src}].df"), g.df as f64, &w["df"]);
        if !w["f"].is_null() {
            c.opt(&format!("lof[{src}].ms"), g.mean_square, &w["ms"]);
            c.opt(&format!("lof[{src}].f"), g.f_value, &w["f"]);
            c.opt(&format!("lof[{src}].p"), g.p_value, &w["p"]);
        }
    }
    for w in des["model_summary_statistics"].as_array().unwrap() {
        let src = w["source"].as_str().unwrap();
        let g = fs
            .model_summary
            .iter()
            .find(|r| r.source == src)
            .unwrap_or_else(|| panic!("{name}: summary row {src} missing"));
        c.num(&format!("summary[{src}].std_dev"), g.std_dev, &w["std_dev"]);
        c.num(&format!("summary[{src}].r2"), g.r_squared, &w["r2"]);
        c.num(
            &format!("summary[{src}].adj_r2"),
            g.adj_r_squared,
            &w["adj_r2"],
        );
        c.num(
            &format!("summary[{src}].pred_r2"),
            g.pred_r_squared,
            &w["pred_r2"],
        );
        c.num(&format!("summary[{src}].press"), g.press, &w["press"]);
    }
    c.finish();

    // Backward elimination.
    let be = &an["backward_elimination"];
    let mut c = Checker::new(&format!("{name} backward elimination"));
    let full = ModelSpec::Quadratic.terms(k).unwrap();
    let red = backward_elimination(&obs, &full, be["alpha_out"].as_f64().unwrap()).unwrap();
    let steps = be["steps"].as_array().unwrap();
    assert_eq!(
        red.steps.len(),
        steps.len(),
        "{name}: number of elimination steps"
    );
    for (g, w) in red.steps.iter().zip(steps) {
        assert_eq!(
            g.removed,
            w["removed"].as_str().unwrap(),
            "{name}: removal order"
        );
        c.num(&format!("step[{}].p", g.removed), g.p_value, &w["p"]);
        let wel = w["eligible_p"].as_object().unwrap();
        assert_eq!(
            g.eligible.len(),
            wel.len(),
            "{name}: eligible terms at step removing {}",
            g.removed
        );
        for (t, p) in &g.eligible {
            c.num(&format!("step[{}].eligible[{t}]", g.removed), *p, &wel[t]);
        }
    }
    let want_final: Vec<String> = be["final_terms"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_str().unwrap().to_string())
        .collect();
    assert_eq!(red.final_terms, want_final, "{name}: final terms");
    let fin = fit_terms(&obs, &terms_of(&be["final_model"]["terms"], k)).unwrap();
    check_model(&mut c, &fin, &be["final_model"]);
    c.finish();
}

#[test]
fn doe_ref_a_seed_table3() {
    check_file("ref_A_seed_table3.json");
}

#[test]
fn doe_ref_b_myers_montgomery() {
    check_file("ref_B_myers_montgomery_ex7_5.json");
}

#[test]
fn doe_ref_s4_four_factor() {
    check_file("ref_S4_synthetic_4factor.json");
}

/// The seed paper's Table 3: each p follows from its (rounded) F and df.
#[test]
fn doe_table3_p_values_follow_from_f() {
    let r = load("ref_A_seed_table3.json");
    let resid_df = 7.0;
    let mut checked = 0;
    for row in r["published_table3"].as_array().unwrap() {
        let (Some(f), Some(p)) = (row["f"].as_f64(), row["p"].as_f64()) else {
            continue;
        };
        let src = row["source"].as_str().unwrap();
        let df1 = row["df"].as_f64().unwrap();
        let df2 = if src.eq_ignore_ascii_case("lack of fit") {
            4.0
        } else {
            resid_df
        };
        let got = f_sf(f, df1, df2);
        // The published p was computed from the unrounded F; the F printed to 3–4
        // significant digits moves p by at most about 0.0015.
        assert!(
            (got - p).abs() <= 0.0015,
            "{src}: F = {f} on ({df1}, {df2}) gives p = {got}, Table 3 prints {p}"
        );
        checked += 1;
    }
    assert_eq!(checked, 11, "Model, nine terms and Lack of Fit");
    // The headline example, to the printed precision.
    assert_eq!(format!("{:.4}", f_sf(3.87, 9.0, 7.0)), "0.0441");
    // And against scipy's recomputation from the printed F, to 1e-6.
    for ch in r["consistency_checks"].as_array().unwrap() {
        let name = ch["check"].as_str().unwrap();
        let Some(rest) = name.split("P(F(").nth(1) else {
            continue;
        };
        let dfs: Vec<f64> = rest
            .split(')')
            .next()
            .unwrap()
            .split(',')
            .map(|s| s.trim().parse().unwrap())
            .collect();
        let src = name.split(':').next().unwrap();
        let f = r["published_table3"]
            .as_array()
            .unwrap()
            .iter()
            .find(|row| row["source"].as_str().unwrap().eq_ignore_ascii_case(src))
            .and_then(|row| row["f"].as_f64())
            .unwrap();
        let got = f_sf(f, dfs[0], dfs[1]);
        let want = ch["recomputed"].as_f64().unwrap();
        assert!(
            (got - want).abs() <= 1e-6 * want,
            "{src}: statrs {got} vs scipy {want}"
        );
        assert!(ch["consistent"].as_bool().unwrap());
    }
}
