//! A recording against the simulation of its scenario: each simulated
//! channel put on the recorded axis (time from the start of the turn, or the
//! plates' travel), the time-origin offset found as a nuisance parameter, the
//! residuals' noise model fitted, and the recorded scalars set beside the
//! simulated ones.

use super::noise::{estimate, MeanTerms, NoiseFit};
use super::recordings::{Axis, Channel, Recording, Sigma};
use crate::dem::scenarios::{Series, SimResult};
use serde::Serialize;
use std::collections::BTreeMap;

/// A simulated series on the axis its recording uses.
#[derive(Debug, Clone, PartialEq)]
pub struct SimChannel {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
}

/// The simulated counterpart of a recorded channel: `residual_mass_g` on time
/// since the turn began (`turn_start_s`), `fill_height_mm` on time since the
/// start, `force_n` on the plates' travel from where the pull began (mm).
pub fn simulated_channel(res: &SimResult, name: &str) -> Result<SimChannel, String> {
    channel_of(&res.kind, &res.scalars, &res.series, name)
}

fn channel_of(
    kind: &str,
    scalars: &BTreeMap<String, f64>,
    all: &BTreeMap<String, Series>,
    name: &str,
) -> Result<SimChannel, String> {
    let series = |k: &str| {
        all.get(k)
            .ok_or_else(|| format!("the {kind} result has no `{k}` series"))
    };
    let ch = match name {
        "residual_mass_g" => {
            let s = series(name)?;
            let t0 = scalars
                .get("turn_start_s")
                .or_else(|| scalars.get("settle_end_s"))
                .copied()
                .unwrap_or(0.0);
            SimChannel {
                x: s.t_s.iter().map(|t| t - t0).collect(),
                y: s.values.clone(),
            }
        }
        "fill_height_mm" => {
            let s = series(name)?;
            SimChannel {
                x: s.t_s.clone(),
                y: s.values.clone(),
            }
        }
        "force_n" => {
            let f = series("force_n")?;
            let d = series("separation_m")?;
            if d.values.len() != f.values.len() {
                return Err("force_n and separation_m differ in length".into());
            }
            // a recording starts at the pull: when the run first presses
            // (the separation falls, as in a sphere test's approach), keep
            // the pull from the deepest separation on
            let x: Vec<f64> = d.values.iter().map(|m| m * 1e3).collect();
            let start = if x.windows(2).all(|w| w[1] >= w[0]) {
                0
            } else {
                let min = x.iter().copied().fold(f64::INFINITY, f64::min);
                x.iter().rposition(|v| *v == min).unwrap_or(0)
            };
            SimChannel {
                x: x[start..].to_vec(),
                y: f.values[start..].to_vec(),
            }
        }
        other => {
            return Err(format!(
                "no simulated counterpart for the channel `{other}`"
            ))
        }
    };
    if ch.x.is_empty() {
        return Err(format!("the simulated `{name}` series is empty"));
    }
    Ok(ch)
}

/// `sim` at `x` by linear interpolation, held at its first and last values
/// outside its range (a turn test ends at rest: its last value holds). The
/// axis need only be non-decreasing.
pub fn interpolate(sim: &SimChannel, x: f64) -> f64 {
    let (xs, ys) = (&sim.x, &sim.y);
    let n = xs.len();
    if x <= xs[0] {
        return ys[0];
    }
    if x >= xs[n - 1] {
        return ys[n - 1];
    }
    let k = xs.partition_point(|v| *v <= x).clamp(1, n - 1);
    let (x0, x1) = (xs[k - 1], xs[k]);
    if x1 <= x0 {
        return ys[k];
    }
    ys[k - 1] + (ys[k] - ys[k - 1]) * (x - x0) / (x1 - x0)
}

/// One channel compared.
#[derive(Debug, Clone, Serialize)]
pub struct ChannelComparison {
    pub channel: String,
    pub axis: &'static str,
    pub points: usize,
    /// The recorded axis is the simulated one shifted by this (s; time axes only).
    pub offset_s: f64,
    pub rmse: f64,
    /// The residuals' noise model (None under 8 points: then the stated
    /// `sigma`, or the RMS, is taken as white noise).
    pub noise: Option<NoiseFit>,
    /// Negative log-likelihood of the residuals under that noise model.
    pub nll: f64,
    /// Whitened residuals: iid N(0, 1) when the model explains the recording.
    pub whitened: Vec<f64>,
    /// The simulation on the recorded axis.
    pub simulated: Vec<f64>,
}

