//! The `remora design|fit|optimize|compare` CLI contract, run through the built binary.

use serde_json::Value;
use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

fn remora(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_remora"))
        .args(args)
        .output()
        .expect("run remora")
}

fn ok(args: &[&str]) -> String {
    let o = remora(args);
    assert!(
        o.status.success(),
        "remora {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

/// Runs a command that must fail; returns its one-line error.
fn fails(args: &[&str]) -> String {
    let o = remora(args);
    assert_eq!(o.status.code(), Some(1), "remora {args:?} should exit 1");
    let e = String::from_utf8(o.stderr).unwrap();
    let lines: Vec<&str> = e.lines().collect();
    assert_eq!(lines.len(), 1, "one line of error, got: {e}");
    assert!(lines[0].starts_with("error: "), "{e}");
    lines[0].to_string()
}

static N: AtomicUsize = AtomicUsize::new(0);

fn temp(name: &str, body: &str) -> String {
    let dir = std::env::temp_dir().join(format!("remora-doe-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(format!("{}-{name}", N.fetch_add(1, Ordering::SeqCst)));
    std::fs::write(&p, body).unwrap();
    p.to_string_lossy().into_owned()
}

fn ref_a() -> Value {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/refdata/rsm/ref_A_seed_table3.json");
    serde_json::from_str(
        &std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{} missing: {e}", p.display())),
    )
    .unwrap()
}

/// The paper's 17-run design (actual units) with ref_A's response.
fn paper_csv() -> String {
    let r = ref_a();
    let mut s = String::from("Longitudinal frequency,Strip depth,Transverse frequency,M\n");
    for (row, y) in r["design_actual_standard_order"]
        .as_array()
        .unwrap()
        .iter()
        .zip(r["response"]["values"].as_array().unwrap())
    {
        let v: Vec<String> = row
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.to_string())
            .collect();
        s.push_str(&format!("{},{}\n", v.join(","), y));
    }
    temp("paper.csv", &s)
}

const PAPER: [&str; 8] = [
    "--factor",
    "Longitudinal frequency=1:3",
    "--factor",
    "Strip depth[mm]=10:18",
    "--factor",
    "Transverse frequency=2:6",
    "--center",
    "5",
];

#[test]
fn doe_cli_design_bbd_csv_and_json() {
    let mut args = vec!["design", "bbd"];
    args.extend(PAPER);
    let csv = ok(&args);
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "Std,Run,Block,Longitudinal frequency,Strip depth,Transverse frequency"
    );
    assert_eq!(lines.len(), 18);
    assert_eq!(lines[1], "1,1,1,1,10,4");
    assert_eq!(lines[2], "2,2,1,3,10,4");
    assert_eq!(lines[17], "17,17,1,2,14,4");
    args.extend(["--format", "json"]);
    let d: Value = serde_json::from_str(&ok(&args)).unwrap();
    assert_eq!(d["runs"].as_array().unwrap().len(), 17);
    assert_eq!(d["factors"][1]["unit"], "mm");
    // Seeded randomisation is reproducible.
    let mut r = vec!["design", "bbd"];
    r.extend(PAPER);
    r.extend(["--seed", "11", "--format", "json"]);
    let a: Value = serde_json::from_str(&ok(&r)).unwrap();
    let b: Value = serde_json::from_str(&ok(&r)).unwrap();
    assert_eq!(a, b);
    assert_eq!(a["seed"], 11);
    let orders: Vec<u64> = a["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["run_order"].as_u64().unwrap())
        .collect();
    assert_ne!(orders, (1..=17).collect::<Vec<_>>());
}

#[test]
fn doe_cli_design_ccd_and_factorial() {
    let ccd = ok(&[
        "design", "ccd", "--factor", "A=0:1", "--factor", "B=0:1", "--center", "5",
    ]);
    assert_eq!(ccd.lines().count(), 1 + 4 + 4 + 5);
    let face = ok(&[
        "design", "ccd", "--alpha", "face", "--factor", "A=0:1", "--factor", "B=0:1", "--center",
        "1",
    ]);
    assert!(face.lines().skip(1).all(|l| l.split(',').skip(3).all(|v| {
        let x: f64 = v.parse().unwrap();
        (0.0..=1.0).contains(&x)
    })));
    let fac = ok(&[
        "design",
        "factorial",
        "--factor",
        "A=0:1",
        "--factor",
        "B=0:1",
    ]);
    assert_eq!(fac.lines().count(), 10);
    let e = fails(&["design", "bbd", "--factor", "A=0:1", "--factor", "B=0:1"]);
    assert!(e.contains("3 to 7 factors"), "{e}");
    let e = fails(&[
        "design", "bbd", "--factor", "A=1:0", "--factor", "B=0:1", "--factor", "C=0:1",
    ]);
    assert!(e.contains("'A'") && e.contains("below"), "{e}");
}

#[test]
fn doe_cli_fit_json_contract() {
    let data = paper_csv();
    let out = ok(&["fit", "--data", &data, "--response", "M", "--json"]);
    let v: Value = serde_json::from_str(&out).unwrap();
    let sources: Vec<&str> = v["anova"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["source"].as_str().unwrap())
        .collect();
    assert_eq!(
        sources,
        [
            "Model",
            "A",
            "B",
            "C",
            "AB",
            "AC",
            "BC",
            "A^2",
            "B^2",
            "C^2",
            "Residual",
            "Lack of Fit",
            "Pure Error",
            "Cor Total"
        ]
    );
    for row in v["anova"].as_array().unwrap() {
        for k in [
            "source",
            "sum_of_squares",
            "df",
            "mean_square",
            "f_value",
            "p_value",
        ] {
            assert!(row.get(k).is_some(), "anova row lacks {k}: {row}");
        }
    }
    let resid = &v["anova"][10];
    assert!(resid["f_value"].is_null() && resid["p_value"].is_null());
    assert!(v["anova"][13]["mean_square"].is_null());
    assert!((v["anova"][0]["f_value"].as_f64().unwrap() - 3.867475239207877).abs() < 1e-9);
    let coefs = v["coefficients"].as_array().unwrap();
    assert_eq!(coefs[0]["term"], "Intercept");
    assert!(coefs[0]["vif"].is_null());
    for k in [
        "term",
        "estimate",
        "std_error",
        "t_value",
        "p_value",
        "ci_low",
        "ci_high",
        "vif",
    ] {
        assert!(coefs[1].get(k).is_some(), "coefficient lacks {k}");
    }
    for k in [
        "std_dev",
        "mean",
        "cv_percent",
        "r_squared",
        "adj_r_squared",
        "pred_r_squared",
        "press",
        "adeq_precision",
    ] {
        assert!(v["fit_statistics"][k].is_number(), "fit_statistics.{k}");
    }
    let c = &v["canonical"];
    for k in [
        "stationary_point_coded",
        "stationary_point_actual",
        "predicted_at_stationary",
        "eigenvalues",
        "nature",
    ] {
        assert!(!c[k].is_null(), "canonical.{k}");
    }
    assert_eq!(c["nature"], "minimum");
    assert!((v["equation_coded"]["B^2"].as_f64().unwrap() - 0.41806852500000014).abs() < 1e-9);
    assert!((v["equation_actual"]["Intercept"].as_f64().unwrap() - 6.811130143750102).abs() < 1e-8);
    assert_eq!(v["fit_summary"]["suggested"], "Linear");
}

#[test]
fn doe_cli_fit_tables_reduce_model_range() {
    let data = paper_csv();
    let t = ok(&["fit", "--data", &data, "--response", "M", "--diagnostics"]);
    for s in [
        "ANOVA",
        "Model",
        "A-Longitudinal frequency",
        "Lack of Fit",
        "Pure Error",
        "Cor Total",
        "Adeq Precision",
        "Equation in actual units",
        "Canonical analysis",
        "Cook's D",
    ] {
        assert!(t.contains(s), "table lacks {s}:\n{t}");
    }
    let r: Value = serde_json::from_str(&ok(&[
        "fit",
        "--data",
        &data,
        "--response",
        "M",
        "--reduce",
        "0.1",
        "--json",
    ]))
    .unwrap();
    assert_eq!(
        r["terms"],
        serde_json::json!(["Intercept", "A", "B", "C", "B^2"])
    );
    let removed: Vec<&str> = r["reduction"]["steps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["removed"].as_str().unwrap())
        .collect();
    assert_eq!(removed, ["BC", "AC", "AB", "C^2", "A^2"]);
    assert!(
        (r["fit_statistics"]["adj_r_squared"].as_f64().unwrap() - 0.6647037529860635).abs() < 1e-9
    );
    let l: Value = serde_json::from_str(&ok(&[
        "fit",
        "--data",
        &data,
        "--response",
        "M",
        "--model",
        "linear",
        "--json",
    ]))
    .unwrap();
    assert_eq!(l["coefficients"].as_array().unwrap().len(), 4);
    assert!(l["canonical"].is_null());
    let u: Value = serde_json::from_str(&ok(&[
        "fit",
        "--data",
        &data,
        "--response",
        "M",
        "--terms",
        "A,B,C,B^2",
        "--json",
    ]))
    .unwrap();
    assert_eq!(u["terms"], r["terms"]);
    let e = fails(&["fit", "--data", &data, "--response", "M", "--terms", "A,AB"]);
    assert!(e.contains("AB") && e.contains("B"), "{e}");
    // --range: coding from 0..4 instead of 1..3 halves the A coefficient's coded scale.
    let g: Value = serde_json::from_str(&ok(&[
        "fit",
        "--data",
        &data,
        "--response",
        "M",
        "--model",
        "linear",
        "--range",
        "Longitudinal frequency=0:4",
        "--json",
    ]))
    .unwrap();
    let a1 = l["equation_coded"]["A"].as_f64().unwrap();
    let a2 = g["equation_coded"]["A"].as_f64().unwrap();
    assert!((a2 - 2.0 * a1).abs() < 1e-9);
    assert!(
        (l["equation_actual"]["A"].as_f64().unwrap() - g["equation_actual"]["A"].as_f64().unwrap())
            .abs()
            < 1e-9
    );
}

#[test]
fn doe_cli_fit_bad_input_says_what_and_where() {
    let data = paper_csv();
    let e = fails(&["fit", "--data", &data, "--response", "Yield"]);
    assert!(e.contains("column 'Yield' not found"), "{e}");
    let e = fails(&[
        "fit",
        "--data",
        &data,
        "--response",
        "M",
        "--factors",
        "Strip depth,Nope",
    ]);
    assert!(e.contains("'Nope'"), "{e}");
    let bad = temp("bad.csv", "A,B,y\n1,2,3\n2,x3,4\n3,1,5\n");
    let e = fails(&["fit", "--data", &bad, "--response", "y"]);
    assert!(
        e.contains("line 3") && e.contains("column 'B'") && e.contains("'x3'"),
        "{e}"
    );
    let few = temp(
        "few.csv",
        "A,B,y\n-1,-1,1\n1,-1,2\n-1,1,3\n1,1,4\n0,0,5\n0,0,5.5\n",
    );
    let e = fails(&["fit", "--data", &few, "--response", "y"]);
    assert!(
        e.contains("too few distinct points") && e.contains("6 terms") && e.contains("have 5"),
        "{e}"
    );
    let constant = temp("const.csv", "A,B,y\n1,5,1\n2,5,2\n3,5,3\n4,5,5\n");
    let e = fails(&[
        "fit",
        "--data",
        &constant,
        "--response",
        "y",
        "--model",
        "linear",
    ]);
    assert!(e.contains("factor 'B' is constant"), "{e}");
    let aliased = temp("alias.csv", "A,B,y\n1,1,1\n2,2,2\n3,3,3\n4,4,5\n5,5,4\n");
    let e = fails(&[
        "fit",
        "--data",
        &aliased,
        "--response",
        "y",
        "--model",
        "linear",
    ]);
    assert!(e.contains("rank deficient") && e.contains("B"), "{e}");
    let e = fails(&["fit", "--data", "/nonexistent/x.csv", "--response", "y"]);
    assert!(e.contains("/nonexistent/x.csv"), "{e}");
    let e = fails(&[
        "fit",
        "--data",
        &data,
        "--response",
        "M",
        "--model",
        "sextic",
    ]);
    assert!(e.contains("sextic"), "{e}");
    // a constant response has no fit: said, not fitted to rounding noise
    let flat = temp(
        "flat.csv",
        "A,B,y\n-1,-1,2.5\n1,-1,2.5\n-1,1,2.5\n1,1,2.5\n0,0,2.5\n0,0,2.5\n",
    );
    let e = fails(&[
        "fit",
        "--data",
        &flat,
        "--response",
        "y",
        "--model",
        "linear",
    ]);
    assert!(
        e.contains("response 'y' is constant") && e.contains("2.5"),
        "{e}"
    );
    // ragged rows, duplicate column names and overflowing values are refused
    let short = temp("short.csv", "A,B,y\n-1,-1,1\n1,-1\n-1,1,3\n1,1,4\n0,0,5\n");
    let e = fails(&["fit", "--data", &short, "--response", "y"]);
    assert!(e.contains("line 3") && e.contains("2 cells"), "{e}");
    let long = temp(
        "long.csv",
        "A,B,y\n-1,-1,1\n1,-1,2,9\n-1,1,3\n1,1,4\n0,0,5\n",
    );
    let e = fails(&["fit", "--data", &long, "--response", "y"]);
    assert!(e.contains("line 3") && e.contains("4 cells"), "{e}");
    let dup = temp("dup.csv", "A,A,y\n-1,-1,1\n1,-1,2\n-1,1,3\n1,1,4\n0,0,5\n");
    let e = fails(&["fit", "--data", &dup, "--response", "y"]);
    assert!(e.contains("column 'A' appears twice"), "{e}");
    let huge = temp(
        "huge.csv",
        "A,B,y\n-1,-1,1e300\n1,-1,2e300\n-1,1,3e300\n1,1,4e300\n0,0,5e300\n0,0,6e300\n",
    );
    let e = fails(&[
        "fit",
        "--data",
        &huge,
        "--response",
        "y",
        "--model",
        "linear",
    ]);
    assert!(e.contains("overflows"), "{e}");
}

#[test]
fn doe_cli_optimize_and_confirm() {
    let data = paper_csv();
    let v: Value = serde_json::from_str(&ok(&[
        "optimize",
        "--data",
        &data,
        "--goal",
        "M=minimize",
        "--json",
        "--confirm",
        "M=1.2:1.25",
    ]))
    .unwrap();
    let best = &v["solutions"][0];
    let r = ref_a();
    let want =
        &r["analysis_of_reconstructed_data"]["full_quadratic"]["optimum_in_cube"]["minimize"];
    assert!(
        (best["responses"][0]["predicted"].as_f64().unwrap() - want["predicted"].as_f64().unwrap())
            .abs()
            < 1e-7
    );
    assert!(
        (best["desirability"].as_f64().unwrap() - want["desirability"].as_f64().unwrap()).abs()
            < 1e-6
    );
    for i in 0..3 {
        assert!(
            (best["actual"][i].as_f64().unwrap() - want["x_actual"][i].as_f64().unwrap()).abs()
                < 1e-3
        );
    }
    let p = &best["responses"][0];
    assert!(p["pi_low"].as_f64().unwrap() < p["ci_low"].as_f64().unwrap());
    assert_eq!(v["confirmation"][0]["inside"], true);
    let t = ok(&[
        "optimize",
        "--data",
        &data,
        "--goal",
        "M=target,target=2,low=1,high=3",
        "--solutions",
        "2",
    ]);
    assert!(
        t.contains("Solution 1") && t.contains("desirability 1.0000"),
        "{t}"
    );
    let e = fails(&["optimize", "--data", &data, "--goal", "M=sideways"]);
    assert!(e.contains("sideways"), "{e}");
    let e = fails(&["optimize", "--data", &data, "--goal", "Q=maximize"]);
    assert!(e.contains("'Q'"), "{e}");
}

#[test]
fn doe_cli_compare() {
    let a = temp("a.csv", "strength\n10\n12\n9\n11\n14\n8\n");
    let b = temp("b.txt", "10.5\n11\n10.2\n10.8\n11.1\n10.4\n");
    let v: Value = serde_json::from_str(&ok(&["compare", "--a", &a, "--b", &b, "--json"])).unwrap();
    assert_eq!(v["a"]["n"], 6);
    let sa = v["a"]["std_dev"].as_f64().unwrap();
    let sb = v["b"]["std_dev"].as_f64().unwrap();
    assert!((v["sd_reduction_percent"].as_f64().unwrap() - 100.0 * (sa - sb) / sa).abs() < 1e-9);
    for k in ["f_test", "levene", "brown_forsythe", "welch_t"] {
        assert!(v[k]["p_value"].is_number(), "{k}");
    }
    let t = ok(&["compare", "--a", &a, "--b", &b]);
    assert!(t.contains("SD reduction") && t.contains("Brown-Forsythe") && t.contains("Welch"));
    let bad = temp("bad.txt", "1\n2\nthree\n");
    let e = fails(&["compare", "--a", &a, "--b", &bad]);
    assert!(e.contains("line 3") && e.contains("'three'"), "{e}");
}

#[test]
fn doe_cli_blocked_design_round_trip() {
    let d = ok(&[
        "design", "bbd", "--blocks", "--center", "3", "--factor", "A=0:10", "--factor", "B=0:20",
        "--factor", "C=0:30", "--factor", "D=0:40",
    ]);
    let mut lines = d.lines();
    let mut s = format!("{},y\n", lines.next().unwrap());
    for (i, l) in lines.enumerate() {
        let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        let y = v[3] / 10.0 + v[4] / 20.0 - v[5] / 30.0
            + (v[3] / 10.0).powi(2)
            + 3.0 * v[2]
            + 0.01 * ((i * 7 % 5) as f64);
        s.push_str(&format!("{l},{y}\n"));
    }
    let data = temp("blocked.csv", &s);
    let v: Value =
        serde_json::from_str(&ok(&["fit", "--data", &data, "--response", "y", "--json"])).unwrap();
    assert_eq!(v["anova"][0]["source"], "Block");
    assert_eq!(v["anova"][0]["df"], 2);
    assert_eq!(v["terms"][1], "A", "Std, Run and Block are not factors");
    assert_eq!(v["factors"].as_array().unwrap().len(), 4);
    let n: Value = serde_json::from_str(&ok(&[
        "fit",
        "--data",
        &data,
        "--response",
        "y",
        "--no-blocks",
        "--json",
    ]))
    .unwrap();
    assert_eq!(n["anova"][0]["source"], "Model");
    let t = ok(&["fit", "--data", &data, "--response", "y"]);
    assert!(t.contains("Block effects"), "{t}");
}
