//! `remora compare`: reads two samples and compares them.

use super::CompareArgs;
use crate::doe::compare;
use crate::report::fit::{num, pfmt};
use anyhow::{anyhow, bail, Context, Result};
use std::fmt::Write as _;

/// Reads one sample: a CSV column (by name, or the first all-numeric column) or one number per line.
fn read_sample(path: &str, column: &Option<String>) -> Result<Vec<f64>> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .trim(csv::Trim::All)
        .flexible(true)
        .from_path(path)
        .with_context(|| format!("cannot read {path}"))?;
    let mut recs = Vec::new();
    for rec in r.records() {
        let rec = rec.with_context(|| format!("{path}: malformed CSV"))?;
        let line = rec.position().map_or(0, |p| p.line());
        if rec.iter().all(|c| c.is_empty()) {
            continue;
        }
        recs.push((line, rec.iter().map(|c| c.to_string()).collect::<Vec<_>>()));
    }
    if recs.is_empty() {
        bail!("{path}: no values");
    }
    let header = recs[0].1.iter().any(|c| c.parse::<f64>().is_err());
    let (head, body) = if header {
        (Some(recs[0].1.clone()), &recs[1..])
    } else {
        (None, &recs[..])
    };
    let col = match (column, &head) {
        (Some(c), Some(h)) => h
            .iter()
            .position(|x| x == c.trim())
            .ok_or_else(|| anyhow!("{path}: column '{c}' not found (columns: {})", h.join(", ")))?,
        (Some(c), None) => bail!("{path}: has no header, so no column '{c}'"),
        (None, _) => {
            let ncol = body.iter().map(|r| r.1.len()).max().unwrap_or(0);
            (0..ncol)
                .find(|&j| {
                    body.iter()
                        .all(|r| r.1.get(j).is_some_and(|c| c.parse::<f64>().is_ok()))
                })
                .unwrap_or(0)
        }
    };
    let cname = head
        .as_ref()
        .and_then(|h| h.get(col).cloned())
        .unwrap_or_else(|| format!("#{}", col + 1));
    body.iter()
        .map(|(line, r)| {
            let cell = r.get(col).map(|s| s.as_str()).unwrap_or("");
            cell.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    anyhow!("{path} line {line}, column '{cname}': '{cell}' is not a number")
                })
        })
        .collect()
}

pub(super) fn run_compare(a: CompareArgs) -> Result<()> {
    let xa = read_sample(&a.a, &a.column)?;
    let xb = read_sample(&a.b, &a.column)?;
    let c =
        compare::compare(&xa, &xb).with_context(|| format!("comparing {} with {}", a.a, a.b))?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&c)?);
        return Ok(());
    }
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<10}{:>6}{:>14}{:>14}{:>10}{:>14}{:>14}",
        "Sample", "n", "Mean", "Std. Dev.", "C.V. %", "Min", "Max"
    );
    for (name, x) in [(&a.a, &c.a), (&a.b, &c.b)] {
        let _ = writeln!(
            s,
            "{:<10}{:>6}{}{}{:>10.4}{}{}   ({name})",
            if std::ptr::eq(x, &c.a) { "a" } else { "b" },
            x.n,
            num(Some(x.mean), 14),
            num(Some(x.std_dev), 14),
            x.cv_percent,
            num(Some(x.min), 14),
            num(Some(x.max), 14)
        );
    }
    let _ = writeln!(
        s,
        "\nSD reduction (a -> b): {:.2} %   C.V. reduction: {:.2} %   variance ratio a/b: {:.4}",
        c.sd_reduction_percent, c.cv_reduction_percent, c.variance_ratio
    );
    let _ = writeln!(
        s,
        "{:<34}{:>12}{:>10}{:>10}{:>10}",
        "Test", "Statistic", "df1", "df2", "p-value"
    );
    for (n, t) in [
        ("F test, equal variances", &c.f_test),
        ("Levene (mean)", &c.levene),
        ("Brown-Forsythe (median)", &c.brown_forsythe),
    ] {
        let _ = writeln!(
            s,
            "{:<34}{:>12.4}{:>10.0}{:>10.0}{}",
            n,
            t.statistic,
            t.df1,
            t.df2,
            pfmt(Some(t.p_value))
        );
    }
    let _ = writeln!(
        s,
        "{:<34}{:>12.4}{:>10.2}{:>10}{}",
        "Welch t, equal means",
        c.welch_t.statistic,
        c.welch_t.df1,
        "",
        pfmt(Some(c.welch_t.p_value))
    );
    let m = &c.mean_change;
    let _ = write!(
        s,
        "\nMean b - a: {} (95 % CI {} to {}, Welch)",
        num(Some(m.difference), 0).trim(),
        num(Some(m.difference_ci[0]), 0).trim(),
        num(Some(m.difference_ci[1]), 0).trim()
    );
    match (m.change_percent, m.change_percent_ci) {
        (Some(p), Some([l, h])) => {
            let _ = writeln!(
                s,
                "   change: {p:+.2} % (95 % CI {l:+.2} to {h:+.2} %, Fieller)"
            );
        }
        (Some(p), None) => {
            let _ = writeln!(
                s,
                "   change: {p:+.2} % (no bounded CI: a's mean is inside its noise)"
            );
        }
        _ => {
            let _ = writeln!(s);
        }
    }
    print!("{s}");
    Ok(())
}