/// A recorded scalar beside the simulated one.
#[derive(Debug, Clone, Serialize)]
pub struct ScalarComparison {
    pub name: String,
    pub recorded: f64,
    pub simulated: Option<f64>,
    /// recorded − simulated.
    pub residual: Option<f64>,
}

/// A recording compared with one simulation of its scenario.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    pub id: String,
    pub kind: String,
    pub channels: Vec<ChannelComparison>,
    pub scalars: Vec<ScalarComparison>,
}

/// How the time-origin offset is searched: ± this fraction of the recorded span.
const OFFSET_SPAN_FRACTION: f64 = 0.1;

/// Compares a recording with a result of its scenario. Time offsets are
/// searched within ±10 % of the recorded span (least squares of the
/// residuals after tare and drift, on a 41-point grid refined by golden
/// section), then the noise model is fitted at the chosen offset.
pub fn compare(rec: &Recording, res: &SimResult) -> Result<Comparison, String> {
    compare_parts(rec, &res.kind, &res.scalars, &res.series)
}

/// [`compare`] on a result's kind, scalars and series.
pub fn compare_parts(
    rec: &Recording,
    kind: &str,
    sim_scalars: &BTreeMap<String, f64>,
    series: &BTreeMap<String, Series>,
) -> Result<Comparison, String> {
    let mut channels = Vec::new();
    for (name, ch) in &rec.channels {
        let sim = channel_of(kind, sim_scalars, series, name)?;
        channels.push(compare_channel(name, ch, &sim)?);
    }
    let scalars = rec
        .scalars
        .iter()
        .map(|(k, v)| {
            let s = sim_scalars.get(k).copied();
            ScalarComparison {
                name: k.clone(),
                recorded: *v,
                simulated: s,
                residual: s.map(|s| v - s),
            }
        })
        .collect();
    Ok(Comparison {
        id: rec.id.clone(),
        kind: rec.kind().to_string(),
        channels,
        scalars,
    })
}

fn residuals(ch: &Channel, sim: &SimChannel, offset: f64) -> (Vec<f64>, Vec<f64>) {
    let simulated: Vec<f64> = ch.x.iter().map(|x| interpolate(sim, x - offset)).collect();
    let r = ch
        .values
        .iter()
        .zip(&simulated)
        .map(|(a, b)| a - b)
        .collect();
    (r, simulated)
}

/// Sum of squares after a least-squares line (tare + drift) through `r`.
fn detrended_ss(x: &[f64], r: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, mr) = (x.iter().sum::<f64>() / n, r.iter().sum::<f64>() / n);
    let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
    let sxr: f64 = x.iter().zip(r).map(|(a, b)| (a - mx) * (b - mr)).sum();
    let slope = if sxx > 0.0 { sxr / sxx } else { 0.0 };
    x.iter()
        .zip(r)
        .map(|(a, b)| (b - mr - slope * (a - mx)).powi(2))
        .sum()
}

