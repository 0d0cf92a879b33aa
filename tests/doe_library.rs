//! Library-level checks of the parts the reference files do not cover: the
//! stability comparison, desirability, ridge analysis, Box–Cox, the suggested
//! model, confirmation runs, and `doe::analyze` as the service calls it.

use remora::doe::canonical::ridge_analysis;
use remora::doe::compare::compare;
use remora::doe::design::box_behnken;
use remora::doe::fit::fit;
use remora::doe::optimize::{
    confirm, optimize, Goal, OptimizeOptions, Region, ResolvedGoal, ResponseGoal,
};
use remora::doe::{analyze, AnalysisOptions, DoeError, Factor, ModelSpec, Observations};
use remora::rng::Rng;

fn rel(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn doe_compare_matches_hand_computation() {
    // Statistics recomputed independently (Python, statistics module).
    let a = [20.1, 22.3, 19.8, 25.0, 18.7, 23.4, 21.9, 17.5, 24.2, 20.6];
    let b = [21.0, 21.8, 20.9, 22.4, 21.2, 21.5, 20.7, 22.0, 21.6, 21.1];
    let c = compare(&a, &b).unwrap();
    assert!(rel(c.a.std_dev, 2.4318488622628025));
    assert!(rel(c.b.std_dev, 0.5370702416299422));
    assert!(rel(c.sd_reduction_percent, 77.91514719668041));
    assert!(rel(c.levene.statistic, 16.45216552951644));
    assert!(rel(c.brown_forsythe.statistic, 16.272353847282307));
    assert!(rel(c.welch_t.statistic, -0.08888336510905843));
    assert!(rel(c.welch_t.df1, 9.875849734212824));
    assert_eq!((c.levene.df1, c.levene.df2), (1.0, 18.0));
    assert!(c.f_test.p_value < 0.001 && c.welch_t.p_value > 0.9);
    let c = compare(
        &[10.0, 12.0, 9.0, 11.0, 14.0, 8.0],
        &[10.5, 11.0, 10.2, 10.8, 11.1, 10.4],
    )
    .unwrap();
    assert!(rel(c.levene.statistic, 8.288954635108482));
    assert!(rel(c.brown_forsythe.statistic, 8.087563146499878));
    assert!(rel(c.variance_ratio, 36.842105263157876));
    assert!(rel(c.welch_t.df1, 5.271228747800089));
    // The paper's headline number is a relative SD reduction: SD 1 → 0.5671 is 43.29 %.
    let x = [1.0, -1.0, 1.0, -1.0];
    let y: Vec<f64> = x.iter().map(|v| 0.5671 * v).collect();
    assert!((compare(&x, &y).unwrap().sd_reduction_percent - 43.29).abs() < 1e-9);
    assert!(compare(&[1.0], &[1.0, 2.0]).is_err());
}

#[test]
fn doe_compare_mean_change_matches_scipy_and_fieller() {
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-7 * (1.0 + b.abs());
    // Welch's interval: scipy.stats.ttest_ind(b, a, equal_var=False).confidence_interval(0.95)
    let a = [20.1, 22.3, 19.8, 25.0, 18.7, 23.4, 21.9, 17.5, 24.2, 20.6];
    let b = [21.0, 21.8, 20.9, 22.4, 21.2, 21.5, 20.7, 22.0, 21.6, 21.1];
    let m = compare(&a, &b).unwrap().mean_change;
    assert!(close(m.difference_ci[0], -1.6877631062782776), "{m:?}");
    assert!(close(m.difference_ci[1], 1.8277631062782782));
    assert!(close(m.difference_df, 9.875849734212824));
    // Fieller's interval of the ratio, the quadratic's roots found by
    // scipy.optimize.brentq with scipy.stats.t.ppf at Satterthwaite's df
    assert!(close(m.ratio.unwrap(), 1.0032786885245901));
    let [lo, hi] = m.ratio_ci.unwrap();
    assert!(
        close(lo, 0.9266865027507855) && close(hi, 1.0929259631908526),
        "{lo} {hi}"
    );
    let m = compare(
        &[0.52, 0.47, 0.55, 0.61, 0.49],
        &[0.36, 0.31, 0.40, 0.35, 0.33],
    )
    .unwrap()
    .mean_change;
    let [lo, hi] = m.ratio_ci.unwrap();
    assert!(close(lo, 0.5724515329260389) && close(hi, 0.7687859122625038));
    let [pl, ph] = m.change_percent_ci.unwrap();
    assert!(close(pl, 100.0 * (lo - 1.0)) && close(ph, 100.0 * (hi - 1.0)));
    assert!(pl < m.change_percent.unwrap() && m.change_percent.unwrap() < ph);
    // a baseline whose mean is inside its own noise has no bounded ratio
    let m = compare(&[-1.0, 1.0, 0.5, -0.4], &[1.0, 2.0, 1.5])
        .unwrap()
        .mean_change;
    assert!(m.ratio.is_some() && m.ratio_ci.is_none() && m.change_percent_ci.is_none());
}

#[test]
fn doe_compare_ratio_interval_covers_the_true_ratio_at_its_level() {
    // 4000 pairs of normal samples (n = 5 each, true ratio 0.7, CV 10 % and
    // 15 %): Fieller's 95 % interval covers 0.7 about 95 % of the time
    let mut rng = Rng::new(7);
    // Box–Muller
    let mut normal = move || {
        let (u, v) = (rng.uniform().max(1e-300), rng.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    };
    let (mut covered, trials) = (0, 4000);
    for _ in 0..trials {
        let a: Vec<f64> = (0..5).map(|_| 1.0 + 0.10 * normal()).collect();
        let b: Vec<f64> = (0..5).map(|_| 0.7 + 0.105 * normal()).collect();
        let m = compare(&a, &b).unwrap().mean_change;
        let [lo, hi] = m.ratio_ci.unwrap();
        covered += usize::from(lo <= 0.7 && 0.7 <= hi);
    }
    let rate = covered as f64 / trials as f64;
    assert!((0.935..=0.965).contains(&rate), "coverage {rate}");
}

#[test]
fn doe_desirability_shapes() {
    let g = |goal, target| ResolvedGoal {
        response: "y".into(),
        goal,
        low: 0.0,
        high: 10.0,
        target,
        weight_low: 1.0,
        weight_high: 2.0,
        importance: 3,
    };
    let max = g(Goal::Maximize, f64::NAN);
    assert_eq!(max.desirability(-1.0), 0.0);
    assert!(rel(max.desirability(2.5), 0.25));
    assert_eq!(max.desirability(11.0), 1.0);
    let min = g(Goal::Minimize, f64::NAN);
    assert!(rel(min.desirability(5.0), 0.25), "weight 2 above");
    let t = g(Goal::Target, 4.0);
    assert!(rel(t.desirability(2.0), 0.5));
    assert!(rel(t.desirability(7.0), 0.25));
    assert_eq!(t.desirability(4.0), 1.0);
    assert_eq!(t.desirability(10.5), 0.0);
    let r = g(Goal::InRange, f64::NAN);
    assert_eq!((r.desirability(5.0), r.desirability(-0.1)), (1.0, 0.0));
    assert_eq!(g(Goal::None, f64::NAN).desirability(-99.0), 1.0);
}

fn s4_like(seed: u64) -> Observations {
    let factors: Vec<Factor> = (0..4)
        .map(|i| Factor::new(&format!("X{i}"), "", 0.0, 1.0 + i as f64).unwrap())
        .collect();
    let d = box_behnken(&factors, 3, false).unwrap();
    let mut rng = Rng::from_state(seed);
    let y: Vec<f64> = d
        .runs
        .iter()
        .map(|r| {
            let x = &r.coded;
            50.0 + 3.0 * x[0] - 2.0 * x[1] + 1.5 * x[2] + 1.2 * x[0] * x[1]
                - 0.8 * x[2] * x[3]
                - 2.0 * x[0] * x[0]
                + 0.6 * x[3] * x[3]
                + 0.3 * (rng.uniform() - 0.5)
        })
        .collect();
    Observations::new(
        factors,
        d.runs.iter().map(|r| r.actual.clone()).collect(),
        "y",
        y,
    )
    .unwrap()
}

#[test]
fn doe_ridge_analysis_is_the_constrained_optimum() {
    let obs = s4_like(3);
    let f = fit(&obs, &ModelSpec::Quadratic).unwrap();
    let ridge = ridge_analysis(&f, 1.0, 4).unwrap();
    let mut rng = Rng::from_state(9);
    for (a, d) in ridge.ascent.iter().zip(&ridge.descent) {
        let r = a.radius;
        let n: f64 = a.coded.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!((n - r).abs() < 1e-9, "on the sphere");
        // No random point on the sphere beats the ridge.
        for _ in 0..2000 {
            let v: Vec<f64> = (0..4).map(|_| rng.uniform() - 0.5).collect();
            let nv = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            let x: Vec<f64> = v.iter().map(|x| x * r / nv).collect();
            let y = f.predict_coded(&x);
            assert!(
                y <= a.predicted + 1e-9 && y >= d.predicted - 1e-9,
                "r = {r}: {y} outside {}..{}",
                d.predicted,
                a.predicted
            );
        }
    }
}

#[test]
fn doe_box_cox_suggests_log_for_multiplicative_response() {
    let factors: Vec<Factor> = (0..3)
        .map(|i| Factor::new(&format!("X{i}"), "", -1.0, 1.0).unwrap())
        .collect();
    let d = box_behnken(&factors, 5, false).unwrap();
    let mut rng = Rng::from_state(5);
    let y: Vec<f64> = d
        .runs
        .iter()
        .map(|r| {
            (1.0 + 1.5 * r.coded[0] - 1.0 * r.coded[1]
                + 0.7 * r.coded[2]
                + 0.02 * (rng.uniform() - 0.5))
                .exp()
        })
        .collect();
    let obs = Observations::new(
        factors,
        d.runs.iter().map(|r| r.actual.clone()).collect(),
        "y",
        y,
    )
    .unwrap();
    let an = analyze(
        &obs,
        &AnalysisOptions {
            model: ModelSpec::Linear,
            ..Default::default()
        },
    )
    .unwrap();
    let bc = an.box_cox.unwrap();
    assert!(bc.best_lambda.abs() < 0.1, "{bc:?}");
    assert_eq!(bc.recommendation, "log");
    assert!(bc.ci_low <= 0.0 && 0.0 <= bc.ci_high && bc.ci_high < 1.0);
    // the plot's curve: λ = −3…3 by 0.1, through the current and best values
    assert_eq!(bc.curve.len(), 61);
    assert!((bc.curve[0][0] + 3.0).abs() < 1e-12 && (bc.curve[60][0] - 3.0).abs() < 1e-9);
    let at_one = bc.curve.iter().find(|p| (p[0] - 1.0).abs() < 1e-9).unwrap();
    assert!((at_one[1] - bc.ln_rss_current).abs() < 1e-9);
    let lowest = bc.curve.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
    assert!(lowest >= bc.ln_rss_best - 1e-9 && lowest < bc.ln_rss_limit);
    // the interval is where the curve lies under the limit line
    for p in &bc.curve {
        let inside = p[0] >= bc.ci_low - 1e-9 && p[0] <= bc.ci_high + 1e-9;
        assert_eq!(inside, p[1] <= bc.ln_rss_limit + 1e-12, "{p:?}");
    }
}

#[test]
fn doe_analyze_as_the_service_calls_it() {
    let obs = s4_like(1);
    let an = analyze(
        &obs,
        &AnalysisOptions {
            reduce_alpha: Some(0.1),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(an.fit_summary.as_ref().unwrap().suggested, "Quadratic");
    let red = an.reduction.as_ref().unwrap();
    for t in ["A", "B", "C", "D", "AB", "CD", "A^2", "D^2"] {
        assert!(
            red.final_terms.iter().any(|x| x == t),
            "{t} kept: {:?}",
            red.final_terms
        );
    }
    assert_eq!(an.fit.terms[1..], red.final_terms[..]);
    // Plain structs: JSON round trip.
    let j = serde_json::to_string(&an).unwrap();
    let back: remora::doe::Analysis = serde_json::from_str(&j.replace("NaN", "null")).unwrap();
    for (x, y) in back.fit.coefficients.iter().zip(&an.fit.coefficients) {
        assert_eq!(x.term, y.term);
        assert!(rel(x.estimate, y.estimate) && rel(x.p_value, y.p_value));
    }
    assert_eq!(
        back.fit.equation_actual.0.len(),
        an.fit.equation_actual.0.len()
    );
    // Errors are typed.
    let e = analyze(
        &obs,
        &AnalysisOptions {
            model: ModelSpec::Cubic,
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            DoeError::TooFewDistinctPoints { .. } | DoeError::Aliased(_)
        ),
        "{e}"
    );
    let e = analyze(
        &obs,
        &AnalysisOptions {
            model: ModelSpec::Terms(vec!["AB".into()]),
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(matches!(e, DoeError::NotHierarchical { .. }), "{e}");
}

#[test]
fn doe_optimize_two_responses_and_confirm() {
    let obs = s4_like(2);
    let y1 = fit(&obs, &ModelSpec::Quadratic).unwrap();
    // Second response: a plane, to be minimised.
    let y2v: Vec<f64> = obs.coded().iter().map(|x| 5.0 + x[0] + x[1]).collect();
    let mut o2 = obs.with_response(y2v);
    o2.response_name = "cost".into();
    let mut y2v = o2.response.clone();
    y2v.iter_mut()
        .enumerate()
        .for_each(|(i, v)| *v += 1e-3 * ((i * 7 % 5) as f64 - 2.0));
    let o2 = o2.with_response(y2v);
    let y2 = fit(&o2, &ModelSpec::Linear).unwrap();
    let mut g1 = ResponseGoal::new("y", Goal::Maximize);
    g1.importance = 5;
    let g2 = ResponseGoal::new("cost", Goal::Minimize);
    let res = optimize(
        &[y1.clone(), y2.clone()],
        &[g1.clone(), g2.clone()],
        &OptimizeOptions::default(),
    )
    .unwrap();
    let best = &res.solutions[0];
    assert!(best.desirability > 0.0 && best.desirability <= 1.0);
    assert!(best.coded.iter().all(|v| v.abs() <= 1.0));
    for w in res.solutions.windows(2) {
        assert!(w[0].desirability >= w[1].desirability);
    }
    // Sphere region keeps solutions inside the ball.
    let sph = optimize(
        &[y1.clone(), y2],
        &[g1, g2],
        &OptimizeOptions {
            region: Region::Sphere { radius: 1.0 },
            ..Default::default()
        },
    )
    .unwrap();
    assert!(sph
        .solutions
        .iter()
        .all(|s| s.coded.iter().map(|v| v * v).sum::<f64>().sqrt() <= 1.0 + 1e-9));
    // Confirmation: the prediction itself is inside; far away is not.
    let p = y1.predict_coded(&best.coded);
    assert!(confirm(&y1, &best.coded, &[p, p], 0.95).unwrap().inside);
    assert!(
        !confirm(&y1, &best.coded, &[p + 100.0], 0.95)
            .unwrap()
            .inside
    );
    // Target goal without a target is an error.
    let bad = ResponseGoal::new("y", Goal::Target);
    assert!(optimize(&[y1], &[bad], &OptimizeOptions::default()).is_err());
}

/// Externally studentised residuals, Cook's distance and DFFITS agree with their
/// leave-one-out definitions (refitting without each run).
#[test]
fn doe_diagnostics_match_leave_one_out_refits() {
    let obs = s4_like(4);
    let f = fit(&obs, &ModelSpec::Quadratic).unwrap();
    let p = f.p as f64;
    let coded = obs.coded();
    for (i, d) in f.diagnostics.iter().enumerate() {
        let keep: Vec<usize> = (0..obs.runs.len()).filter(|&j| j != i).collect();
        let o = Observations::new(
            obs.factors.clone(),
            keep.iter().map(|&j| obs.runs[j].clone()).collect(),
            "y",
            keep.iter().map(|&j| obs.response[j]).collect(),
        )
        .unwrap();
        let g = fit(&o, &ModelSpec::Quadratic).unwrap();
        let s_i = g.mse.sqrt();
        let t = d.residual / (s_i * (1.0 - d.leverage).sqrt());
        assert!(
            rel(d.externally_studentized, t),
            "run {i}: {} vs {t}",
            d.externally_studentized
        );
        let yi = g.predict_coded(&coded[i]);
        let dffits = (d.predicted - yi) / (s_i * d.leverage.sqrt());
        assert!(
            rel(d.dffits, dffits),
            "run {i}: DFFITS {} vs {dffits}",
            d.dffits
        );
        let cook: f64 = coded
            .iter()
            .map(|x| (f.predict_coded(x) - g.predict_coded(x)).powi(2))
            .sum::<f64>()
            / (p * f.mse);
        assert!(
            rel(d.cooks_distance, cook),
            "run {i}: Cook {} vs {cook}",
            d.cooks_distance
        );
        // PRESS residual.
        assert!(rel(d.residual / (1.0 - d.leverage), obs.response[i] - yi));
    }
}

/// A blocked design: block shifts are absorbed by the Block row and the model
/// coefficients are those without the shifts.
#[test]
fn doe_blocked_fit_separates_block_effects() {
    let factors: Vec<Factor> = (0..4)
        .map(|i| Factor::new(&format!("X{i}"), "", 0.0, 10.0).unwrap())
        .collect();
    let d = box_behnken(&factors, 3, true).unwrap();
    let shift = [0.0, 5.0, -2.0];
    let terms = ModelSpec::Quadratic.terms(4).unwrap();
    let beta: Vec<f64> = (0..terms.len())
        .map(|j| 1.0 + 0.5 * j as f64 * if j % 2 == 0 { 1.0 } else { -1.0 })
        .collect();
    let mut rng = Rng::from_state(8);
    let mk = |noise: f64, rng: &mut Rng| -> Observations {
        let y: Vec<f64> = d
            .runs
            .iter()
            .map(|r| {
                terms
                    .iter()
                    .zip(&beta)
                    .map(|(t, b)| b * t.eval(&r.coded))
                    .sum::<f64>()
                    + shift[r.block - 1]
                    + noise * (rng.uniform() - 0.5)
            })
            .collect();
        Observations::new(
            factors.clone(),
            d.runs.iter().map(|r| r.actual.clone()).collect(),
            "y",
            y,
        )
        .unwrap()
        .with_blocks(d.runs.iter().map(|r| r.block.to_string()).collect())
        .unwrap()
    };
    let exact = fit(&mk(0.0, &mut rng), &ModelSpec::Quadratic).unwrap();
    for (c, b) in exact.coefficients.iter().zip(&beta) {
        let want = if c.term == "Intercept" { b + 1.0 } else { *b };
        assert!(
            (c.estimate - want).abs() < 1e-9,
            "{}: {} vs {want}",
            c.term,
            c.estimate
        );
    }
    let effects: Vec<f64> = exact.block_effects.0.iter().map(|e| e.1).collect();
    for (e, w) in effects.iter().zip([-1.0, 4.0, -3.0]) {
        assert!((e - w).abs() < 1e-9);
    }
    let noisy = fit(&mk(1.0, &mut rng), &ModelSpec::Quadratic).unwrap();
    let ss = |s: &str| noisy.anova_row(s).unwrap().sum_of_squares.unwrap();
    assert!(rel(
        ss("Block") + ss("Model") + ss("Residual"),
        ss("Cor Total")
    ));
    assert_eq!(noisy.anova_row("Block").unwrap().df, Some(2));
    assert_eq!(noisy.anova_row("Residual").unwrap().df, Some(27 - 15 - 2));
    // Without the block labels the shifts land in the residual.
    let resid = noisy.anova_row("Residual").unwrap().sum_of_squares.unwrap();
    let unblocked = fit(
        &Observations {
            blocks: None,
            ..mk(1.0, &mut Rng::from_state(99))
        },
        &ModelSpec::Quadratic,
    )
    .unwrap();
    assert!(unblocked.anova_row("Block").is_none());
    assert!(
        unblocked
            .anova_row("Residual")
            .unwrap()
            .sum_of_squares
            .unwrap()
            > 10.0 * resid
    );
    // Summary lists the block row; JSON carries the effects.
    let s = remora::doe::summary::fit_summary(&mk(1.0, &mut rng)).unwrap();
    assert_eq!(s.sequential[1].source, "Block vs Mean");
    assert_eq!(s.sequential[2].source, "Linear vs Block");
    assert!(serde_json::to_string(&noisy)
        .unwrap()
        .contains("\"block_effects\":{\"1\""));
}

#[test]
fn doe_analyze_design_keeps_coding_and_blocks() {
    let f = vec![
        Factor::parse("Longitudinal frequency=1:3").unwrap(),
        Factor::parse("Strip depth[mm]=10:18").unwrap(),
        Factor::parse("Transverse frequency=2:6").unwrap(),
    ];
    let d = box_behnken(&f, 5, false).unwrap();
    let y: Vec<f64> = d
        .runs
        .iter()
        .map(|r| 1.0 + r.coded[0] + 0.5 * r.coded[1] * r.coded[1] + 0.01 * r.std_order as f64)
        .collect();
    let an = remora::doe::analyze_design(&d, "M", &y, &AnalysisOptions::default()).unwrap();
    assert_eq!(an.fit.factors[1].unit, "mm");
    assert_eq!(an.fit.n, 17);
    let factors4: Vec<Factor> = (0..4)
        .map(|i| Factor::new(&format!("X{i}"), "", 0.0, 1.0).unwrap())
        .collect();
    let b = box_behnken(&factors4, 3, true).unwrap();
    let y: Vec<f64> = b
        .runs
        .iter()
        .map(|r| r.block as f64 + r.coded[0] + 0.01 * r.std_order as f64)
        .collect();
    let an = remora::doe::analyze_design(&b, "y", &y, &AnalysisOptions::default()).unwrap();
    assert_eq!(an.fit.anova[0].source, "Block");
    assert!(remora::doe::analyze_design(&b, "y", &y[1..], &AnalysisOptions::default()).is_err());
}
