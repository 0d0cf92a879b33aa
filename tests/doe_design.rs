//! Designs against `../shared/refdata/rsm/designs_bbd.json` (pyDOE3, Stat-Ease's
//! dexpy, R rsm) and structural checks for the other designs.

use remora::doe::design::{box_behnken, central_composite, three_level_factorial, CcdVariant};
use remora::doe::Factor;
use serde_json::Value;

fn refs() -> Value {
    let p = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/refdata/rsm/designs_bbd.json");
    let t = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{} missing: {e}", p.display()));
    serde_json::from_str(&t).unwrap()
}

fn factors(k: usize) -> Vec<Factor> {
    (0..k)
        .map(|i| Factor::new(&format!("X{i}"), "", 0.0, 10.0 * (i + 1) as f64).unwrap())
        .collect()
}

fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect()
}

#[test]
fn doe_bbd3_matches_design_expert_standard_order() {
    let r = refs();
    let d = box_behnken(&factors(3), 5, false).unwrap();
    assert_eq!(
        d.coded_matrix(),
        matrix(&r["dexpy"]["build_box_behnken(3, center_points=5)"])
    );
    assert_eq!(
        d.coded_matrix(),
        matrix(&r["R_rsm_transcribed"]["bbd(3, n0=5, randomize=FALSE)"])
    );
    // pyDOE3 lists the same runs in another order.
    let mut a = d.coded_matrix();
    let mut b = matrix(&r["pyDOE3"]["bbdesign(3, center=5)"]);
    a.sort_by(|x, y| x.partial_cmp(y).unwrap());
    b.sort_by(|x, y| x.partial_cmp(y).unwrap());
    assert_eq!(a, b);
    // Actual units: the paper's Table 2 levels.
    let f = vec![
        Factor::parse("Longitudinal frequency=1:3").unwrap(),
        Factor::parse("Strip depth[mm]=10:18").unwrap(),
        Factor::parse("Transverse frequency=2:6").unwrap(),
    ];
    let d = box_behnken(&f, 5, false).unwrap();
    assert_eq!(d.runs.len(), 17);
    assert_eq!(d.runs[0].actual, vec![1.0, 10.0, 4.0]);
    assert_eq!(d.runs[16].actual, vec![2.0, 14.0, 4.0]);
    assert_eq!(d.factors[1].unit, "mm");
}

#[test]
fn doe_bbd4_matches_dexpy_and_r_blocks() {
    let r = refs();
    let d = box_behnken(&factors(4), 3, false).unwrap();
    assert_eq!(
        d.coded_matrix(),
        matrix(&r["dexpy"]["build_box_behnken(4, center_points=3)"])
    );
    assert_eq!(
        d.coded_matrix(),
        matrix(&r["R_rsm_transcribed"]["bbd(4, n0=3, block=FALSE, randomize=FALSE)"])
    );
    let blocked = &r["R_rsm_transcribed"]["bbd(4, n0=1, randomize=FALSE) [blocked, default]"];
    let d = box_behnken(&factors(4), 3, true).unwrap();
    assert_eq!(d.blocks, 3);
    assert_eq!(d.coded_matrix(), matrix(&blocked["runs"]));
    let want: Vec<usize> = blocked["block"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b.as_u64().unwrap() as usize)
        .collect();
    assert_eq!(d.runs.iter().map(|r| r.block).collect::<Vec<_>>(), want);
}

#[test]
fn doe_bbd_5_to_7_structure() {
    for (k, runs) in [(5, 40), (6, 48), (7, 56)] {
        let d = box_behnken(&factors(k), 6, false).unwrap();
        assert_eq!(d.runs.len(), runs + 6, "{k} factors");
        for j in 0..k {
            let plus = d.runs.iter().filter(|r| r.coded[j] == 1.0).count();
            let minus = d.runs.iter().filter(|r| r.coded[j] == -1.0).count();
            assert_eq!(plus, minus, "{k} factors, column {j} balanced");
            assert!(plus > 0);
        }
        // Every pair of factors varies together somewhere (full quadratic estimable).
        for i in 0..k {
            for j in i + 1..k {
                assert!(
                    d.runs
                        .iter()
                        .any(|r| r.coded[i] != 0.0 && r.coded[j] != 0.0),
                    "{k}: pair {i}{j}"
                );
            }
        }
        let b = box_behnken(&factors(k), 6, true).unwrap();
        assert_eq!(b.blocks, 2);
        let n1 = b.runs.iter().filter(|r| r.block == 1).count();
        assert_eq!(n1 * 2, b.runs.len(), "{k}: equal blocks");
    }
    assert!(
        box_behnken(&factors(3), 5, true).is_err(),
        "no orthogonal blocking for 3 factors"
    );
    assert!(box_behnken(&factors(8), 5, false).is_err());
    assert!(box_behnken(&factors(2), 5, false).is_err());
}