fn compare_channel(
    name: &str,
    ch: &Channel,
    sim: &SimChannel,
) -> Result<ChannelComparison, String> {
    let n = ch.x.len();
    let offset = if ch.axis == Axis::Time && n >= 3 {
        best_offset(ch, sim)
    } else {
        0.0
    };
    let (r, simulated) = residuals(ch, sim, offset);
    let rmse = (r.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
    let (noise, nll, whitened) = if n >= 8 && detrended_ss(&ch.x, &r) > 0.0 {
        let fit = estimate(
            &ch.x,
            &r,
            MeanTerms {
                tare: true,
                drift: ch.axis == Axis::Time,
            },
        )?;
        let w = fit.model.whiten(&ch.x, &r);
        (Some(fit), fit.nll, w)
    } else {
        // too short for a noise model: white noise of the stated sigma, else the RMS
        let sig: Vec<f64> = match &ch.sigma {
            Some(Sigma::Constant(s)) => vec![*s; n],
            Some(Sigma::PerPoint(s)) => s.clone(),
            None => vec![rmse.max(f64::MIN_POSITIVE); n],
        };
        let w: Vec<f64> = r.iter().zip(&sig).map(|(a, s)| a / s).collect();
        let nll = 0.5 * w.iter().map(|v| v * v).sum::<f64>()
            + sig
                .iter()
                .map(|s| (s * (2.0 * std::f64::consts::PI).sqrt()).ln())
                .sum::<f64>();
        (None, nll, w)
    };
    Ok(ChannelComparison {
        channel: name.to_string(),
        axis: ch.axis.key(),
        points: n,
        offset_s: offset,
        rmse,
        noise,
        nll,
        whitened,
        simulated,
    })
}

fn best_offset(ch: &Channel, sim: &SimChannel) -> f64 {
    let span = ch.x[ch.x.len() - 1] - ch.x[0];
    let w = OFFSET_SPAN_FRACTION * span;
    let cost = |o: f64| detrended_ss(&ch.x, &residuals(ch, sim, o).0);
    let grid = 40;
    let (mut best, mut best_c) = (0.0, cost(0.0));
    for i in 0..=grid {
        let o = -w + 2.0 * w * i as f64 / grid as f64;
        let c = cost(o);
        if c < best_c - 1e-15 * best_c.abs() {
            best = o;
            best_c = c;
        }
    }
    // golden section inside the grid cell around the best point
    let h = 2.0 * w / grid as f64;
    let (mut a, mut b) = (best - h, best + h);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    // one new cost a step: the interior point kept is the other's next one
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (cost(c), cost(d));
    for _ in 0..40 {
        if fc < fd {
            b = d;
            (d, fd) = (c, fc);
            c = b - g * (b - a);
            fc = cost(c);
        } else {
            a = c;
            (c, fc) = (d, fd);
            d = a + g * (b - a);
            fd = cost(d);
        }
    }
    let o = 0.5 * (a + b);
    if cost(o) < best_c {
        o
    } else {
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::recordings::Recording;
    use serde_json::json;

    type Parts = (BTreeMap<String, f64>, BTreeMap<String, Series>);

    fn sim_result(t0: f64) -> Parts {
        // a residual mass that falls from 2.0 to 1.8 g over the first 10 s of the turn
        let mut s = Series::default();
        for i in 0..=400 {
            let t = t0 + i as f64 * 0.05;
            let tt = (t - t0).max(0.0);
            s.push(t, 1.8 + 0.2 * (-tt / 3.0).exp());
        }
        let mut series = BTreeMap::new();
        series.insert("residual_mass_g".into(), s);
        let mut scalars = BTreeMap::new();
        scalars.insert("turn_start_s".into(), t0);
        scalars.insert("residual_mass_g".into(), 1.8);
        (scalars, series)
    }

    #[test]
    fn interpolation_holds_the_ends() {
        let s = SimChannel {
            x: vec![0.0, 1.0, 2.0],
            y: vec![1.0, 3.0, 2.0],
        };
        assert_eq!(interpolate(&s, -1.0), 1.0);
        assert_eq!(interpolate(&s, 0.5), 2.0);
        assert_eq!(interpolate(&s, 1.5), 2.5);
        assert_eq!(interpolate(&s, 9.0), 2.0);
    }

    #[test]
    fn a_recording_shifted_in_time_is_put_back_and_its_noise_measured() {
        // the recording is the simulation 0.4 s late, plus a tare of 5 mg and white noise
        let (scalars, series) = sim_result(2.0);
        let sim = channel_of("drip_droop", &scalars, &series, "residual_mass_g").unwrap();
        let mut rng = crate::rng::Rng::new(4);
        let t: Vec<f64> = (0..200).map(|i| i as f64 * 0.1).collect();
        let v: Vec<f64> = t
            .iter()
            .map(|&t| {
                let noise = 0.001 * (rng.uniform() - 0.5) * 12f64.sqrt();
                interpolate(&sim, t - 0.4) + 0.005 + noise
            })
            .collect();
        let rec = Recording::from_value(&json!({
            "format": "remora.recording/1", "id": "r",
            "scenario": {"kind": "drip_droop"},
            "channels": {"residual_mass_g": {"t_s": t, "values": v}},
            "scalars": {"residual_mass_g": 1.79}
        }))
        .unwrap();
        let c = compare_parts(&rec, "drip_droop", &scalars, &series).unwrap();
        let ch = &c.channels[0];
        assert!((ch.offset_s - 0.4).abs() < 0.02, "offset {}", ch.offset_s);
        let noise = ch.noise.unwrap();
        assert!((noise.model.tare - 0.005).abs() < 5e-4, "{noise:?}");
        let total = (noise.model.sigma_white.powi(2) + noise.model.sigma_ar.powi(2)).sqrt();
        assert!((total - 0.001).abs() < 2.5e-4, "{noise:?}");
        let s = &c.scalars[0];
        assert!((s.residual.unwrap() - (-0.01)).abs() < 1e-12);
    }
}
