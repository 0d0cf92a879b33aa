//! A finished study's comparison step: replicate runs at the optimum and at
//! the baseline (queued with the confirmation run), and the two sample sets
//! compared per response once they have all run.

use super::{parse_json, Result, Service, ServiceError};
use crate::status::Status;
use crate::store::NewComparisonRun;
use crate::study::{self, Arm};
use serde_json::{json, Value};
use std::collections::BTreeMap;

impl Service {
    /// Once the confirmation run is queued at the optimum, queues the
    /// comparison's replicate runs there and at the baseline (once; nothing
    /// when the study runs no comparison).
    pub async fn maybe_compare(&self, id: &str) -> Result<()> {
        let row = self.study_row(id).await?;
        let Some(point) = row.confirmation_point.as_deref() else {
            return Ok(());
        };
        if row.cancelled || !self.store.comparison_runs(id).await?.0.is_empty() {
            return Ok(());
        }
        let spec: study::StudySpec = parse_json(&row.spec)?;
        let Ok(plan) = spec.comparison_plan()? else {
            return Ok(());
        };
        let actual: Vec<f64> = parse_json(point)?;
        let mut runs = Vec::with_capacity(2 * plan.replicates);
        for arm in [Arm::Baseline, Arm::Optimum] {
            for k in 0..plan.replicates {
                let (scenario, parsed) = spec.arm_scenario(&plan, &actual, arm, k)?;
                let particles = self.check_limits("comparison", &parsed)?;
                runs.push(NewComparisonRun {
                    arm: arm.as_str().into(),
                    replicate: k as i64,
                    job: self.new_job(scenario, Some(id), particles),
                });
            }
        }
        if self
            .store
            .insert_comparison(id, point, &runs, self.queue.cfg.max_queued)
            .await?
        {
            self.queue.notify.notify_waiters();
            self.queue.changed(Some(id));
        }
        Ok(())
    }

    /// The comparison of the study's optimum with its baseline: the plan, each
    /// replicate run's state, and once all have succeeded the two sample sets
    /// compared per response ([`study::compare_arms`]). `status` is
    /// `not_configured` (with the `reason`) for a study that runs none, and
    /// `not_queued` until the optimum is known.
    pub async fn comparison(&self, id: &str) -> Result<Value> {
        let spec = self.study_spec(id).await?;
        let plan = match spec.comparison_plan()? {
            Ok(p) => p,
            Err(reason) => return Ok(json!({"status": "not_configured", "reason": reason})),
        };
        // the runs are queued when the optimum is; asking for it queues them
        if self.store.comparison_runs(id).await?.0.is_empty() {
            self.optimum(id).await?;
            self.maybe_compare(id).await?;
        }
        let (runs, point) = self.store.comparison_runs(id).await?;
        let names: Vec<String> = spec.doe_factors().into_iter().map(|f| f.name).collect();
        let mut v = json!({
            "replicates": plan.replicates,
            "level": plan.level,
            "baseline": plan.baseline,
        });
        let Some(point) = point else {
            v["status"] = json!("not_queued");
            v["reason"] =
                json!("the optimum has no solution, or the queue had no room for the runs yet");
            return Ok(v);
        };
        let point: Vec<f64> = parse_json(&point)?;
        v["optimum_factors"] = json!(names
            .iter()
            .cloned()
            .zip(point.iter().copied())
            .collect::<BTreeMap<_, _>>());
        let states: Vec<Status> = runs.iter().map(|r| r.state).collect();
        let status = if states.iter().all(|s| *s == Status::Succeeded) {
            Status::Succeeded
        } else if states.contains(&Status::Failed) {
            Status::Failed
        } else if states.contains(&Status::Cancelled) {
            Status::Cancelled
        } else if states.iter().any(|s| *s != Status::Queued) {
            Status::Running
        } else {
            Status::Queued
        };
        v["status"] = json!(status);
        v["progress"] =
            json!(runs.iter().map(|r| r.progress).sum::<f64>() / runs.len().max(1) as f64);
        let mut arms: BTreeMap<&str, Vec<BTreeMap<String, f64>>> = BTreeMap::new();
        let mut listed = Vec::with_capacity(runs.len());
        for r in &runs {
            let scalars: Option<BTreeMap<String, f64>> = match &r.scalars {
                Some(s) => Some(parse_json(s)?),
                None => None,
            };
            listed.push(json!({
                "arm": r.arm,
                "replicate": r.replicate,
                "job_id": r.job_id,
                "status": r.state,
                "progress": r.progress,
                "attempts": r.attempts,
                "seed": r.seed,
                "error": r.error,
                "results": scalars,
            }));
            if let Some(s) = scalars {
                arms.entry(if r.arm == "baseline" {
                    "baseline"
                } else {
                    "optimum"
                })
                .or_default()
                .push(s);
            }
        }
        v["runs"] = Value::Array(listed);
        if status == Status::Succeeded {
            let none = Vec::new();
            let responses = study::compare_arms(
                &spec,
                plan.level,
                arms.get("baseline").unwrap_or(&none),
                arms.get("optimum").unwrap_or(&none),
            );
            v["responses"] = serde_json::to_value(responses)
                .map_err(|e| ServiceError::Internal(e.to_string()))?;
        }
        Ok(v)
    }
}