#[test]
fn doe_ccd_and_factorial() {
    let d = central_composite(&factors(3), CcdVariant::Circumscribed, None, 6, false).unwrap();
    assert_eq!(d.runs.len(), 8 + 6 + 6);
    let alpha = 8f64.powf(0.25);
    assert!((d.runs[8].coded[0] + alpha).abs() < 1e-12);
    assert!((d.runs[9].coded[0] - alpha).abs() < 1e-12);
    let f = central_composite(&factors(3), CcdVariant::FaceCentred, None, 6, false).unwrap();
    assert!(f
        .runs
        .iter()
        .all(|r| r.coded.iter().all(|v| v.abs() <= 1.0)));
    let i = central_composite(&factors(2), CcdVariant::Inscribed, None, 5, false).unwrap();
    assert!((i.runs[0].coded[0] + 1.0 / 2f64.sqrt()).abs() < 1e-12);
    assert!(i
        .runs
        .iter()
        .all(|r| r.coded.iter().all(|v| v.abs() <= 1.0 + 1e-12)));
    let g = three_level_factorial(&factors(3), 2).unwrap();
    assert_eq!(g.runs.len(), 29);
    assert_eq!(g.runs[0].coded, vec![-1.0, -1.0, -1.0]);
    assert_eq!(g.runs[1].coded, vec![0.0, -1.0, -1.0]);
}

#[test]
fn doe_randomized_run_order_is_seeded() {
    let mut a = box_behnken(&factors(3), 5, false).unwrap();
    let mut b = a.clone();
    a.randomize(42);
    b.randomize(42);
    assert_eq!(a, b);
    let mut order: Vec<usize> = a.runs.iter().map(|r| r.run_order).collect();
    assert_ne!(order, (1..=17).collect::<Vec<_>>());
    order.sort();
    assert_eq!(order, (1..=17).collect::<Vec<_>>());
    let mut c = box_behnken(&factors(3), 5, false).unwrap();
    c.randomize(43);
    assert_ne!(a.runs, c.runs);
    // Blocked: randomised within blocks.
    let mut d = box_behnken(&factors(4), 3, true).unwrap();
    d.randomize(7);
    for r in &d.runs {
        assert_eq!((r.run_order - 1) / 9 + 1, r.block);
    }
}

/// Blocks are orthogonal to every column of the full quadratic model (centre points
/// shared out evenly), so block effects do not bias the coefficients.
#[test]
fn doe_bbd_blocks_are_orthogonal_to_the_quadratic_model() {
    use remora::doe::ModelSpec;
    for (k, center) in [(4, 3), (5, 6), (6, 6), (7, 6)] {
        let d = box_behnken(&factors(k), center, true).unwrap();
        let terms = ModelSpec::Quadratic.terms(k).unwrap();
        let n = d.runs.len() as f64;
        for b in 1..=d.blocks {
            let ind: Vec<f64> = d
                .runs
                .iter()
                .map(|r| f64::from(u8::from(r.block == b)))
                .collect();
            let mi = ind.iter().sum::<f64>() / n;
            for t in &terms[1..] {
                let col: Vec<f64> = d.runs.iter().map(|r| t.eval(&r.coded)).collect();
                let mc = col.iter().sum::<f64>() / n;
                let dot: f64 = ind.iter().zip(&col).map(|(a, c)| (a - mi) * (c - mc)).sum();
                assert!(
                    dot.abs() < 1e-9,
                    "{k} factors, block {b} not orthogonal to {}",
                    t.name()
                );
            }
        }
    }
}
