//! The ribbed tape: the mesh follows `height_mm`, spheres on a lamella's flanks
//! touch the right flank, the crest gives one contact, and a query on the
//! paper-size tape at 0.5 mm resolution visits a bounded number of triangles.
//!
//! `cargo test --release --test geometry_ribbed -- --ignored write_design_stls`
//! writes the design corners' STL files that `scripts/render_ribs.py` renders.

use remora::dem::walls::mesh::{MeshContact, TriMesh};
use remora::dem::walls::ribbed::{height_mm, normal, ribbed_tape, RibProfile, RibSpec};
use remora::dem::Vec3;

const MM: f64 = 1e-3;

fn query(m: &TriMesh, c: Vec3, r: f64, reach: f64) -> Vec<MeshContact> {
    let mut out = Vec::new();
    m.contacts(c, r, reach, &mut out);
    out
}

/// The largest second derivative of the surface (1/mm), for the facet sag.
fn max_curvature(s: &RibSpec) -> f64 {
    let tau = std::f64::consts::TAU;
    let lam = 0.5 * s.strip_depth_mm * (tau * s.transverse_frequency / s.tape_mm[0]).powi(2);
    let pleat = 0.5 * s.rib_height_mm * (tau / s.pleat_width_mm).powi(2);
    lam + pleat
}

#[test]
fn mesh_follows_the_height_function_within_the_facet_sag() {
    for profile in [
        RibProfile::Sinusoidal,
        RibProfile::Triangular,
        RibProfile::Rectangular,
    ] {
        let spec = RibSpec {
            longitudinal_frequency: 3.0,
            strip_depth_mm: 18.0,
            transverse_frequency: 6.0,
            tape_mm: [60.0, 40.0],
            resolution_mm: 0.5,
            profile,
            ..RibSpec::default()
        };
        let m = ribbed_tape(&spec).unwrap();
        let res = spec.resolution_mm;
        // triangular and rectangular have kinks/steep ramps: bound by slope change instead
        let bound_mm = match profile {
            RibProfile::Sinusoidal => 0.5 * res * res * max_curvature(&spec),
            _ => res * 2.0 * (spec.strip_depth_mm / (spec.tape_mm[0] / 6.0) * 2.0 + 2.0),
        };
        let mut worst: f64 = 0.0;
        for i in 0..400 {
            let x = -29.0 + 58.0 * ((i as f64 * 0.618034) % 1.0);
            let y = -19.0 + 38.0 * ((i as f64 * 0.414214) % 1.0);
            let p = Vec3::new(x * MM, y * MM, height_mm(&spec, x, y) * MM);
            // a probe sphere of radius = bound centred on the true surface point
            let r = bound_mm * MM;
            let out = query(&m, p, r, 1e-12);
            assert!(!out.is_empty(), "{profile:?} at ({x}, {y})");
            let d = out
                .iter()
                .map(|c| r - c.delta)
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(d / MM);
        }
        assert!(worst <= bound_mm, "{profile:?}: {worst} mm > {bound_mm} mm");
    }
}

