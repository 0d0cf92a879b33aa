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

fn rib_study(comparison: Option<Value>) -> StudySpec {
    let mut v: Value =
        serde_json::from_str(include_str!("../../examples/remora-bbd.json")).unwrap();
    if let Some(c) = comparison {
        v["comparison"] = c;
    }
    serde_json::from_value(v).unwrap()
}

#[test]
fn the_comparison_defaults_to_five_replicates_against_the_flat_tape_of_a_rib_drop() {
    let s = rib_study(None);
    let plan = s.comparison_plan().unwrap().unwrap();
    assert_eq!(plan.replicates, 5);
    assert_eq!(plan.level, COMPARISON_LEVEL);
    assert_eq!(plan.baseline.name, "flat tape (no ribs)");
    // the baseline is the optimum's tape with neither pleats nor lamellae
    let at = [3.0, 10.0, 6.0];
    let (_, opt) = s.arm_scenario(&plan, &at, Arm::Optimum, 0).unwrap();
    let (_, base) = s.arm_scenario(&plan, &at, Arm::Baseline, 0).unwrap();
    let (ScenarioSpec::RibDrop(o), ScenarioSpec::RibDrop(b)) = (&opt, &base) else {
        panic!()
    };
    assert_eq!(
        (
            o.ribs.longitudinal_frequency,
            o.ribs.strip_depth_mm,
            o.ribs.transverse_frequency
        ),
        (3.0, 10.0, 6.0)
    );
    assert_eq!(
        (b.ribs.longitudinal_frequency, b.ribs.transverse_frequency),
        (0.0, 0.0)
    );
    assert_eq!(b.ribs.max_height_mm(), 0.0, "the baseline tape is flat");
    // every replicate of either arm has a seed of its own, none a design run's,
    // drawn even when the design runs keep the template's seed
    let mut seeds: Vec<u64> = s
        .plan()
        .unwrap()
        .points
        .iter()
        .map(|p| p.scenario["seed"].as_u64().unwrap())
        .collect();
    for arm in [Arm::Optimum, Arm::Baseline] {
        for k in 0..5 {
            let (v, _) = s.arm_scenario(&plan, &at, arm, k).unwrap();
            seeds.push(v["seed"].as_u64().unwrap());
        }
    }
    let n = seeds.len();
    seeds.sort_unstable();
    seeds.dedup();
    assert_eq!(seeds.len(), n);
    let mut fixed = s.clone();
    fixed.design.replicate_seeds = false;
    let (a, _) = fixed.arm_scenario(&plan, &at, Arm::Optimum, 0).unwrap();
    let (b, _) = fixed.arm_scenario(&plan, &at, Arm::Optimum, 1).unwrap();
    assert_ne!(a["seed"], b["seed"]);
}

