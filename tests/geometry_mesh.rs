//! Mesh contacts against the analytic shapes they triangulate: a plane (also
//! with jittered, irregular triangles and a tilt), a finite plate, a cylinder
//! (inside: concave; outside: convex), and STL round trips with welding.

use remora::dem::walls::mesh::{cylinder_mesh, grid_plane, Feature, MeshContact, TriMesh};
use remora::dem::walls::ribbed::{height_mm, ribbed_tape, RibSpec};
use remora::dem::walls::shapes::rectangle::Rectangle;
use remora::dem::walls::stl::{read_stl, StlEncoding};
use remora::dem::Vec3;

/// The crate's seeded generator, uniform in [0, 1).
struct Uniform(remora::rng::Rng);
impl Uniform {
    fn new(seed: u64) -> Self {
        Uniform(remora::rng::Rng::from_state(seed))
    }
    fn next(&mut self) -> f64 {
        self.0.uniform()
    }
}

fn query(m: &TriMesh, c: Vec3, r: f64, reach: f64) -> Vec<MeshContact> {
    let mut out = Vec::new();
    m.contacts(c, r, reach, &mut out);
    out
}

/// A 1 m × 1 m plane of 10 × 10 squares with its interior vertices jittered
/// in-plane, so shared edges run at many angles.
fn jittered_plane() -> TriMesh {
    let g = grid_plane(0.0, 1.0, 0.0, 1.0, 0.0, 10, 10);
    let mut rng = Uniform::new(7);
    let v: Vec<Vec3> = g
        .vertices()
        .iter()
        .map(|&p| {
            let interior = p.x > 0.0 && p.x < 1.0 && p.y > 0.0 && p.y < 1.0;
            if interior {
                p + Vec3::new(rng.next() - 0.5, rng.next() - 0.5, 0.0) * 0.06
            } else {
                p
            }
        })
        .collect();
    TriMesh::new(v, g.triangles().to_vec()).unwrap()
}

/// Points over the plane: every vertex, every edge midpoint and a spread of others.
fn probe_points(m: &TriMesh) -> Vec<Vec3> {
    let mut pts: Vec<Vec3> = m.vertices().to_vec();
    for t in m.triangles() {
        for k in 0..3 {
            let (a, b) = (
                m.vertices()[t[k] as usize],
                m.vertices()[t[(k + 1) % 3] as usize],
            );
            pts.push((a + b) * 0.5);
            pts.push(a + (b - a) * 0.3);
        }
        let c = (m.vertices()[t[0] as usize]
            + m.vertices()[t[1] as usize]
            + m.vertices()[t[2] as usize])
            * (1.0 / 3.0);
        pts.push(c);
    }
    let mut rng = Uniform::new(11);
    for _ in 0..500 {
        pts.push(Vec3::new(rng.next(), rng.next(), 0.0));
    }
    pts
}

#[test]
fn mesh_plane_equals_analytic_plane_on_faces_edges_and_vertices() {
    let r = 0.05;
    let reach = 0.01;
    for (name, mesh) in [
        ("regular", grid_plane(0.0, 1.0, 0.0, 1.0, 0.0, 10, 10)),
        ("jittered", jittered_plane()),
    ] {
        let rot = remora::dem::walls::Mat3::axis_angle(Vec3::new(0.3, -1.0, 0.4).normalized(), 0.6);
        let t = Vec3::new(0.2, -0.1, 0.3);
        let tilted = mesh.transformed(&rot, t);
        let n_plane = rot.mul(Vec3::new(0.0, 0.0, 1.0));
        let pts = probe_points(&mesh);
        // keep away from the sheet's outer rim (real edges there)
        let inner: Vec<Vec3> = pts
            .into_iter()
            .filter(|p| {
                p.x > r + reach && p.x < 1.0 - r - reach && p.y > r + reach && p.y < 1.0 - r - reach
            })
            .collect();
        assert!(inner.len() > 1000);
        for &p in &inner {
            for &h in &[0.5 * r, 0.9 * r, r, r + 0.5 * reach, -0.7 * r] {
                let c = p + Vec3::new(0.0, 0.0, h);
                let out = query(&mesh, c, r, reach);
                assert_eq!(out.len(), 1, "{name}: at {c:?}: {out:?}");
                assert!(
                    (out[0].delta - (r - h.abs())).abs() < 1e-12,
                    "{name}: {out:?}"
                );
                assert!((out[0].n.z - h.signum()).abs() < 1e-9, "{name}: {out:?}");
                // one flat patch: a history key that does not change from facet to facet
                assert_eq!(out[0].patch, 0);
                // the same through a rotation and translation
                let cw = rot.mul(c) + t;
                let out = query(&tilted, cw, r, reach);
                assert_eq!(out.len(), 1, "{name} tilted: at {c:?}: {out:?}");
                assert!((out[0].delta - (r - h.abs())).abs() < 1e-12);
                assert!((out[0].n - n_plane * h.signum()).norm() < 1e-9);
            }
        }
    }
}

