//! Tests of studies: parsing, planning, patching, analysis and the optimum.

use super::*;
use crate::dem::scenarios::ScenarioSpec;
use crate::doe::{optimize::Goal, ModelSpec};
use serde_json::Value;
use std::collections::BTreeMap;

fn study() -> StudySpec {
    parse_json(
        br#"{"name":"t","factors":[
              {"name":"speed","unit":"m/s","low":0.001,"high":0.003,"parameter":"speed_m_s"},
              {"name":"radius","unit":"mm","low":0.5,"high":0.9,"parameter":"particle_radius_mm"},
              {"name":"preload","unit":"um","low":10,"high":30,"parameter":"preload_overlap_um"}],
              "design":{"type":"bbd","center_points":3,"seed":7},
              "scenario":{"kind":"pulloff"},
              "responses":["peak_force_n"],
              "goals":[{"response":"peak_force_n","goal":"maximize"}]}"#,
    )
    .unwrap()
}

fn seeds(s: &StudySpec) -> Vec<Option<u64>> {
    s.plan()
        .unwrap()
        .points
        .iter()
        .map(|p| p.scenario.get("seed").and_then(Value::as_u64))
        .collect()
}

#[test]
fn every_run_draws_its_own_seed_from_the_study_seed_unless_told_not_to() {
    let s = study();
    let a = seeds(&s);
    assert_eq!(a.len(), 15);
    let mut distinct: Vec<u64> = a.iter().map(|v| v.unwrap()).collect();
    distinct.sort_unstable();
    distinct.dedup();
    assert_eq!(
        distinct.len(),
        15,
        "the centre points must not repeat one run"
    );
    // the parsed spec runs that seed too, and it fits a JSON number exactly
    let plan = s.plan().unwrap();
    for p in &plan.points {
        let seed = p.scenario["seed"].as_u64().unwrap();
        assert!(seed < 1 << 32);
        let ScenarioSpec::Pulloff(ps) = &p.spec else {
            panic!()
        };
        assert_eq!(ps.seed, seed);
    }
    // deterministic: the same study gives the same seeds, by standard order
    assert_eq!(seeds(&s), a);
    for (p, seed) in plan.points.iter().zip(&a) {
        assert_eq!(*seed, s.run_seed(p.std_order as u64));
    }
    // another study seed, other seeds
    let mut t = s.clone();
    t.design.seed = Some(8);
    assert_ne!(seeds(&t), a);
    // the confirmation run gets one of its own
    let (conf, _) = scenario_at(&s, &[0.002, 0.7, 20.0]).unwrap();
    assert!(!distinct.contains(&conf["seed"].as_u64().unwrap()));
    // replicate_seeds: false keeps the template's seed everywhere
    let mut k = s.clone();
    k.design.replicate_seeds = false;
    k.scenario["seed"] = Value::from(5);
    assert!(seeds(&k).iter().all(|v| *v == Some(5)));
    // a factor that drives the seed itself wins
    let mut f = s.clone();
    f.factors[2].parameter = "seed".into();
    f.factors[2].low = 1.0;
    f.factors[2].high = 3.0;
    assert!(f.run_seed(1).is_none());
}

#[test]
fn replicate_seeds_is_on_by_default_and_can_be_turned_off_in_json() {
    assert!(study().design.replicate_seeds);
    let s: StudySpec = parse_json(
        br#"{"name":"t","factors":[{"name":"a","low":0,"high":1,"parameter":"speed_m_s"}],
              "design":{"type":"factorial","replicate_seeds":false},
              "scenario":{"kind":"pulloff"},"responses":["peak_force_n"]}"#,
    )
    .unwrap();
    assert!(!s.design.replicate_seeds);
}

#[test]
fn responses_must_be_scalars_of_the_scenario() {
    let mut s = study();
    s.responses.push("thickness_cv".into());
    let e = s.plan().unwrap_err();
    assert_eq!(e.path, "responses[1]");
    assert!(e.reason.contains("peak_force_n"), "{e}");
}

