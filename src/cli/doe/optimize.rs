//! `remora optimize`: the goals as given on the command line, and the search for
//! the most desirable factor settings.

use super::table::{block_column, factor_names, parse_ranges, read_observations, Table};
use super::OptimizeArgs;
use crate::doe::optimize::{self, Goal, OptimizeOptions, Region, ResponseGoal};
use crate::doe::{self, AnalysisOptions, Factor, ModelSpec};
use anyhow::{anyhow, bail, Context, Result};
use std::fmt::Write as _;

fn parse_goal(spec: &str) -> Result<ResponseGoal> {
    let bad = |why: &str| {
        anyhow!("--goal '{spec}': {why} (expected 'NAME=maximize|minimize|target|range|none[,low=L,high=H,target=T,weight=W,importance=I]')")
    };
    let (name, rest) = spec.split_once('=').ok_or_else(|| bad("no '='"))?;
    let mut parts = rest.split(',');
    let goal = Goal::parse(parts.next().unwrap_or("")).map_err(|e| bad(&e.to_string()))?;
    let mut g = ResponseGoal::new(name.trim(), goal);
    for kv in parts {
        let (k, v) = kv
            .split_once('=')
            .ok_or_else(|| bad(&format!("'{kv}' is not key=value")))?;
        let v: f64 = v
            .trim()
            .parse()
            .map_err(|_| bad(&format!("'{}' is not a number", v.trim())))?;
        match k.trim() {
            "low" => g.low = Some(v),
            "high" => g.high = Some(v),
            "target" => g.target = Some(v),
            "weight" => {
                g.weight_low = v;
                g.weight_high = v;
            }
            "weight_low" => g.weight_low = v,
            "weight_high" => g.weight_high = v,
            "importance" => {
                if v.fract() != 0.0 || !(1.0..=5.0).contains(&v) {
                    return Err(bad("importance must be an integer 1 to 5"));
                }
                g.importance = v as u32;
            }
            other => return Err(bad(&format!("unknown key '{other}'"))),
        }
    }
    Ok(g)
}

pub(super) fn run_optimize(a: OptimizeArgs) -> Result<()> {
    let t = Table::read(&a.data)?;
    let goals: Vec<ResponseGoal> = a
        .goals
        .iter()
        .map(|g| parse_goal(g))
        .collect::<Result<_>>()?;
    let responses: Vec<String> = goals.iter().map(|g| g.response.clone()).collect();
    for r in &responses {
        t.column(r)?;
    }
    let block = block_column(&t, &a.block, a.no_blocks)?;
    let mut exclude = responses.clone();
    exclude.extend(block.map(|b| t.headers[b].clone()));
    let names = factor_names(&t, &a.factors, &exclude)?;
    // One coding for every response: the factor ranges over all rows (or --range).
    let mut ranges = parse_ranges(&a.ranges)?;
    for n in &names {
        if ranges.contains_key(n) {
            continue;
        }
        let c = t.column(n)?;
        let mut vals = Vec::new();
        for i in 0..t.rows.len() {
            if let Some(v) = t.number(i, c)? {
                vals.push(v);
            }
        }
        let f = Factor::from_data(n, &vals).with_context(|| t.path.clone())?;
        ranges.insert(n.clone(), (f.low, f.high));
    }
    let model = ModelSpec::parse(&a.model)?;
    let mut fits = Vec::new();
    for r in &responses {
        let obs = read_observations(&t, &names, r, &ranges, block)?;
        let opts = AnalysisOptions {
            model: model.clone(),
            reduce_alpha: a.reduce,
            fit_summary: false,
            box_cox: false,
        };
        let an =
            doe::analyze(&obs, &opts).with_context(|| format!("fitting '{r}' in {}", a.data))?;
        fits.push(an.fit);
    }
    let region = match a.region.trim().to_ascii_lowercase().as_str() {
        "cube" => Region::Cube,
        "sphere" => {
            let obs = read_observations(&t, &names, &responses[0], &ranges, block)?;
            let radius = obs
                .coded()
                .iter()
                .map(|x| x.iter().map(|v| v * v).sum::<f64>().sqrt())
                .fold(0.0, f64::max);
            Region::Sphere { radius }
        }
        other => bail!("--region '{other}': expected cube or sphere"),
    };
    let opts = OptimizeOptions {
        region,
        random_starts: a.starts,
        seed: a.seed,
        max_solutions: a.solutions,
        level: 0.95,
    };
    let res = optimize::optimize(&fits, &goals, &opts)?;
    let mut confirmations = Vec::new();
    if !a.confirm.is_empty() {
        let best = res
            .solutions
            .iter()
            .find(|s| s.rank == a.confirm_rank)
            .ok_or_else(|| {
                anyhow!(
                    "--confirm-rank {}: there are {} solutions",
                    a.confirm_rank,
                    res.solutions.len()
                )
            })?;
        for c in &a.confirm {
            let (name, vals) = c
                .split_once('=')
                .ok_or_else(|| anyhow!("--confirm '{c}': expected NAME=v1:v2:..."))?;
            let fit = fits
                .iter()
                .find(|f| f.response == name.trim())
                .ok_or_else(|| {
                    anyhow!(
                        "--confirm '{c}': '{}' is not an optimised response",
                        name.trim()
                    )
                })?;
            let obs: Vec<f64> = vals
                .split(':')
                .map(|v| {
                    v.trim()
                        .parse::<f64>()
                        .map_err(|_| anyhow!("--confirm '{c}': '{}' is not a number", v.trim()))
                })
                .collect::<Result<_>>()?;
            confirmations.push(optimize::confirm(fit, &best.coded, &obs, 0.95)?);
        }
    }
    if a.json {
        let mut v = serde_json::to_value(&res)?;
        if let Some(m) = v.as_object_mut() {
            m.insert("confirmation".into(), serde_json::to_value(&confirmations)?);
            m.insert("region".into(), serde_json::to_value(region)?);
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    let mut s = String::new();
    let _ = writeln!(s, "Goals");
    for g in &res.goals {
        let _ = writeln!(
            s,
            "  {:<20} {:?}  limits {} .. {}{}  importance {}",
            g.response,
            g.goal,
            g.low,
            g.high,
            if g.target.is_finite() {
                format!("  target {}", g.target)
            } else {
                String::new()
            },
            g.importance
        );
    }
    let _ = writeln!(s, "Region: {region:?}\n");
    for sol in &res.solutions {
        let _ = writeln!(
            s,
            "Solution {}  desirability {:.4}",
            sol.rank, sol.desirability
        );
        for (f, (x, c)) in res.factors.iter().zip(sol.actual.iter().zip(&sol.coded)) {
            let _ = writeln!(s, "    {f} = {x:.6} (coded {c:.4})");
        }
        for r in &sol.responses {
            let _ = writeln!(
                s,
                "    {} = {:.6}   95% CI {:.6} .. {:.6}   95% PI {:.6} .. {:.6}   d = {:.4}",
                r.response, r.predicted, r.ci_low, r.ci_high, r.pi_low, r.pi_high, r.desirability
            );
        }
    }
    for c in &confirmations {
        let _ = writeln!(s, "\nConfirmation of {} at solution {}: mean of {} runs {:.6}, 95% PI for that mean {:.6} .. {:.6}: {}", c.response, a.confirm_rank, c.n, c.observed_mean, c.pi_low, c.pi_high, if c.inside { "confirmed (inside)" } else { "NOT confirmed (outside)" });
    }
    print!("{s}");
    Ok(())
}
