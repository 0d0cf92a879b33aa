//! Design-Expert's fit summary for choosing a model: sequential model sums of
//! squares (Mean, Linear, 2FI, Quadratic, Cubic), lack-of-fit tests and summary
//! statistics per model, and a suggested model.

use crate::doe::dist::f_sf;
use crate::doe::error::DoeError;
use crate::doe::fit::{design_matrix, fit_terms, pure_error, Observations};
use crate::doe::linalg::rss_estimable;
use crate::doe::model::{ModelSpec, Term};
use serde::{Deserialize, Serialize};

/// One row of the sequential (Type I) model sum of squares table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SequentialRow {
    /// `Mean vs Total`, `Linear vs Mean`, …, `Residual`, `Total`.
    pub source: String,
    pub sum_of_squares: f64,
    pub df: usize,
    pub mean_square: Option<f64>,
    /// F against the residual MS of the larger model.
    pub f_value: Option<f64>,
    pub p_value: Option<f64>,
    /// The larger model is aliased (not all of its terms are estimable).
    pub aliased: bool,
}

/// One lack-of-fit test row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LackOfFitRow {
    pub source: String,
    pub sum_of_squares: f64,
    pub df: usize,
    pub mean_square: Option<f64>,
    pub f_value: Option<f64>,
    pub p_value: Option<f64>,
    pub aliased: bool,
}

/// Summary statistics of one candidate model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelSummaryRow {
    pub source: String,
    pub std_dev: f64,
    pub r_squared: f64,
    pub adj_r_squared: f64,
    pub pred_r_squared: f64,
    pub press: f64,
}

/// The fit summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitSummary {
    pub sequential: Vec<SequentialRow>,
    pub lack_of_fit: Vec<LackOfFitRow>,
    pub model_summary: Vec<ModelSummaryRow>,
    /// The highest-order non-aliased model whose added terms are significant
    /// (sequential p < 0.05) and whose lack of fit is not (p > 0.10 or untestable).
    pub suggested: String,
    /// Whether lack of fit could be tested: it needs replicates that measure
    /// some noise (pure error with df > 0 and a non-zero sum of squares).
    #[serde(default)]
    pub lack_of_fit_testable: bool,
    /// How the suggestion was made, in one sentence.
    #[serde(default)]
    pub note: String,
}

const NAMES: [&str; 5] = ["Mean", "Linear", "2FI", "Quadratic", "Cubic"];

fn family(i: usize) -> ModelSpec {
    [
        ModelSpec::Mean,
        ModelSpec::Linear,
        ModelSpec::TwoFi,
        ModelSpec::Quadratic,
        ModelSpec::Cubic,
    ][i]
        .clone()
}

