//! `remora fit`: fits a response of a CSV table and prints the analysis.

use super::table::{
    block_column, factor_names, model_spec, parse_ranges, read_observations, Table,
};
use super::FitArgs;
use crate::doe::{self, AnalysisOptions};
use crate::report::fit::render_analysis;
use anyhow::{bail, Context, Result};

pub(super) fn run_fit(a: FitArgs) -> Result<()> {
    let t = Table::read(&a.data)?;
    let names = factor_names(&t, &a.factors, std::slice::from_ref(&a.response))?;
    if names.contains(&a.response) {
        bail!("'{}' is both the response and a factor", a.response);
    }
    let block = block_column(&t, &a.block, a.no_blocks)?;
    let mut exclude = vec![a.response.clone()];
    exclude.extend(block.map(|b| t.headers[b].clone()));
    let names = if a.factors.is_some() {
        names
    } else {
        factor_names(&t, &None, &exclude)?
    };
    if let Some(b) = block {
        if names.contains(&t.headers[b]) {
            bail!("'{}' is both the block column and a factor", t.headers[b]);
        }
    }
    let obs = read_observations(&t, &names, &a.response, &parse_ranges(&a.ranges)?, block)?;
    let opts = AnalysisOptions {
        model: model_spec(&a.model, &a.terms)?,
        reduce_alpha: a.reduce,
        fit_summary: true,
        box_cox: true,
    };
    let an = doe::analyze(&obs, &opts)
        .with_context(|| format!("fitting '{}' in {}", a.response, a.data))?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&an.json())?);
    } else {
        print!("{}", render_analysis(&an, a.diagnostics));
    }
    Ok(())
}