#[test]
fn a_comparison_the_study_cannot_run_is_refused_naming_the_field_or_skipped_with_a_reason() {
    // a pull-off has no default baseline: skipped unless asked for, then refused
    let why = study().comparison_plan().unwrap().unwrap_err();
    assert!(why.contains("no default baseline"), "{why}");
    let mut s = study();
    s.comparison = Some(serde_json::from_str(r#"{"replicates": 3}"#).unwrap());
    assert_eq!(s.plan().unwrap_err().path, "comparison.baseline");
    // a named baseline makes it run
    s.comparison = Some(
        serde_json::from_str(
            r#"{"baseline": {"name": "no preload", "set": {"preload_overlap_um": 5}}}"#,
        )
        .unwrap(),
    );
    assert_eq!(
        s.comparison_plan().unwrap().unwrap().baseline.name,
        "no preload"
    );
    for (c, field) in [
        (r#"{"replicates": 1}"#, "comparison.replicates"),
        (r#"{"replicates": 101}"#, "comparison.replicates"),
        (r#"{"level": 1.0}"#, "comparison.level"),
        (r#"{"baseline": {"set": {}}}"#, "comparison.baseline.set"),
        (
            r#"{"baseline": {"set": {"seed": 3}}}"#,
            "comparison.baseline.set.seed",
        ),
        (
            r#"{"baseline": {"set": {"ribs..x": 3}}}"#,
            "comparison.baseline.set.ribs..x",
        ),
        (
            r#"{"baseline": {"set": {"speed_m_s": 50}}}"#,
            "comparison.baseline.set.speed_m_s",
        ),
    ] {
        let mut s = study();
        s.comparison = Some(serde_json::from_str(c).unwrap());
        assert_eq!(s.plan().unwrap_err().path, field, "{c}");
    }
    // off is off, goals or not
    let off = rib_study(Some(serde_json::json!({"replicates": 0})));
    assert!(off.comparison_plan().unwrap().is_err());
    let mut no_goals = rib_study(None);
    no_goals.goals.clear();
    assert!(no_goals
        .comparison_plan()
        .unwrap()
        .unwrap_err()
        .contains("no goals"));
}

#[test]
fn compare_arms_signs_the_improvement_by_the_goal() {
    let s = rib_study(None);
    let runs = |cv: &[f64], kept: &[f64]| -> Vec<BTreeMap<String, f64>> {
        cv.iter()
            .zip(kept)
            .map(|(&c, &m)| {
                BTreeMap::from([
                    ("thickness_cv".to_string(), c),
                    ("residual_mass_g".to_string(), m),
                    ("dropped_mass_g".to_string(), 0.0),
                ])
            })
            .collect()
    };
    let base = runs(&[0.50, 0.55, 0.45], &[10.0, 11.0, 9.0]);
    let opt = runs(&[0.30, 0.33, 0.27], &[12.0, 12.5, 11.5]);
    let r = compare_arms(&s, 0.95, &base, &opt);
    // thickness CV is minimised: 0.5 -> 0.3 is a 40 % improvement
    let cv = &r["thickness_cv"];
    assert!(
        (cv["improvement_percent"].as_f64().unwrap() - 40.0).abs() < 1e-9,
        "{cv}"
    );
    let ci = cv["improvement_ci"].as_array().unwrap();
    assert!(ci[0].as_f64().unwrap() < 40.0 && 40.0 < ci[1].as_f64().unwrap());
    assert_eq!(cv["significant"], true);
    // residual mass is maximised: 10 -> 12 is +20 %
    let m = &r["residual_mass_g"];
    assert!(
        (m["improvement_percent"].as_f64().unwrap() - 20.0).abs() < 1e-9,
        "{m}"
    );
    // no spread in either arm: said so, no statistics
    let d = &r["dropped_mass_g"];
    assert!(d["reason"].as_str().unwrap().contains("same value"), "{d}");
    assert!(d.get("comparison").is_none());
}

#[test]
fn a_factor_may_vary_a_material_parameter_by_name() {
    // the paper's screening designs vary γ and μ: `pair.` and `material.` names
    let s: StudySpec = parse_json(
        br#"{"name":"screen","factors":[
              {"name":"gamma","unit":"J/m2","low":2.0,"high":6.0,"parameter":"pair.polymer/polymer.jkr_surface_energy_j_m2"},
              {"name":"mu","unit":"-","low":0.5,"high":0.9,"parameter":"pair.galvanized_steel/polymer.static_friction"},
              {"name":"G","unit":"Pa","low":1.0e6,"high":3.0e6,"parameter":"material.polymer.shear_modulus_pa"}],
              "design":{"type":"bbd","center_points":1},
              "scenario":{"kind":"drip_droop"},
              "responses":["residual_mass_g"]}"#,
    )
    .unwrap();
    let plan = s.plan().unwrap();
    for p in &plan.points {
        let ScenarioSpec::DripDroop(d) = &p.spec else {
            panic!()
        };
        let set = d.material_set.resolve(None).unwrap();
        let pp = set.interaction("polymer", "polymer").unwrap();
        assert_eq!(pp.jkr_surface_energy_j_m2, p.factors["gamma"]);
        let ps = set.interaction("polymer", "galvanized_steel").unwrap();
        assert_eq!(ps.static_friction, p.factors["mu"]);
        assert_eq!(
            set.material("polymer").unwrap().shear_modulus_pa,
            p.factors["G"]
        );
    }
    // a pair the set lacks names the factor and the pairs there are
    let bad: StudySpec = parse_json(
        br#"{"name":"screen","factors":[
              {"name":"gamma","low":2.0,"high":6.0,"parameter":"pair.polymer/glass.jkr_surface_energy_j_m2"},
              {"name":"b","low":10,"high":20,"parameter":"tilt_deg"}],
              "design":{"type":"factorial"},
              "scenario":{"kind":"drip_droop"},
              "responses":["residual_mass_g"]}"#,
    )
    .unwrap();
    let e = bad.plan().unwrap_err();
    assert_eq!(e.path, "factors[0].parameter", "{e}");
    assert!(e.reason.contains("polymer/galvanized_steel"), "{e}");
}
