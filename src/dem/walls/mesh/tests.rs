//! Tests of the triangle mesh: its topology, the grid, the contact query and welding.

use super::query::closest_on_tri;
use super::*;

fn one(m: &TriMesh, c: Vec3, r: f64) -> Vec<MeshContact> {
    let mut out = Vec::new();
    m.contacts(c, r, 0.0, &mut out);
    out
}

#[test]
fn closest_point_regions() {
    let t = Tri {
        a: Vec3::new(0.0, 0.0, 0.0),
        b: Vec3::new(1.0, 0.0, 0.0),
        c: Vec3::new(0.0, 1.0, 0.0),
        n: Vec3::new(0.0, 0.0, 1.0),
    };
    assert_eq!(closest_on_tri(&t, Vec3::new(0.2, 0.2, 1.0)).region, 6);
    assert_eq!(closest_on_tri(&t, Vec3::new(-1.0, -1.0, 0.0)).region, 0);
    assert_eq!(closest_on_tri(&t, Vec3::new(2.0, -0.1, 0.0)).region, 1);
    assert_eq!(closest_on_tri(&t, Vec3::new(-0.1, 2.0, 0.0)).region, 2);
    assert_eq!(closest_on_tri(&t, Vec3::new(0.5, -1.0, 0.0)).region, 3);
    assert_eq!(closest_on_tri(&t, Vec3::new(1.0, 1.0, 0.3)).region, 4);
    assert_eq!(closest_on_tri(&t, Vec3::new(-1.0, 0.5, 0.0)).region, 5);
    let c = closest_on_tri(&t, Vec3::new(1.0, 1.0, 0.0));
    assert!((c.p - Vec3::new(0.5, 0.5, 0.0)).norm() < 1e-15);
}

#[test]
fn flat_grid_gives_one_contact_on_edges_and_vertices() {
    let m = grid_plane(0.0, 4.0, 0.0, 4.0, 0.0, 4, 4);
    for &(x, y) in &[
        (1.0, 1.0),
        (1.5, 1.0),
        (1.0, 1.5),
        (1.5, 1.5),
        (1.3, 1.7),
        (2.0, 2.0),
    ] {
        let out = one(&m, Vec3::new(x, y, 0.4), 0.5);
        assert_eq!(out.len(), 1, "at ({x}, {y}): {out:?}");
        assert!((out[0].delta - 0.1).abs() < 1e-12);
        assert!((out[0].n - Vec3::new(0.0, 0.0, 1.0)).norm() < 1e-12);
    }
    // below the sheet: the normal points down
    let out = one(&m, Vec3::new(1.0, 2.0, -0.3), 0.5);
    assert_eq!(out.len(), 1);
    assert!((out[0].n.z + 1.0).abs() < 1e-12);
}

#[test]
fn convex_ridge_gives_one_edge_contact_and_concave_valley_two_faces() {
    // roof: z = 1 - |x|
    let roof = height_field(-2.0, 2.0, -1.0, 1.0, 2, 1, |x, _| 1.0 - x.abs());
    let out = one(&roof, Vec3::new(0.0, 0.0, 1.4), 0.5);
    assert_eq!(out.len(), 1, "{out:?}");
    assert!(matches!(out[0].feature, Feature::Edge(..)));
    assert!((out[0].delta - 0.1).abs() < 1e-12);
    // valley: z = |x|, a sphere in the V touches both faces
    let v = height_field(-2.0, 2.0, -1.0, 1.0, 2, 1, |x, _| x.abs());
    let r = 0.5;
    let h = r * 2f64.sqrt() - 0.05; // centre height on the axis
    let out = one(&v, Vec3::new(0.0, 0.0, h), r);
    assert_eq!(out.len(), 2, "{out:?}");
    assert!(out.iter().all(|c| matches!(c.feature, Feature::Face(_))));
    // off-axis in the V: the edge is never a contact
    let out = one(&v, Vec3::new(0.3, 0.0, 0.5), r);
    assert!(out.iter().all(|c| matches!(c.feature, Feature::Face(_))));
}

