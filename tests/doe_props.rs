//! Property tests: coding round-trips; an exact quadratic is recovered exactly;
//! permuting the run order changes nothing.

use proptest::prelude::*;
use remora::doe::design::box_behnken;
use remora::doe::fit::fit;
use remora::doe::{Factor, ModelSpec, Observations};

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

fn factor_strategy() -> impl Strategy<Value = Factor> {
    (-1e3f64..1e3, 1e-2f64..1e3)
        .prop_map(|(low, span)| Factor::new("F", "", low, low + span).unwrap())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn doe_prop_coding_round_trips(f in factor_strategy(), c in -3.0f64..3.0, t in 0.0f64..1.0) {
        let a = f.to_actual(c);
        prop_assert!(close(f.to_coded(a), c, 1e-9));
        let x = f.low + t * (f.high - f.low);
        prop_assert!(close(f.to_actual(f.to_coded(x)), x, 1e-12));
        prop_assert!(close(f.to_coded(f.low), -1.0, 1e-12));
        prop_assert!(close(f.to_coded(f.high), 1.0, 1e-12));
        let parsed = Factor::parse(&format!("F[u]={}:{}", f.low, f.high)).unwrap();
        prop_assert_eq!(parsed.low, f.low);
        prop_assert_eq!(parsed.high, f.high);
        prop_assert_eq!(parsed.unit.as_str(), "u");
    }

    #[test]
    fn doe_prop_exact_quadratic_is_recovered(
        beta in prop::collection::vec(-10.0f64..10.0, 10),
        fa in factor_strategy(), fb in factor_strategy(), fc in factor_strategy(),
        center in 1usize..6,
        probe in prop::collection::vec(-1.0f64..1.0, 3),
    ) {
        let factors = vec![
            Factor { name: "A".into(), ..fa },
            Factor { name: "B".into(), ..fb },
            Factor { name: "C".into(), ..fc },
        ];
        let d = box_behnken(&factors, center, false).unwrap();
        let terms = ModelSpec::Quadratic.terms(3).unwrap();
        let y: Vec<f64> = d.runs.iter().map(|r| terms.iter().zip(&beta).map(|(t, b)| b * t.eval(&r.coded)).sum()).collect();
        let runs: Vec<Vec<f64>> = d.runs.iter().map(|r| r.actual.clone()).collect();
        let obs = Observations::new(factors.clone(), runs, "y", y.clone()).unwrap();
        let f = fit(&obs, &ModelSpec::Quadratic).unwrap();
        let scale = beta.iter().fold(1.0f64, |m, b| m.max(b.abs()));
        for (c, b) in f.coefficients.iter().zip(&beta) {
            prop_assert!((c.estimate - b).abs() <= 1e-9 * scale, "{} = {} vs {}", c.term, c.estimate, b);
        }
        let ss = f.anova_row("Residual").unwrap().sum_of_squares.unwrap();
        let sst = f.anova_row("Cor Total").unwrap().sum_of_squares.unwrap();
        prop_assert!(ss <= 1e-18 * sst.max(1.0) + 1e-20);
        // The actual-unit equation predicts the same as the coded one.
        let actual: Vec<f64> = probe.iter().zip(&factors).map(|(c, fa)| fa.to_actual(*c)).collect();
        let ya: f64 = f.equation_actual.0.iter().map(|(name, coef)| {
            let t = remora::doe::Term::parse(name, 3).unwrap();
            coef * t.powers.iter().zip(&actual).map(|(&e, &x)| x.powi(e as i32)).product::<f64>()
        }).sum();
        let yc = f.predict_coded(&probe);
        prop_assert!((ya - yc).abs() <= 1e-6 * (1.0 + yc.abs()) * scale, "{} vs {}", ya, yc);
    }

    #[test]
    fn doe_prop_run_order_does_not_matter(
        y in prop::collection::vec(0.0f64..100.0, 17),
        seed in any::<u64>(),
    ) {
        let factors = vec![
            Factor::parse("Longitudinal frequency=1:3").unwrap(),
            Factor::parse("Strip depth[mm]=10:18").unwrap(),
            Factor::parse("Transverse frequency=2:6").unwrap(),
        ];
        let mut d = box_behnken(&factors, 5, false).unwrap();
        let runs: Vec<Vec<f64>> = d.runs.iter().map(|r| r.actual.clone()).collect();
        let a = fit(&Observations::new(factors.clone(), runs.clone(), "y", y.clone()).unwrap(), &ModelSpec::Quadratic).unwrap();
        d.randomize(seed);
        let mut order: Vec<usize> = (0..17).collect();
        order.sort_by_key(|&i| d.runs[i].run_order);
        let pr: Vec<Vec<f64>> = order.iter().map(|&i| runs[i].clone()).collect();
        let py: Vec<f64> = order.iter().map(|&i| y[i]).collect();
        let b = fit(&Observations::new(factors, pr, "y", py).unwrap(), &ModelSpec::Quadratic).unwrap();
        for (ra, rb) in a.anova.iter().zip(&b.anova) {
            prop_assert_eq!(&ra.source, &rb.source);
            prop_assert_eq!(ra.df, rb.df);
            for (x, z) in [(ra.sum_of_squares, rb.sum_of_squares), (ra.f_value, rb.f_value), (ra.p_value, rb.p_value)] {
                match (x, z) {
                    (Some(x), Some(z)) => prop_assert!(close(x, z, 1e-9), "{}: {} vs {}", ra.source, x, z),
                    (None, None) => {}
                    _ => prop_assert!(false, "{}: presence differs", ra.source),
                }
            }
        }
        for (ca, cb) in a.coefficients.iter().zip(&b.coefficients) {
            prop_assert!(close(ca.estimate, cb.estimate, 1e-9));
            prop_assert!(close(ca.std_error, cb.std_error, 1e-9));
        }
        let (sa, sb) = (&a.fit_statistics, &b.fit_statistics);
        prop_assert!(close(sa.pred_r_squared, sb.pred_r_squared, 1e-9));
        prop_assert!(close(sa.adeq_precision, sb.adeq_precision, 1e-9));
    }
}
