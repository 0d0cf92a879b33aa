//! A finished study's results: the analysis and report, the (cached) optimum,
//! the confirmation run and the runs as CSV.

use super::{parse_json, study_status, Result, Service, ServiceError};
use crate::status::Status;
use crate::store::StudyRow;
use crate::study::{self, FieldError, SolutionView, StudySpec};
use serde_json::Value;
use std::collections::BTreeMap;
use std::sync::Arc;

/// Most studies whose optimum is kept.
const OPTIMA_KEPT: usize = 1024;

/// A hash of a study's results: the version its optimum was computed for.
fn results_version(results: &BTreeMap<usize, BTreeMap<String, f64>>) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    for (k, m) in results {
        k.hash(&mut h);
        for (name, v) in m {
            name.hash(&mut h);
            v.to_bits().hash(&mut h);
        }
    }
    h.finish()
}

impl Service {
    /// The study, its design and the results by standard order; refuses (409)
    /// unless every design point succeeded.
    async fn finished(
        &self,
        id: &str,
    ) -> Result<(
        StudyRow,
        StudySpec,
        crate::doe::Design,
        BTreeMap<usize, BTreeMap<String, f64>>,
    )> {
        let row = self.study_row(id).await?;
        let runs = self.store.study_runs(id).await?;
        let states: Vec<Status> = runs.iter().map(|r| r.state).collect();
        let status = study_status(row.cancelled, &states);
        if status != Status::Succeeded {
            let done = states.iter().filter(|&&s| s == Status::Succeeded).count();
            return Err(ServiceError::Conflict(format!(
                "study {id} is {status} ({done} of {} runs succeeded); the analysis needs every run",
                runs.len()
            )));
        }
        let spec: StudySpec = parse_json(&row.spec)?;
        let design: crate::doe::Design = parse_json(&row.design)?;
        let mut results = BTreeMap::new();
        for r in &runs {
            let s: BTreeMap<String, f64> = parse_json(r.scalars.as_deref().unwrap_or("{}"))?;
            results.insert(r.std_order as usize, s);
        }
        Ok((row, spec, design, results))
    }

    /// ANOVA and statistics of one response (the study's model unless `model`).
    /// A constant response, or one the study's own model cannot be fitted to,
    /// is an outcome ([`study::ResponseAnalysis`]); a `model` or `reduce` the
    /// caller asked for that the runs cannot support is an invalid `model`.
    ///
    /// `partial`: analyse the runs that succeeded so far, whatever the study's
    /// state (the runs left out are listed by [`Service::partial_design`]).
    pub async fn analyze(
        &self,
        id: &str,
        response: Option<&str>,
        model: Option<crate::doe::ModelSpec>,
        reduce: Option<f64>,
        partial: bool,
    ) -> Result<study::ResponseAnalysis> {
        let (spec, design, results) = if partial {
            let (spec, design, results, _) = self.partial_design(id).await?;
            (spec, design, results)
        } else {
            let (_, spec, design, results) = self.finished(id).await?;
            (spec, design, results)
        };
        let response = match response {
            Some(r) => {
                if !spec.responses.iter().any(|x| x == r) {
                    return Err(FieldError::new(
                        "response",
                        format!(
                            "`{r}` is not a response of the study ({})",
                            spec.responses.join(", ")
                        ),
                    )
                    .into());
                }
                r.to_string()
            }
            None => spec.responses[0].clone(),
        };
        let asked = model.is_some() || reduce.is_some();
        let opts = study::analysis_options(model.unwrap_or(spec.design.model.clone()), reduce);
        let an = tokio::task::spawn_blocking(move || {
            study::analyze_response(&design, &results, &response, &opts)
        })
        .await
        .map_err(|e| ServiceError::Internal(e.to_string()))?;
        match an {
            study::ResponseAnalysis::NotEstimable { reason, .. } if asked => {
                Err(FieldError::new("model", reason).into())
            }
            an => Ok(an),
        }
    }

    /// The study's text report, as `remora study run` prints it: each
    /// response's ANOVA and fit (or why there is none), the optimum and its
    /// confirmation run (`crate::report`). The study must have finished.
    pub async fn report(&self, id: &str) -> Result<String> {
        use crate::report::study::{render_confirmation, render_optimum, render_response};
        let spec = self.study_spec(id).await?;
        let mut s = String::new();
        for r in &spec.responses {
            s += &render_response(&self.analyze(id, Some(r), None, None, false).await?);
        }
        if spec.goals.is_empty() {
            s += "== Optimum ==\nthe study has no goals: nothing to optimise\n";
            return Ok(s);
        }
        let o = self.optimum(id).await?;
        s += &render_optimum(&o);
        if o["confirmation"].is_object() {
            s += &render_confirmation(&o["confirmation"]);
        }
        s += &crate::report::study::render_comparison(&self.comparison(id).await?);
        Ok(s)
    }