#[test]
fn smooth_folds_give_one_contact_in_a_gentle_groove_and_two_in_a_v() {
    // a concave trough z = x²/2 (curvature κ = 1) faceted every 0.1 (folds of 0.1 rad)
    let trough = height_field(-1.0, 1.0, -0.5, 0.5, 20, 10, |x, _| 0.5 * x * x);
    let smooth = trough.clone().with_smooth_folds(10.0);
    assert!((smooth.smooth_fold_deg() - 10.0).abs() < 1e-9);
    let r = 0.2;
    let (mut doubled, mut n) = (0, 0);
    for k in 0..400 {
        let x = -0.3 + 0.6 * k as f64 / 400.0;
        let c = Vec3::new(x, 0.013, 0.5 * x * x + r - 0.002);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        trough.contacts(c, r, 0.0, &mut a);
        smooth.contacts(c, r, 0.0, &mut b);
        assert_eq!(b.len(), 1, "{x}: {b:?}");
        let deepest = a.iter().map(|c| c.delta).fold(f64::MIN, f64::max);
        assert_eq!(b[0].delta, deepest);
        doubled += (a.len() > 1) as usize;
        n += 1;
    }
    // polyhedral contact doubles up in a band r·fold wide at each crease:
    // about r κ = 20 % of the positions here
    assert!(doubled * 10 > n, "{doubled} of {n}");
    // a 90° V keeps both faces
    let v = height_field(-2.0, 2.0, -1.0, 1.0, 2, 1, |x, _| x.abs()).with_smooth_folds(10.0);
    let out = one(&v, Vec3::new(0.0, 0.0, 0.5 * 2f64.sqrt() - 0.05), 0.5);
    assert_eq!(out.len(), 2);
}

#[test]
fn flat_patches_group_coplanar_triangles() {
    assert_eq!(grid_plane(0.0, 1.0, 0.0, 1.0, 0.0, 5, 5).patch_count(), 1);
    let roof = height_field(-2.0, 2.0, -1.0, 1.0, 2, 3, |x, _| 1.0 - x.abs());
    assert_eq!(roof.patch_count(), 2);
    let bumpy = height_field(-1.0, 1.0, -1.0, 1.0, 4, 4, |x, y| {
        (x * 3.0).sin() * (y * 2.0).cos() + x * y * y
    });
    assert!(bumpy.patch_count() > 20);
}

#[test]
fn boundary_edges_and_corners_are_contacts() {
    let m = grid_plane(0.0, 1.0, 0.0, 1.0, 0.0, 1, 1);
    assert_eq!(m.boundary_edge_count(), 4);
    let out = one(&m, Vec3::new(1.3, 0.5, 0.0), 0.5);
    assert_eq!(out.len(), 1);
    assert!(matches!(out[0].feature, Feature::Edge(..)));
    assert!((out[0].n - Vec3::new(1.0, 0.0, 0.0)).norm() < 1e-12);
    let out = one(&m, Vec3::new(1.2, 1.2, 0.1), 0.5);
    assert_eq!(out.len(), 1);
    assert!(matches!(out[0].feature, Feature::Vertex(_)));
}

#[test]
fn posed_query_matches_transformed_mesh() {
    let m = height_field(-1.0, 1.0, -1.0, 1.0, 6, 6, |x, y| 0.1 * (x * 3.0).sin() * y);
    let r = Mat3::axis_angle(Vec3::new(1.0, 0.3, 0.2).normalized(), 0.7);
    let t = Vec3::new(0.3, -0.2, 0.5);
    let moved = m.transformed(&r, t);
    for k in 0..50 {
        let f = k as f64 / 50.0;
        let c = r.mul(Vec3::new(-0.9 + 1.8 * f, 0.7 - 1.4 * f, 0.15)) + t;
        let (mut a, mut b) = (Vec::new(), Vec::new());
        m.contacts_posed(&r, t, c, 0.3, 0.01, &mut a);
        moved.contacts(c, 0.3, 0.01, &mut b);
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(&b) {
            assert!((x.delta - y.delta).abs() < 1e-12);
            assert!((x.n - y.n).norm() < 1e-9);
            assert_eq!(x.feature, y.feature);
        }
    }
}

#[test]
fn candidate_screening_equals_the_reference() {
    let m = height_field(-1.0, 1.0, -1.0, 1.0, 9, 7, |x, y| {
        0.3 * (3.0 * x).sin() * (2.0 * y).cos() + 0.2 * (x * y * 5.0).sin()
    });
    let mut seed = 1u64;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut n_edge_vertex = 0;
    for k in 0..4000 {
        let c = if k % 4 == 0 {
            // exactly above a vertex
            let v = m.vertices()[(rnd() * m.vertices().len() as f64) as usize];
            v + Vec3::new(0.0, 0.0, 0.1 + 0.2 * rnd())
        } else {
            Vec3::new(2.4 * rnd() - 1.2, 2.4 * rnd() - 1.2, 0.8 * rnd() - 0.4)
        };
        let r = 0.05 + 0.3 * rnd();
        let mut fast = Vec::new();
        m.contacts(c, r, 0.02, &mut fast);
        let slow = m.contacts_reference(c, r, 0.02);
        assert_eq!(fast.len(), slow.len(), "{c:?}: {fast:?} vs {slow:?}");
        for a in &fast {
            let b = slow
                .iter()
                .find(|b| b.feature == a.feature)
                .expect("same features");
            assert!((a.delta - b.delta).abs() < 1e-14);
            if !matches!(a.feature, Feature::Face(_)) {
                n_edge_vertex += 1;
            }
        }
    }
    assert!(n_edge_vertex > 100, "{n_edge_vertex}");
}