#[test]
fn sphere_below_the_crests_touches_the_correct_flank() {
    // C = 4 lamellae of 50 mm on x ∈ [−100, 100]: the first rises from the groove
    // at x = −100 to its crest at −75 and falls to the groove at −50.
    let spec = RibSpec {
        longitudinal_frequency: 0.0,
        strip_depth_mm: 14.0,
        transverse_frequency: 4.0,
        tape_mm: [200.0, 60.0],
        resolution_mm: 0.5,
        ..RibSpec::default()
    };
    let m = ribbed_tape(&spec).unwrap();
    let r = 0.8 * MM;
    let delta0 = 0.01 * MM;
    for (x, sign) in [(-87.5, -1.0), (-62.5, 1.0), (37.3, 1.0), (12.9, -1.0)] {
        let y = 3.3;
        let na = normal(&spec, x, y);
        assert!(na.x * sign > 0.5, "analytic flank normal at {x}: {na:?}");
        let p = Vec3::new(x * MM, y * MM, height_mm(&spec, x, y) * MM);
        let c = p + na * (r - delta0);
        assert!(c.z < spec.strip_depth_mm * MM, "below the crests");
        let out = query(&m, c, r, 0.0);
        assert!(!out.is_empty() && out.len() <= 2, "at {x}: {out:?}");
        for k in &out {
            assert!(k.n.x * sign > 0.5, "at {x}: wrong flank {k:?}");
            assert!(
                k.n.dot(na) > (2.0f64).to_radians().cos(),
                "at {x}: {k:?} vs {na:?}"
            );
        }
        let deepest = out.iter().map(|k| k.delta).fold(f64::MIN, f64::max);
        assert!((deepest - delta0).abs() < 0.002 * MM, "at {x}: {deepest}");
    }
    // in a groove the sphere sits on the bottom; on a crest it feels one contact
    let c = Vec3::new(-50.0 * MM, 3.3 * MM, r - delta0);
    let out = query(&m, c, r, 0.0);
    assert_eq!(out.len(), 1, "{out:?}");
    assert!(out[0].n.z > 0.999, "{out:?}");
    // sliding through a groove of the steepest corner: one contact throughout
    // (smooth folds); the exact polyhedron doubles up near some creases
    let steep = RibSpec {
        longitudinal_frequency: 0.0,
        strip_depth_mm: 18.0,
        transverse_frequency: 6.0,
        tape_mm: [200.0, 20.0],
        ..RibSpec::default()
    };
    let ms = ribbed_tape(&steep).unwrap();
    let exact = ms.clone().with_smooth_folds(0.0);
    let groove = -100.0 + 200.0 / 6.0; // between the first two lamellae
    let mut doubled = 0;
    for k in 0..500 {
        let x = groove - 2.0 + 4.0 * k as f64 / 500.0;
        let p = Vec3::new(x * MM, 1.1 * MM, height_mm(&steep, x, 1.1) * MM);
        let c = p + normal(&steep, x, 1.1) * (r - delta0);
        assert_eq!(query(&ms, c, r, 0.0).len(), 1, "at {x}");
        doubled += (query(&exact, c, r, 0.0).len() > 1) as usize;
    }
    assert!(doubled > 0);
    let top = spec.strip_depth_mm * MM;
    for x in [-75.0, -25.0, 25.1, 74.87] {
        let c = Vec3::new(x * MM, 3.3 * MM, top + r - delta0);
        let out = query(&m, c, r, 0.0);
        assert_eq!(out.len(), 1, "crest at {x}: {out:?}");
        assert!(out[0].n.z > 0.999);
    }
}

#[test]
fn query_on_the_paper_tape_at_half_millimetre_visits_few_triangles() {
    let spec = RibSpec {
        longitudinal_frequency: 3.0,
        strip_depth_mm: 18.0,
        transverse_frequency: 6.0,
        resolution_mm: 0.5,
        ..RibSpec::default()
    };
    let t0 = std::time::Instant::now();
    let m = ribbed_tape(&spec).unwrap();
    let build_s = t0.elapsed().as_secs_f64();
    assert_eq!(m.triangles().len(), 2 * 400 * 400);
    let r = 0.8 * MM;
    let reach = 0.1 * MM;
    let mut out = Vec::new();
    let (mut max_tris, mut sum_tris, mut n, mut contacts) = (0u32, 0u64, 0u64, 0usize);
    let t1 = std::time::Instant::now();
    for i in 0..20000 {
        let x = -99.0 + 198.0 * ((i as f64 * 0.618034) % 1.0);
        let y = -99.0 + 198.0 * ((i as f64 * 0.414214) % 1.0);
        let c = Vec3::new(x * MM, y * MM, (height_mm(&spec, x, y) + 0.75) * MM);
        out.clear();
        let st = m.contacts_with_stats(c, r, reach, &mut out);
        max_tris = max_tris.max(st.triangles);
        sum_tris += st.triangles as u64;
        n += 1;
        contacts += out.len();
    }
    let per_query_us = t1.elapsed().as_secs_f64() / n as f64 * 1e6;
    let mean = sum_tris as f64 / n as f64;
    // a coherent sweep (as a settling bed queries it): neighbouring points in turn
    let t2 = std::time::Instant::now();
    let mut k = 0;
    for i in 0..200 {
        for j in 0..100 {
            let (x, y) = (-50.0 + 0.5 * j as f64, -50.0 + 0.5 * i as f64);
            let c = Vec3::new(x * MM, y * MM, (height_mm(&spec, x, y) + 0.75) * MM);
            out.clear();
            m.contacts(c, r, reach, &mut out);
            k += out.len();
        }
    }
    let sweep_us = t2.elapsed().as_secs_f64() / 20000.0 * 1e6;
    assert!(k >= 20000);
    println!("coherent sweep: {sweep_us:.2} µs per query");
    println!(
        "tape: {} triangles, {:.0} MB, grid {:?}, built in {build_s:.2} s; per query {per_query_us:.2} µs, \
         triangles visited mean {mean:.1}, max {max_tris}; {contacts} contacts",
        m.triangles().len(),
        m.memory_bytes() as f64 / 1e6,
        m.grid_dims()
    );
    assert!(contacts >= n as usize, "every probe touches the tape");
    // a 1.8 mm query box over 0.5 mm facets on steep flanks: tens of triangles, not 320 000
    assert!(max_tris <= 400, "max {max_tris}");
    assert!(mean <= 150.0, "mean {mean}");
}