    /// [`Service::analyze`] as JSON (`remora fit --json`'s shape, or the
    /// constant / not-estimable outcome).
    pub async fn analysis(
        &self,
        id: &str,
        response: Option<&str>,
        model: Option<crate::doe::ModelSpec>,
        reduce: Option<f64>,
        partial: bool,
    ) -> Result<String> {
        let an = self.analyze(id, response, model, reduce, partial).await?;
        let mut v = an.to_json();
        if partial {
            let (_, design, _, left_out) = self.partial_design(id).await?;
            v["partial"] = Value::Bool(true);
            v["runs_used"] = design.runs.len().into();
            v["runs_left_out"] = serde_json::to_value(left_out).unwrap_or_default();
        }
        Ok(v.to_string())
    }

    /// The study's design cut to the runs that succeeded so far, their
    /// results, and the standard orders of the runs left out.
    pub async fn partial_design(
        &self,
        id: &str,
    ) -> Result<(
        StudySpec,
        crate::doe::Design,
        BTreeMap<usize, BTreeMap<String, f64>>,
        Vec<usize>,
    )> {
        let row = self.study_row(id).await?;
        let runs = self.store.study_runs(id).await?;
        let spec: StudySpec = parse_json(&row.spec)?;
        let mut design: crate::doe::Design = parse_json(&row.design)?;
        let mut results = BTreeMap::new();
        for r in runs.iter().filter(|r| r.state == Status::Succeeded) {
            let s: BTreeMap<String, f64> = parse_json(r.scalars.as_deref().unwrap_or("{}"))?;
            results.insert(r.std_order as usize, s);
        }
        let left_out: Vec<usize> = design
            .runs
            .iter()
            .map(|r| r.std_order)
            .filter(|o| !results.contains_key(o))
            .collect();
        design.runs.retain(|r| results.contains_key(&r.std_order));
        if design.runs.is_empty() {
            return Err(ServiceError::Conflict(format!(
                "study {id} has no succeeded run yet: nothing to analyse"
            )));
        }
        Ok((spec, design, results, left_out))
    }

    /// Ranked solutions over the goals that can take part, the goals left out
    /// (`skipped_goals`, `warnings`), `reason` when there is no solution, and the
    /// confirmation run (queued on first need). Answers for every study that
    /// succeeded, whatever its responses did.
    pub async fn optimum(&self, id: &str) -> Result<Value> {
        let (row, spec, design, results) = self.finished(id).await?;
        let version = results_version(&results);
        let cached = self
            .optima
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get(id)
            .filter(|(v, _)| *v == version)
            .map(|(_, o)| o.clone());
        let out = match cached {
            Some(o) => o,
            None => {
                let spec2 = spec.clone();
                let o = Arc::new(
                    tokio::task::spawn_blocking(move || study::optimum(&spec2, &design, &results))
                        .await
                        .map_err(|e| ServiceError::Internal(e.to_string()))?,
                );
                let mut m = self.optima.lock().unwrap_or_else(|e| e.into_inner());
                if m.len() >= OPTIMA_KEPT {
                    m.clear();
                }
                m.insert(id.to_string(), (version, o.clone()));
                o
            }
        };
        let names: Vec<String> = spec.doe_factors().into_iter().map(|f| f.name).collect();
        let (goals, solutions): (Value, Vec<SolutionView>) = match &out.optimization {
            Some(opt) => (
                serde_json::to_value(&opt.goals).unwrap_or_default(),
                opt.solutions
                    .iter()
                    .map(|s| SolutionView::from_solution(&names, s))
                    .collect(),
            ),
            None => (Value::Array(vec![]), vec![]),
        };
        let mut confirmation = serde_json::json!({"status": "not_queued"});
        let job_id = match row.confirmation_job_id {
            Some(j) => Some(j),
            None if out.optimization.is_some() => {
                self.maybe_confirm(id).await?;
                self.study_row(id).await?.confirmation_job_id
            }
            None => None,
        };
        if let Some(jid) = job_id {
            confirmation = self.confirmation(id, &jid, &names, &out.fits).await?;
        }
        Ok(serde_json::json!({
            "factors": names,
            "goals": goals,
            "solutions": solutions,
            "skipped_goals": out.skipped,
            "indistinct_levels": out.indistinct_levels,
            "warnings": out.warnings,
            "reason": out.reason,
            "confirmation": confirmation,
        }))
    }