#[test]
fn mesh_plate_equals_analytic_plate_everywhere() {
    // the engine's own rectangle (walls::shapes) and its two triangles
    let plate = Rectangle::new(
        [0.01, 0.02, 0.0],
        [0.2, 0.1, 1.0],
        [1.0, 0.3, 0.0],
        [0.015, 0.01],
    )
    .unwrap();
    let (vertices, triangles) = plate.surface();
    let mesh = TriMesh::new(vertices, triangles).unwrap();
    let r = 0.002;
    let reach = 0.0005;
    let mut rng = Uniform::new(3);
    let (u, v) = (plate.u, plate.v);
    let mut kinds = [0usize; 3];
    for k in 0..20000 {
        let (a, b) = if k % 10 == 0 {
            // exactly on the diagonal shared by the two triangles
            let s = rng.next() * 2.0 - 1.0;
            (s * 0.015, s * 0.01)
        } else {
            (
                (rng.next() * 2.0 - 1.0) * 0.02,
                (rng.next() * 2.0 - 1.0) * 0.014,
            )
        };
        let h = (rng.next() * 2.0 - 1.0) * 0.003;
        let c = plate.center + u * a + v * b + plate.n * h;
        let want = plate.contact(c, r, reach);
        let got = query(&mesh, c, r, reach);
        match want {
            None => assert!(got.is_empty(), "{c:?}: {got:?}"),
            Some(w) => {
                assert_eq!(got.len(), 1, "{c:?}: {got:?} vs {w:?}");
                assert!((got[0].delta - w.delta).abs() < 1e-12);
                assert!((got[0].n - w.n).norm() < 1e-9);
                kinds[match got[0].feature {
                    Feature::Face(_) => 0,
                    Feature::Edge(..) => 1,
                    Feature::Vertex(_) => 2,
                }] += 1;
            }
        }
    }
    assert!(
        kinds.iter().all(|&k| k > 50),
        "faces, edges, corners: {kinds:?}"
    );
}

/// The analytic oracle of the triangulated beaker: a closed cylinder on the z
/// axis (bottom at z = 0), two-sided, every local minimum of the distance on
/// its wall and its bottom disc (a particle in the inside corner touches both).
/// Only what the test below samples: no rims.
struct ClosedCylinder {
    radius: f64,
    height: f64,
}

#[derive(Debug, Clone, Copy)]
struct Oracle {
    delta: f64,
    n: Vec3,
}

impl ClosedCylinder {
    fn contacts(&self, c: Vec3, r: f64, reach: f64, out: &mut Vec<Oracle>) {
        let radial = Vec3::new(c.x, c.y, 0.0);
        let rho = radial.norm();
        if (0.0..=self.height).contains(&c.z) && rho > 0.0 {
            let (dist, n) = if rho < self.radius {
                (self.radius - rho, radial * (-1.0 / rho))
            } else {
                (rho - self.radius, radial * (1.0 / rho))
            };
            if r - dist > -reach {
                out.push(Oracle { delta: r - dist, n });
            }
        }
        if rho <= self.radius && c.z != 0.0 && r - c.z.abs() > -reach {
            let n = Vec3::new(0.0, 0.0, c.z.signum());
            out.push(Oracle {
                delta: r - c.z.abs(),
                n,
            });
        }
    }
}