/// Writes the STL files of the 8 Table 2 corners and the centre (mm on file)
/// to `$REMORA_RIB_STL_DIR` (default `target/ribbed-stl`).
#[test]
#[ignore]
fn write_design_stls() {
    let dir = std::env::var("REMORA_RIB_STL_DIR")
        .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/target/ribbed-stl").into());
    std::fs::create_dir_all(&dir).unwrap();
    let mut points = Vec::new();
    for a in [1.0, 3.0] {
        for b in [10.0, 18.0] {
            for c in [2.0, 6.0] {
                points.push((a, b, c));
            }
        }
    }
    points.push((2.0, 14.0, 4.0));
    for (a, b, c) in points {
        let spec = RibSpec {
            longitudinal_frequency: a,
            strip_depth_mm: b,
            transverse_frequency: c,
            resolution_mm: 1.0,
            ..RibSpec::default()
        };
        let m = ribbed_tape(&spec).unwrap();
        let name = format!("ribs_A{a}_B{b}_C{c}.stl");
        std::fs::write(format!("{dir}/{name}"), m.to_stl_binary_scaled(1e3)).unwrap();
        println!("{dir}/{name}: {} triangles", m.triangles().len());
    }
}

/// The quick `rib_drop` simulates a window of the tape: every level of every
/// factor of the paper's study (Table 2) must change the surface inside it, or
/// two design points are the same simulation (a central 100 × 100 window held
/// only the central pleat for one and for three pleats).
#[test]
fn the_quick_window_sees_every_level_of_every_rib_factor() {
    use remora::dem::scenarios::rib_drop::RibDropSpec;
    let quick = RibDropSpec::default();
    let [l, w] = quick.window();
    let surface = |ribs: &RibSpec| -> Vec<f64> {
        let n = 400;
        let mut v = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                let x = -l / 2.0 + l * (i as f64 + 0.5) / n as f64;
                let y = -w / 2.0 + w * (j as f64 + 0.5) / n as f64;
                v.push(height_mm(ribs, x, y));
            }
        }
        v
    };
    let base = RibSpec {
        tape_mm: quick.tape_mm,
        ..quick.ribs.clone()
    };
    type Set = fn(&mut RibSpec, f64);
    let factors: [(&str, [f64; 3], Set); 3] = [
        ("longitudinal_frequency", [1.0, 2.0, 3.0], |r, v| {
            r.longitudinal_frequency = v
        }),
        ("strip_depth_mm", [10.0, 14.0, 18.0], |r, v| {
            r.strip_depth_mm = v
        }),
        ("transverse_frequency", [2.0, 4.0, 6.0], |r, v| {
            r.transverse_frequency = v
        }),
    ];
    for (name, levels, set) in factors {
        let maps: Vec<Vec<f64>> = levels
            .iter()
            .map(|&v| {
                let mut r = base.clone();
                set(&mut r, v);
                surface(&r)
            })
            .collect();
        for a in 0..3 {
            for b in a + 1..3 {
                let diff = maps[a]
                    .iter()
                    .zip(&maps[b])
                    .map(|(p, q)| (p - q).abs())
                    .fold(0.0, f64::max);
                assert!(
                    diff > 0.5,
                    "{name} = {} and {} give the same surface in the quick {l} x {w} mm window",
                    levels[a],
                    levels[b]
                );
            }
        }
    }
}
