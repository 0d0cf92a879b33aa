//! `remora design`: builds a BBD, CCD or 3^k design and prints it as CSV or JSON.

use super::{DesignArgs, DesignType, Format};
use crate::doe::{self, design, Factor};
use anyhow::{anyhow, bail, Result};

pub(super) fn run_design(a: DesignArgs) -> Result<()> {
    let factors: Vec<Factor> = a
        .factors
        .iter()
        .map(|s| Factor::parse(s))
        .collect::<Result<_, _>>()?;
    let mut d = match a.kind {
        DesignType::Bbd => design::box_behnken(&factors, a.center.unwrap_or(5), a.blocks)?,
        DesignType::Ccd => {
            let (variant, alpha) = match a.alpha.trim().to_ascii_lowercase().as_str() {
                "rotatable" | "circumscribed" | "ccc" => (design::CcdVariant::Circumscribed, None),
                "face" | "face-centred" | "face-centered" | "ccf" => {
                    (design::CcdVariant::FaceCentred, None)
                }
                "inscribed" | "cci" => (design::CcdVariant::Inscribed, None),
                other => {
                    let v: f64 = other.parse().map_err(|_| {
                        anyhow!(
                            "--alpha '{other}': expected rotatable, face, inscribed or a number"
                        )
                    })?;
                    (design::CcdVariant::Circumscribed, Some(v))
                }
            };
            design::central_composite(&factors, variant, alpha, a.center.unwrap_or(6), a.blocks)?
        }
        DesignType::Factorial => {
            if a.blocks {
                bail!("--blocks is not available for the 3^k factorial");
            }
            design::three_level_factorial(&factors, a.center.unwrap_or(0))?
        }
    };
    if a.randomize || a.seed.is_some() {
        let seed = a.seed.unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_nanos() as u64)
                .unwrap_or(0)
        });
        d.randomize(seed);
        if a.format == Format::Csv {
            eprintln!("randomised run order with seed {seed}");
        }
    }
    match a.format {
        Format::Json => println!("{}", serde_json::to_string_pretty(&d)?),
        Format::Csv => print!("{}", design_csv(&d)?),
    }
    Ok(())
}

fn design_csv(d: &doe::Design) -> Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut head = vec!["Std".to_string(), "Run".to_string(), "Block".to_string()];
    head.extend(d.factors.iter().map(|f| f.name.clone()));
    w.write_record(&head)?;
    for r in d.runs_in_run_order() {
        let mut rec = vec![
            r.std_order.to_string(),
            r.run_order.to_string(),
            r.block.to_string(),
        ];
        rec.extend(r.actual.iter().map(|v| fmt_level(*v)));
        w.write_record(&rec)?;
    }
    Ok(String::from_utf8(
        w.into_inner().map_err(|e| anyhow!("{e}"))?,
    )?)
}

fn fmt_level(v: f64) -> String {
    let r = (v * 1e9).round() / 1e9;
    format!("{r}")
}