/// Computes the fit summary for `obs`.
pub fn fit_summary(obs: &Observations) -> Result<FitSummary, DoeError> {
    let k = obs.factors.len();
    let y = &obs.response;
    let n = y.len();
    let (ss_pe, df_pe) = pure_error(obs);
    let nb = obs.block_levels().len().saturating_sub(1);
    // Residual SS and rank of each family (estimable part).
    let mut rss = Vec::new();
    let mut rank = Vec::new();
    let mut aliased = Vec::new();
    for i in 0..5 {
        let terms: Vec<Term> = family(i).terms(k)?;
        let (x, _) = design_matrix(obs, &terms);
        let (r, rk) = rss_estimable(&x, y);
        aliased.push(rk < terms.len() + nb);
        rss.push(r);
        rank.push(rk);
    }
    let total_ss: f64 = y.iter().map(|v| v * v).sum();
    let mean = y.iter().sum::<f64>() / n as f64;
    let mut sequential = vec![SequentialRow {
        source: "Mean vs Total".into(),
        sum_of_squares: n as f64 * mean * mean,
        df: 1,
        mean_square: Some(n as f64 * mean * mean),
        f_value: None,
        p_value: None,
        aliased: false,
    }];
    if nb > 0 {
        // Blocks enter right after the mean, as Design-Expert lists them.
        let mean_only = y.iter().map(|v| (v - mean).powi(2)).sum::<f64>();
        sequential.push(SequentialRow {
            source: "Block vs Mean".into(),
            sum_of_squares: mean_only - rss[0],
            df: rank[0] - 1,
            mean_square: Some((mean_only - rss[0]) / (rank[0] - 1).max(1) as f64),
            f_value: None,
            p_value: None,
            aliased: false,
        });
    }
    let mut last = 0;
    for i in 1..5 {
        let df = rank[i].saturating_sub(rank[last]);
        if df == 0 {
            continue;
        }
        let ss = rss[last] - rss[i];
        let ms = ss / df as f64;
        let dfr = n.saturating_sub(rank[i]);
        let (f, p) = if dfr > 0 {
            let f = ms / (rss[i] / dfr as f64);
            (Some(f), Some(f_sf(f, df as f64, dfr as f64)))
        } else {
            (None, None)
        };
        sequential.push(SequentialRow {
            source: format!(
                "{} vs {}",
                NAMES[i],
                if last == 0 && nb > 0 {
                    "Block"
                } else {
                    NAMES[last]
                }
            ),
            sum_of_squares: ss,
            df,
            mean_square: Some(ms),
            f_value: f,
            p_value: p,
            aliased: aliased[i],
        });
        last = i;
    }
    let dfr = n - rank[last];
    sequential.push(SequentialRow {
        source: "Residual".into(),
        sum_of_squares: rss[last],
        df: dfr,
        mean_square: if dfr > 0 {
            Some(rss[last] / dfr as f64)
        } else {
            None
        },
        f_value: None,
        p_value: None,
        aliased: false,
    });
    sequential.push(SequentialRow {
        source: "Total".into(),
        sum_of_squares: total_ss,
        df: n,
        mean_square: Some(total_ss / n as f64),
        f_value: None,
        p_value: None,
        aliased: false,
    });

    let mut lack_of_fit = Vec::new();
    let ms_pe = if df_pe > 0 {
        ss_pe / df_pe as f64
    } else {
        f64::NAN
    };
    // replicates that gave identical responses (one deterministic run repeated)
    // measure no noise: F = MS/0 is no test
    let scale = y.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let testable = df_pe > 0 && ms_pe.sqrt() > crate::doe::noise::CONSTANT_RELATIVE_RANGE * scale;
    for i in 1..5 {
        let df_res = n.saturating_sub(rank[i]);
        let df = df_res.saturating_sub(df_pe);
        let ss = rss[i] - ss_pe;
        let (ms, f, p) = if df > 0 && testable {
            let ms = ss / df as f64;
            let f = ms / ms_pe;
            (Some(ms), Some(f), Some(f_sf(f, df as f64, df_pe as f64)))
        } else if df > 0 {
            (Some(ss / df as f64), None, None)
        } else {
            (None, None, None)
        };
        lack_of_fit.push(LackOfFitRow {
            source: NAMES[i].into(),
            sum_of_squares: ss,
            df,
            mean_square: ms,
            f_value: f,
            p_value: p,
            aliased: aliased[i],
        });
    }
    if df_pe > 0 {
        lack_of_fit.push(LackOfFitRow {
            source: "Pure Error".into(),
            sum_of_squares: ss_pe,
            df: df_pe,
            mean_square: Some(ms_pe),
            f_value: None,
            p_value: None,
            aliased: false,
        });
    }

    let mut model_summary = Vec::new();
    for i in 1..5 {
        if aliased[i] {
            continue;
        }
        if let Ok(f) = fit_terms(obs, &family(i).terms(k)?) {
            let s = &f.fit_statistics;
            model_summary.push(ModelSummaryRow {
                source: NAMES[i].into(),
                std_dev: s.std_dev,
                r_squared: s.r_squared,
                adj_r_squared: s.adj_r_squared,
                pred_r_squared: s.pred_r_squared,
                press: s.press,
            });
        }
    }

    let mut suggested = "Mean".to_string();
    for row in &sequential[1..] {
        if row.aliased || row.p_value.is_none() {
            continue;
        }
        let name = row.source.split(" vs ").next().unwrap_or("").to_string();
        let lof_ok = lack_of_fit
            .iter()
            .find(|l| l.source == name)
            .map(|l| l.p_value.is_none_or(|p| p > 0.10))
            .unwrap_or(true);
        if row.p_value.is_some_and(|p| p < 0.05) && lof_ok {
            suggested = name;
        }
    }
    let note = if testable {
        "the highest-order model whose added terms are significant (sequential p < 0.05), \
         not aliased, with lack of fit not significant (p > 0.10)"
            .to_string()
    } else if df_pe > 0 {
        "lack of fit is not testable (the replicates gave identical responses: pure error 0); \
         suggested on the sequential F test alone (p < 0.05, not aliased); compare the models' \
         adjusted and predicted R²"
            .to_string()
    } else {
        "lack of fit is not testable (no replicated points); suggested on the sequential F test \
         alone (p < 0.05, not aliased); compare the models' adjusted and predicted R²"
            .to_string()
    };
    Ok(FitSummary {
        sequential,
        lack_of_fit,
        model_summary,
        suggested,
        lack_of_fit_testable: testable,
        note,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::doe::Factor;

    /// A 3^2 factorial with three centre points: y linear in A, B.
    fn obs(centre: [f64; 3]) -> Observations {
        let f = |n: &str| Factor {
            name: n.into(),
            unit: String::new(),
            low: -1.0,
            high: 1.0,
        };
        let mut runs = Vec::new();
        let mut y = Vec::new();
        for a in [-1.0, 0.0, 1.0] {
            for b in [-1.0, 0.0, 1.0] {
                if a == 0.0 && b == 0.0 {
                    continue;
                }
                runs.push(vec![a, b]);
                y.push(10.0 + 2.0 * a - b + 0.01 * a * b * b);
            }
        }
        for c in centre {
            runs.push(vec![0.0, 0.0]);
            y.push(c);
        }
        Observations::new(vec![f("A"), f("B")], runs, "y", y).unwrap()
    }

    #[test]
    fn identical_replicates_make_lack_of_fit_untestable_not_a_veto() {
        // deterministic replicates: pure error 0, the linear model is plainly there
        let s = fit_summary(&obs([10.0; 3])).unwrap();
        assert!(!s.lack_of_fit_testable);
        assert!(s.lack_of_fit.iter().all(|l| l.p_value.is_none()), "{s:?}");
        assert_ne!(s.suggested, "Mean", "{s:?}");
        assert!(s.note.contains("not testable"), "{}", s.note);
        // noisy replicates: the test is made
        let s = fit_summary(&obs([9.9, 10.1, 10.05])).unwrap();
        assert!(s.lack_of_fit_testable);
        assert!(s.lack_of_fit[0].p_value.is_some());
        assert_eq!(s.suggested, "Linear", "{s:?}");
    }
}