#[test]
fn integer_parameters_take_whole_levels_and_name_the_factor_otherwise() {
    let mut s = study();
    s.factors[0] = StudyFactor {
        name: "points".into(),
        unit: String::new(),
        low: 50.0,
        high: 150.0,
        parameter: "series_points".into(),
    };
    let p = s.plan().unwrap();
    assert!(p
        .points
        .iter()
        .any(|pt| pt.scenario["series_points"] == serde_json::json!(100)));
    s.factors[0].high = 151.0;
    let e = s.plan().unwrap_err();
    assert_eq!(e.path, "factors[0].parameter", "{e}");
    assert!(
        e.reason.contains("whole numbers") && e.reason.contains("100.5"),
        "{e}"
    );
}

#[test]
fn a_byte_order_mark_is_skipped_and_nan_is_named() {
    let mut text = b"\xef\xbb\xbf".to_vec();
    text.extend_from_slice(serde_json::to_string(&study()).unwrap().as_bytes());
    assert_eq!(parse_json::<StudySpec>(&text).unwrap(), study());
    let e = parse_json::<StudySpec>(br#"{"name": NaN}"#).unwrap_err();
    assert!(e.reason.contains("found `NaN"), "{e}");
}

#[test]
fn plan_writes_levels_at_paths() {
    let p = study().plan().unwrap();
    assert_eq!(p.points.len(), 15);
    let pt = &p.points[0];
    assert_eq!(pt.scenario["speed_m_s"], serde_json::json!(0.001));
    assert_eq!(pt.scenario["fidelity"], serde_json::json!("quick"));
}

#[test]
fn errors_name_the_field() {
    let mut s = study();
    s.factors[1].parameter = "nope.deeper".into();
    assert_eq!(s.plan().unwrap_err().path, "factors[1].parameter");
    let mut s = study();
    s.factors[0].high = 5.0;
    assert_eq!(s.plan().unwrap_err().path, "factors[0].high");
    let mut s = study();
    s.design.model = ModelSpec::Cubic;
    s.design.center_points = 0;
    assert_eq!(s.plan().unwrap_err().path, "design.model");
    let e = parse_json::<StudySpec>(
        br#"{"name":"x","factors":[{"name":"a","low":1,"high":2,"parameter":"p","bogus":1}]}"#,
    )
    .unwrap_err();
    assert!(e.path.starts_with("factors[0]"), "{e:?}");
    let e = parse_json::<StudySpec>(br#"{"name":"x"}"#).unwrap_err();
    assert_eq!(e.path, "factors", "{e:?}");
}

/// Results of every design point: `flat` constant, `bowl` a quadratic with
/// its minimum inside the cube at coded (0.5, 0.2, -0.3), `noisy` missing.
fn results(plan: &Plan) -> BTreeMap<usize, BTreeMap<String, f64>> {
    plan.design
        .runs
        .iter()
        .map(|r| {
            let x = &r.coded;
            let bowl =
                1.0 + (x[0] - 0.5).powi(2) + (x[1] - 0.2).powi(2) + 0.5 * (x[2] + 0.3).powi(2);
            let m = BTreeMap::from([("flat".to_string(), 12.5), ("bowl".to_string(), bowl)]);
            (r.std_order, m)
        })
        .collect()
}

fn two_goal_study(goals: &[(&str, Goal)]) -> StudySpec {
    let mut s = study();
    s.responses = vec!["flat".into(), "bowl".into(), "noisy".into()];
    s.goals = goals.iter().map(|(r, g)| GoalSpec::new(r, *g)).collect();
    s
}

#[test]
fn a_constant_response_is_reported_and_left_out_of_the_optimum() {
    let s = two_goal_study(&[("flat", Goal::Minimize), ("bowl", Goal::Minimize)]);
    let plan = study().plan().unwrap();
    let res = results(&plan);
    let opts = analysis_options(ModelSpec::Quadratic, None);
    let flat = analyze_response(&plan.design, &res, "flat", &opts);
    assert!(
        matches!(flat, ResponseAnalysis::Constant { value, runs: 15, .. } if value == 12.5),
        "{flat:?}"
    );
    let j = flat.to_json();
    assert_eq!(j["constant"], true);
    assert_eq!(j["value"], 12.5);
    assert!(j["reason"].as_str().unwrap().contains("no ANOVA"), "{j}");
    let bowl = analyze_response(&plan.design, &res, "bowl", &opts);
    assert_eq!(bowl.to_json()["constant"], false);
    assert!(bowl.fitted().is_some());

    let o = optimum(&s, &plan.design, &res);
    assert_eq!(o.skipped.len(), 1);
    assert_eq!(o.skipped[0].response, "flat");
    assert!(o.warnings[0].contains("`flat`"), "{:?}", o.warnings);
    assert!(o.reason.is_none());
    let opt = o.optimization.unwrap();
    assert_eq!(opt.goals.len(), 1);
    // the bowl's minimum (1 at coded (0.5, 0.2, -0.3)) lies below every observed
    // value, so the best solution reaches full desirability there
    let best = &opt.solutions[0];
    let low = opt.goals[0].low;
    assert!(best.desirability > 0.999, "{best:?}");
    assert!(best.responses[0].predicted <= low + 1e-9, "{best:?}");
}

#[test]
fn with_no_goal_left_the_optimum_says_why() {
    let s = two_goal_study(&[("flat", Goal::Maximize), ("noisy", Goal::Minimize)]);
    let plan = study().plan().unwrap();
    let res = results(&plan);
    let o = optimum(&s, &plan.design, &res);
    assert!(o.optimization.is_none());
    assert_eq!(o.skipped.len(), 2);
    // a response the results do not hold is not estimable, and says so
    assert!(
        o.skipped[1].reason.contains("no scalar `noisy`"),
        "{:?}",
        o.skipped
    );
    let why = o.reason.unwrap();
    assert!(why.contains("`flat`") && why.contains("`noisy`"), "{why}");
    let mut none = s.clone();
    none.goals.clear();
    assert!(optimum(&none, &plan.design, &res).reason.is_some());
}

#[test]
fn a_model_the_runs_cannot_support_is_not_estimable_and_keeps_the_others() {
    let plan = study().plan().unwrap();
    let res = results(&plan);
    let cubic = analysis_options(ModelSpec::Cubic, None);
    let an = analyze_response(&plan.design, &res, "bowl", &cubic);
    match &an {
        ResponseAnalysis::NotEstimable { reason, .. } => {
            assert!(reason.contains("cannot be fitted"), "{reason}")
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(an.to_json()["estimable"], false);
}

#[test]
fn a_factor_whose_levels_the_runs_cannot_tell_apart_is_named() {
    let mut s = two_goal_study(&[("noc", Goal::Minimize)]);
    s.responses = vec!["flat".into(), "noc".into()];
    let plan = study().plan().unwrap();
    let mut res = results(&plan);
    for r in &plan.design.runs {
        let x = &r.coded;
        // the third factor (preload) never reaches this response
        res.get_mut(&r.std_order)
            .unwrap()
            .insert("noc".into(), 2.0 + x[0] - (x[1] - 0.3).powi(2));
    }
    let found = indistinct_levels(&s, &plan.design, &res);
    assert_eq!(found.len(), 1, "{found:?}");
    assert_eq!(found[0].factor, "preload");
    assert_eq!(found[0].pairs, 4);
    assert_eq!(found[0].levels, vec![[10.0, 30.0]]);
    assert!(found[0].message.contains("`preload_overlap_um`"));
    let o = optimum(&s, &plan.design, &res);
    assert_eq!(o.indistinct_levels, found);
    assert!(o.warnings[0].starts_with("factor `preload`: the 4 pair(s)"));
    // a factor that does reach a response is not named
    s.responses.push("bowl".into());
    assert!(indistinct_levels(&s, &plan.design, &res).is_empty());
}