#[test]
fn triangulated_cylinder_matches_the_analytic_one_within_the_sag() {
    let (radius, height, segments) = (0.02, 0.04, 64);
    let cyl = ClosedCylinder { radius, height };
    let mesh = cylinder_mesh(radius, height, segments, true).unwrap();
    let sag = radius * (1.0 - (std::f64::consts::PI / segments as f64).cos());
    let max_angle = std::f64::consts::PI / segments as f64 + 1e-9;
    let r = 0.0008;
    let reach = 0.0002;
    let mut rng = Uniform::new(5);
    let mut a_out = Vec::new();
    let mut checked = 0;
    for k in 0..20000 {
        let phi = rng.next() * std::f64::consts::TAU;
        // inside (concave) and outside (convex), near the wall
        let rho = if k % 2 == 0 {
            radius - r + (rng.next() - 0.5) * 0.0006
        } else {
            radius + r + (rng.next() - 0.5) * 0.0006
        };
        let z = 0.002 + rng.next() * (height - 0.004);
        let c = Vec3::new(rho * phi.cos(), rho * phi.sin(), z);
        a_out.clear();
        cyl.contacts(c, r, reach, &mut a_out);
        let got = query(&mesh, c, r, reach + sag);
        if a_out.is_empty() {
            continue;
        }
        let want = a_out[0];
        assert!(!got.is_empty(), "{c:?}");
        let deepest = got
            .iter()
            .max_by(|a, b| a.delta.partial_cmp(&b.delta).unwrap())
            .unwrap();
        // inside, the facets (chords) are nearer the centre than the circle: δ grows by ≤ sag;
        // outside they are farther: δ shrinks by ≤ sag
        let d = deepest.delta - want.delta;
        if k % 2 == 0 {
            assert!(
                d > -1e-12 && d <= sag + 1e-12,
                "inside {c:?}: {d} vs sag {sag}"
            );
            // smooth folds: one wall contact, as on the analytic wall
            assert_eq!(got.len(), 1, "inside: {got:?}");
        } else {
            assert!(
                d < 1e-12 && d >= -sag - 1e-12,
                "outside {c:?}: {d} vs sag {sag}"
            );
            // convex: exactly one contact, even on the shared vertical edges
            assert_eq!(got.len(), 1, "outside {c:?}: {got:?}");
        }
        assert!(deepest.n.dot(want.n) >= max_angle.cos() - 1e-12);
        checked += 1;
    }
    assert!(checked > 15000);
    // the bottom disc and the inside corner
    let c = Vec3::new(0.005, -0.003, 0.0007);
    a_out.clear();
    cyl.contacts(c, r, 0.0, &mut a_out);
    let got = query(&mesh, c, r, 0.0);
    assert_eq!((a_out.len(), got.len()), (1, 1));
    assert!((got[0].delta - a_out[0].delta).abs() < 1e-12);
    // mid-facet, and on a vertical edge of the polygon (the facets either side
    // merge as a smooth fold; the bottom's 90° corner does not)
    for phi in [std::f64::consts::PI / segments as f64, 0.0] {
        let c = Vec3::new(
            (radius - 0.0007) * phi.cos(),
            (radius - 0.0007) * phi.sin(),
            0.0007,
        );
        a_out.clear();
        cyl.contacts(c, r, 0.0, &mut a_out);
        let got = query(&mesh, c, r, 0.0);
        assert_eq!((a_out.len(), got.len()), (2, 2), "{got:?}");
    }
    // the exact polyhedron (smooth folds off) has both facets on the edge
    let exact = mesh.clone().with_smooth_folds(0.0);
    let c = Vec3::new(radius - 0.0007, 0.0, 0.0007);
    assert_eq!(query(&exact, c, r, 0.0).len(), 3);
}

#[test]
fn stl_round_trips_binary_and_ascii_with_welding() {
    let spec = RibSpec {
        tape_mm: [40.0, 30.0],
        resolution_mm: 1.0,
        ..RibSpec::default()
    };
    let m = ribbed_tape(&spec).unwrap();
    let bin = m.to_stl_binary();
    assert_eq!(bin.len(), 84 + 50 * m.triangles().len());
    assert_eq!(read_stl(&bin, 1.0).unwrap().encoding, StlEncoding::Binary);
    let ascii = m.to_stl_ascii("ribbed tape");
    assert!(ascii.starts_with("solid ribbed_tape"));
    assert_eq!(
        read_stl(ascii.as_bytes(), 1.0).unwrap().encoding,
        StlEncoding::Ascii
    );
    // millimetres on file, metres in the mesh
    let ascii_mm = m.to_stl_ascii_scaled("tape_mm", 1e3);
    for (what, back, tol) in [
        ("binary", TriMesh::from_stl(&bin, 1.0).unwrap(), 1e-8),
        (
            "ascii",
            TriMesh::from_stl(ascii.as_bytes(), 1.0).unwrap(),
            1e-15,
        ),
        (
            "ascii mm",
            TriMesh::from_stl(ascii_mm.as_bytes(), 1e-3).unwrap(),
            1e-15,
        ),
    ] {
        // welded: the soup of 3 × triangles corners is back to the shared vertices
        assert_eq!(back.vertices().len(), m.vertices().len(), "{what}");
        assert_eq!(back.triangles().len(), m.triangles().len(), "{what}");
        assert_eq!(back.edge_count(), m.edge_count(), "{what}");
        assert_eq!(
            back.boundary_edge_count(),
            m.boundary_edge_count(),
            "{what}"
        );
        for (t0, t1) in m.triangles().iter().zip(back.triangles()) {
            for k in 0..3 {
                let d = m.vertices()[t0[k] as usize] - back.vertices()[t1[k] as usize];
                assert!(d.norm() < tol, "{what}: {d:?}");
            }
        }
        assert!((back.area() - m.area()).abs() < 1e-6 * m.area(), "{what}");
        // and it still gives one contact across shared edges
        for &(x, y) in &[(0.001, 0.0), (0.002, 0.003), (-0.005, 0.0105)] {
            let c = Vec3::new(x, y, height_mm(&spec, x * 1e3, y * 1e3) * 1e-3 + 0.0007);
            let (mut a, mut b) = (Vec::new(), Vec::new());
            m.contacts(c, 0.0008, 0.0, &mut a);
            back.contacts(c, 0.0008, 0.0, &mut b);
            assert_eq!(a.len(), b.len(), "{what}");
            assert!(!a.is_empty());
        }
    }
}