    /// The confirmation run's state; once it succeeded, its observed scalars
    /// checked against the prediction intervals of the fits.
    async fn confirmation(
        &self,
        id: &str,
        jid: &str,
        names: &[String],
        fits: &[crate::doe::FitResult],
    ) -> Result<Value> {
        let job = self.get_job(jid).await?;
        let row = self.study_row(id).await?;
        let point: Vec<f64> = parse_json(row.confirmation_point.as_deref().unwrap_or("[]"))?;
        let mut c = serde_json::json!({
            "job_id": jid,
            "status": job.state,
            "factors": names.iter().cloned().zip(point.iter().copied()).collect::<BTreeMap<_, _>>(),
        });
        if job.state == Status::Failed {
            c["error"] = serde_json::to_value(&job.error).unwrap_or_default();
        }
        if job.state == Status::Succeeded {
            let scalars: BTreeMap<String, f64> = match self.store.job_result(jid).await? {
                Some(r) => parse_json::<Value>(&r)?
                    .get("scalars")
                    .cloned()
                    .and_then(|v| serde_json::from_value(v).ok())
                    .unwrap_or_default(),
                None => BTreeMap::new(),
            };
            let mut checks = Vec::new();
            for fit in fits {
                if let Some(&y) = scalars.get(&fit.response) {
                    let coded = fit.to_coded(&point);
                    let v = crate::doe::optimize::confirm(fit, &coded, &[y], 0.95)
                        .map_err(|e| ServiceError::Internal(e.to_string()))?;
                    checks.push(v);
                }
            }
            c["observed"] = serde_json::to_value(&scalars).unwrap_or_default();
            c["inside_prediction_interval"] = Value::Bool(checks.iter().all(|v| v.inside));
            c["checks"] = serde_json::to_value(&checks).unwrap_or_default();
        }
        Ok(c)
    }

    /// When every design point has succeeded and the study has goals, queues one
    /// confirmation run at the best solution (once).
    pub async fn maybe_confirm(&self, id: &str) -> Result<()> {
        let row = self.study_row(id).await?;
        if row.confirmation_job_id.is_some() {
            return self.maybe_compare(id).await;
        }
        if row.cancelled {
            return Ok(());
        }
        let (_, spec, design, results) = match self.finished(id).await {
            Ok(v) => v,
            Err(ServiceError::Conflict(_)) => return Ok(()),
            Err(e) => return Err(e),
        };
        if spec.goals.is_empty() {
            return Ok(());
        }
        let spec2 = spec.clone();
        let best = tokio::task::spawn_blocking(move || {
            study::optimum(&spec2, &design, &results)
                .optimization
                .and_then(|o| o.solutions.first().map(|s| s.actual.clone()))
        })
        .await
        .map_err(|e| ServiceError::Internal(e.to_string()))?;
        let Some(point) = best else { return Ok(()) };
        let (scenario, parsed) = study::scenario_at(&spec, &point)?;
        let particles = self.check_limits("scenario", &parsed)?;
        let job = self.new_job(scenario, Some(id), particles);
        let point_json = serde_json::to_string(&point).unwrap_or_default();
        if self
            .store
            .set_confirmation(id, &job, &point_json, self.queue.cfg.max_queued)
            .await?
        {
            self.queue.notify.notify_waiters();
            self.queue.changed(Some(id));
        }
        self.maybe_compare(id).await
    }

    /// The runs as CSV: `Std,Run,Block`, the factors, the responses (the input
    /// `remora fit` reads).
    pub async fn runs_csv(&self, id: &str) -> Result<String> {
        let row = self.study_row(id).await?;
        let spec: StudySpec = parse_json(&row.spec)?;
        let runs = self.store.study_runs(id).await?;
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut head: Vec<String> = vec!["Std".into(), "Run".into(), "Block".into()];
        head.extend(spec.factors.iter().map(|f| f.name.trim().to_string()));
        head.extend(spec.responses.iter().cloned());
        let csv_err = |e: csv::Error| ServiceError::Internal(e.to_string());
        w.write_record(&head).map_err(csv_err)?;
        for r in &runs {
            let factors: BTreeMap<String, f64> = parse_json(&r.factors)?;
            let scalars: BTreeMap<String, f64> = parse_json(r.scalars.as_deref().unwrap_or("{}"))?;
            let mut rec = vec![
                r.std_order.to_string(),
                r.run_order.to_string(),
                r.block.to_string(),
            ];
            for f in &spec.factors {
                rec.push(
                    factors
                        .get(f.name.trim())
                        .map(|v| crate::doe::fmt_level(*v))
                        .unwrap_or_default(),
                );
            }
            for resp in &spec.responses {
                rec.push(scalars.get(resp).map(|v| v.to_string()).unwrap_or_default());
            }
            w.write_record(&rec).map_err(csv_err)?;
        }
        let bytes = w
            .into_inner()
            .map_err(|e| ServiceError::Internal(e.to_string()))?;
        String::from_utf8(bytes).map_err(|e| ServiceError::Internal(e.to_string()))
    }
}
