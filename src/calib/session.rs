//! One ask/tell loop whatever the flow: a calibration of named parameters
//! (the general form and `adhesion`) or a replicate flow (`radius`,
//! `contacts`), with string keys for its runs so a job queue can link each
//! run to a job and resume after a restart. Pure, like the rest of `calib`.

use super::calibrate::{BedRequest, Calibration};
use super::flows::{Flow, FlowKind};
use super::recordings::Recording;
use crate::dem::scenarios::{ScenarioSpec, SimResult};
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// The state of a loop (it serializes; the recordings are not in it).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Session {
    Calibrate(Box<Calibration>),
    Flow(Box<Flow>),
}

/// A run to do, keyed.
#[derive(Debug, Clone)]
pub struct SessionRun {
    /// `POINT.GROUP` (a calibration) or the plan's index (a flow).
    pub key: String,
    pub spec: ScenarioSpec,
    pub label: String,
    /// The shared settled bed it branches from (its key starts `bed.`, never
    /// a run's key); `None`: it settles its own.
    pub bed: Option<BedRequest>,
}

impl Session {
    /// Re-attaches the recordings a saved calibration does not carry.
    pub fn resume(self, recordings: Vec<Recording>) -> Session {
        match self {
            Session::Calibrate(c) => {
                Session::Calibrate(Box::new(Calibration::resume(*c, recordings)))
            }
            f => f,
        }
    }

    /// The runs to do now (the same ones again until they are told).
    pub fn ask(&mut self) -> Vec<SessionRun> {
        match self {
            Session::Calibrate(c) => c
                .ask()
                .into_iter()
                .map(|r| SessionRun {
                    key: format!("{}.{}", r.point, r.group),
                    spec: r.spec,
                    label: r.label,
                    bed: r.bed,
                })
                .collect(),
            Session::Flow(f) => f
                .ask()
                .into_iter()
                .map(|r| SessionRun {
                    key: r.index.to_string(),
                    spec: r.spec,
                    label: r.label,
                    bed: None,
                })
                .collect(),
        }
    }

    pub fn tell(&mut self, key: &str, result: Result<&SimResult, String>) -> Result<(), String> {
        let bad = || format!("no run `{key}` was asked");
        match self {
            Session::Calibrate(c) => {
                let (p, g) = key.split_once('.').ok_or_else(bad)?;
                let p: usize = p.parse().map_err(|_| bad())?;
                let g: usize = g.parse().map_err(|_| bad())?;
                c.tell(p, g, result)
            }
            Session::Flow(f) => f.tell(key.parse().map_err(|_| bad())?, result),
        }
    }

    pub fn dem_runs(&self) -> usize {
        match self {
            Session::Calibrate(c) => c.dem_runs(),
            Session::Flow(f) => f.dem_runs(),
        }
    }

    /// The most DEM runs the loop will ask for.
    pub fn planned_runs(&self) -> usize {
        match self {
            Session::Calibrate(c) => c.budget_runs,
            Session::Flow(f) => f.runs.len(),
        }
    }

    /// The report, as the CLI's `--json` gives it (without `wall_s`).
    pub fn report(&self) -> Result<Value, String> {
        let v = match self {
            Session::Calibrate(c) => serde_json::to_value(c.report()?),
            Session::Flow(f) => match f.kind {
                FlowKind::Radius => serde_json::to_value(f.radius_report()?),
                FlowKind::Contacts => serde_json::to_value(f.contacts_report()?),
            },
        };
        v.map_err(|e| e.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::recordings::parse_json;

    #[test]
    fn a_flow_session_keys_its_runs_and_survives_a_round_trip() {
        let text = r#"{"format":"remora.recording/1","id":"b","scenario":{"kind":"bulk_density"},"scalars":{"bulk_density_kg_m3":250}}"#;
        let recs = parse_json("t", text).unwrap();
        let f = Flow::radius(&recs, &[1.0, 1.5], 2, 1, 0.05).unwrap();
        let mut s = Session::Flow(Box::new(f));
        let asks = s.ask();
        assert_eq!(
            asks.iter().map(|a| a.key.as_str()).collect::<Vec<_>>(),
            ["0", "1", "2", "3"]
        );
        s.tell("2", Err("boom".into())).unwrap();
        assert!(s.tell("x", Err("boom".into())).is_err());
        let back: Session = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
        let mut back = back.resume(recs);
        assert_eq!(back.dem_runs(), 1);
        assert_eq!(back.planned_runs(), 4);
        assert_eq!(back.ask().len(), 3);
        assert!(back.report().unwrap()["radii"].is_array());
    }
}