#[test]
fn contacts_among_the_listed_triangles_are_the_grid_querys_while_within_the_skin() {
    // the list made at a rebuild (contact cutoff + skin) and a sphere that
    // has since moved by up to the skin: the same contacts
    let m = height_field(-1.0, 1.0, -1.0, 1.0, 9, 7, |x, y| {
        0.3 * (3.0 * x).sin() * (2.0 * y).cos() + 0.2 * (x * y * 5.0).sin()
    });
    let mut seed = 7u64;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let (reach, skin) = (0.02, 0.05);
    let (mut touched, mut listed) = (0, 0);
    for _ in 0..3000 {
        let c0 = Vec3::new(2.4 * rnd() - 1.2, 2.4 * rnd() - 1.2, 0.8 * rnd() - 0.4);
        let r = 0.05 + 0.3 * rnd();
        let mut tris = Vec::new();
        m.triangles_near(c0, r + reach + skin, &mut tris);
        listed += tris.len();
        let dir = Vec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5);
        let c = c0 + dir * (0.999 * skin / dir.norm().max(1e-12) * rnd());
        let (mut grid, mut among) = (Vec::new(), Vec::new());
        m.contacts(c, r, reach, &mut grid);
        m.contacts_among(c, r, reach, &tris, &mut among);
        touched += usize::from(!grid.is_empty());
        // the same set (the grid walk's order depends on the query's box; the
        // engine sorts a particle's contacts by depth, then patch)
        let key = |a: &MeshContact, b: &MeshContact| {
            b.delta
                .total_cmp(&a.delta)
                .then(format!("{:?}", a.feature).cmp(&format!("{:?}", b.feature)))
        };
        grid.sort_by(key);
        among.sort_by(key);
        assert_eq!(grid.len(), among.len(), "{c:?}: {grid:?} vs {among:?}");
        for (a, b) in grid.iter().zip(&among) {
            assert_eq!(a.feature, b.feature);
            // merged folds average in visiting order: equal to rounding
            assert!((a.delta - b.delta).abs() < 1e-14, "{a:?} vs {b:?}");
            assert!((a.n - b.n).norm() < 1e-14, "{a:?} vs {b:?}");
        }
    }
    assert!(touched > 500, "{touched}");
    // the list is a few triangles, not the grid cells' contents
    assert!(listed < 3000 * 12, "{listed}");
}

#[test]
fn area_bbox_and_weld() {
    let m = grid_plane(0.0, 2.0, 0.0, 3.0, 1.0, 5, 7);
    assert!((m.area() - 6.0).abs() < 1e-12);
    let (lo, hi) = m.bounding_box();
    assert_eq!(lo, Vec3::new(0.0, 0.0, 1.0));
    assert_eq!(hi, Vec3::new(2.0, 3.0, 1.0));
    // a soup: every triangle with its own vertices
    let mut v = Vec::new();
    let mut t = Vec::new();
    for tri in m.triangles() {
        let k = v.len() as u32;
        for &i in tri {
            v.push(m.vertices()[i as usize] + Vec3::new(1e-10, 0.0, 0.0) * (k % 3) as f64);
        }
        t.push([k, k + 1, k + 2]);
    }
    let (wv, wt) = weld(&v, &t, 1e-8);
    assert_eq!(wv.len(), m.vertices().len());
    assert_eq!(wt.len(), m.triangles().len());
}

#[test]
fn rejects_bad_meshes() {
    let v = vec![
        Vec3::ZERO,
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
    ];
    assert_eq!(
        TriMesh::new(v.clone(), vec![]).unwrap_err(),
        MeshError::Empty
    );
    assert!(matches!(
        TriMesh::new(v.clone(), vec![[0, 1, 3]]),
        Err(MeshError::VertexIndex {
            triangle: 0,
            index: 3,
            ..
        })
    ));
    assert!(matches!(
        TriMesh::new(v, vec![[0, 1, 1]]),
        Err(MeshError::Degenerate { triangle: 0 })
    ));
}
