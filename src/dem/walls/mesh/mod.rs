//! Triangle meshes as walls: sphere–mesh contact with correct face, edge and
//! vertex handling, and a uniform-grid index over the triangles.
//!
//! A contact is a *local minimum* of the distance from the sphere centre to the
//! surface. Each nearby triangle gives its closest point and the feature it lies
//! on (Ericson's Voronoi-region classification). A face point is always a local
//! minimum; an edge or vertex point is one only when every triangle sharing that
//! edge or vertex has its own closest point there too (otherwise a neighbour is
//! strictly closer: a concave fold, or the sphere is really over the neighbour's
//! face). Contacts at the same point (a sphere exactly over a shared edge of a
//! flat surface, reported as a face by one triangle and an edge by the other)
//! are merged, keeping the higher-dimensional feature. So a sphere resting
//! across a shared edge or vertex of a flat or convex surface feels one contact;
//! on a concave fold it feels each face it actually touches.
//!
//! The mesh is two-sided (an open sheet such as the tape can be touched from
//! either side); the normal points from the surface to the sphere centre.
//! Queries allocate nothing beyond the caller's output vector.
//!
//! The module's rooms: the mesh and its topology (here: vertices, triangles,
//! edges, flat patches), [`index`] (the uniform grid over the triangles),
//! [`query`] (the sphere–mesh contact query), [`weld`] (merging a triangle
//! soup's coincident vertices) and [`generators`] (planes and height fields).

mod generators;
mod index;
mod query;
mod weld;

pub use generators::{cylinder_mesh, grid_plane, height_field};
pub use query::{Feature, MeshContact, QueryStats};
pub use weld::weld;

use super::super::vec3::Vec3;
pub use super::motion::Mat3;
use index::{tri_aabb, Grid};
use std::collections::HashMap;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MeshError {
    #[error("mesh: no triangles")]
    Empty,
    #[error(
        "mesh: triangle {triangle} refers to vertex {index}, but there are {n_vertices} vertices"
    )]
    VertexIndex {
        triangle: usize,
        index: u32,
        n_vertices: usize,
    },
    #[error("mesh: vertex {vertex} is not finite")]
    NonFinite { vertex: usize },
    #[error("mesh: triangle {triangle} is degenerate (zero area)")]
    Degenerate { triangle: usize },
    #[error("mesh: {0} vertices exceed the u32 index range")]
    TooManyVertices(usize),
}

/// Per-triangle data kept for the query (vertex positions and unit normal).
#[derive(Debug, Clone, Copy)]
struct Tri {
    a: Vec3,
    b: Vec3,
    c: Vec3,
    n: Vec3,
}

/// A triangle mesh prepared for sphere contact queries (SI units, metres).
///
/// Build it with [`TriMesh::new`] (or from STL, see the `stl` module); the
/// vertex and triangle lists are read-only afterwards because the adjacency
/// and the grid are derived from them.
#[derive(Debug, Clone)]
pub struct TriMesh {
    vertices: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    tris: Vec<Tri>,
    /// Per triangle, the edge ids of its edges ab, bc, ca.
    tri_edges: Vec<[u32; 3]>,
    /// Edge id → incident triangles (compressed rows).
    edge_start: Vec<u32>,
    edge_tris: Vec<u32>,
    /// Vertex → incident triangles (compressed rows).
    vert_start: Vec<u32>,
    vert_tris: Vec<u32>,
    n_edges: usize,
    /// Per triangle, its flat patch id (0..n_patches).
    patch: Vec<u32>,
    n_patches: usize,
    lo: Vec3,
    hi: Vec3,
    grid: Grid,
    /// cos of the smooth-fold angle (> 1: off), see [`TriMesh::with_smooth_folds`].
    smooth_cos: f64,
}

impl TriMesh {
    /// Builds a mesh; vertices shared by index make shared edges (weld first
    /// when the triangles come as a soup, see `weld`).
    pub fn new(vertices: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> Result<TriMesh, MeshError> {
        if triangles.is_empty() {
            return Err(MeshError::Empty);
        }
        if vertices.len() > u32::MAX as usize {
            return Err(MeshError::TooManyVertices(vertices.len()));
        }
        if let Some(k) = vertices.iter().position(|v| !v.is_finite()) {
            return Err(MeshError::NonFinite { vertex: k });
        }
        let nv = vertices.len();
        let mut tris = Vec::with_capacity(triangles.len());
        for (k, t) in triangles.iter().enumerate() {
            for &i in t {
                if i as usize >= nv {
                    return Err(MeshError::VertexIndex {
                        triangle: k,
                        index: i,
                        n_vertices: nv,
                    });
                }
            }
            let (a, b, c) = (
                vertices[t[0] as usize],
                vertices[t[1] as usize],
                vertices[t[2] as usize],
            );
            let cr = (b - a).cross(c - a);
            let scale = (b - a).norm2().max((c - a).norm2()).max(f64::MIN_POSITIVE);
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || cr.norm2() <= 1e-24 * scale * scale {
                return Err(MeshError::Degenerate { triangle: k });
            }
            tris.push(Tri {
                a,
                b,
                c,
                n: cr.normalized(),
            });
        }

        // Edges keyed by sorted vertex pair.
        let mut edge_id: HashMap<(u32, u32), u32> = HashMap::with_capacity(triangles.len() * 2);
        let mut tri_edges = Vec::with_capacity(triangles.len());
        for t in &triangles {
            let mut e = [0u32; 3];
            for (k, &(i, j)) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])]
                .iter()
                .enumerate()
            {
                let key = (i.min(j), i.max(j));
                let next = edge_id.len() as u32;
                e[k] = *edge_id.entry(key).or_insert(next);
            }
            tri_edges.push(e);
        }
        let n_edges = edge_id.len();
        let (edge_start, edge_tris) = csr(n_edges, tri_edges.iter().map(|e| e.as_slice()));
        let (vert_start, vert_tris) = csr(nv, triangles.iter().map(|t| t.as_slice()));

        let mut lo = Vec3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let mut hi = -lo;
        for t in &tris {
            let (mn, mx) = tri_aabb(t);
            lo = Vec3::new(lo.x.min(mn.x), lo.y.min(mn.y), lo.z.min(mn.z));
            hi = Vec3::new(hi.x.max(mx.x), hi.y.max(mx.y), hi.z.max(mx.z));
        }
        let (patch, n_patches) = flat_patches(&tris, &edge_start, &edge_tris);
        let grid = Grid::build(&tris, lo, hi);
        Ok(TriMesh {
            vertices,
            triangles,
            tris,
            tri_edges,
            edge_start,
            edge_tris,
            vert_start,
            vert_tris,
            n_edges,
            patch,
            n_patches,
            lo,
            hi,
            grid,
            smooth_cos: 2.0,
        })
    }

    /// Treats concave folds flatter than `max_fold_deg` as a tessellated smooth
    /// surface: of face contacts on neighbouring triangles (sharing a vertex)
    /// whose normals differ by less than that angle, only the deepest is kept.
    /// A sphere in a finely faceted groove then feels one contact, as on the
    /// smooth surface, instead of one per facet near each crease (which nearly
    /// doubles the force in a band r·fold wide at each crease, a fraction r κ of
    /// the surface for curvature κ: a quarter of the steepest tape's grooves
    /// for 0.8 mm particles). Sharper folds (a
    /// beaker's bottom corner) keep one contact per face. 0 turns it off (the
    /// default: exact polyhedral contact).
    pub fn with_smooth_folds(mut self, max_fold_deg: f64) -> TriMesh {
        self.smooth_cos = if max_fold_deg > 0.0 {
            max_fold_deg.min(90.0).to_radians().cos()
        } else {
            2.0
        };
        self
    }
    /// The smooth-fold angle in degrees (0: off).
    pub fn smooth_fold_deg(&self) -> f64 {
        if self.smooth_cos > 1.0 {
            0.0
        } else {
            self.smooth_cos.acos().to_degrees()
        }
    }

    pub fn vertices(&self) -> &[Vec3] {
        &self.vertices
    }
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }
    /// Unit normal of triangle `t` (right-handed in its vertex order).
    pub fn triangle_normal(&self, t: usize) -> Vec3 {
        self.tris[t].n
    }
    /// Number of distinct edges.
    pub fn edge_count(&self) -> usize {
        self.n_edges
    }
    /// The edge ids of triangle `t`'s edges (v0 v1, v1 v2, v2 v0).
    pub fn triangle_edges(&self, t: usize) -> [u32; 3] {
        self.tri_edges[t]
    }
    /// The triangles sharing edge `e` (two inside a closed or open surface, one
    /// on its rim): for handing contact history over when a particle rolls on.
    pub fn edge_triangles(&self, e: usize) -> &[u32] {
        &self.edge_tris[self.edge_start[e] as usize..self.edge_start[e + 1] as usize]
    }
    /// The triangles sharing vertex `v`.
    pub fn vertex_triangles(&self, v: usize) -> &[u32] {
        &self.vert_tris[self.vert_start[v] as usize..self.vert_start[v + 1] as usize]
    }
    /// The flat patch of triangle `t` (see [`MeshContact::patch`]).
    pub fn triangle_patch(&self, t: usize) -> u32 {
        self.patch[t]
    }
    /// Number of flat patches (2 triangles of a plate: 1; a curved tape: about
    /// one per triangle).
    pub fn patch_count(&self) -> usize {
        self.n_patches
    }
    /// Edges with a single triangle (the rim of an open surface).
    pub fn boundary_edge_count(&self) -> usize {
        self.edge_start
            .windows(2)
            .filter(|w| w[1] - w[0] == 1)
            .count()
    }
    /// Axis-aligned bounding box `(min, max)`.
    pub fn bounding_box(&self) -> (Vec3, Vec3) {
        (self.lo, self.hi)
    }
    /// Total surface area.
    pub fn area(&self) -> f64 {
        self.tris
            .iter()
            .map(|t| 0.5 * (t.b - t.a).cross(t.c - t.a).norm())
            .sum()
    }
    /// Bytes held by the mesh and its index (for manifests and memory budgets).
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.vertices.len() * size_of::<Vec3>()
            + self.triangles.len() * (size_of::<[u32; 3]>() * 2 + size_of::<Tri>())
            + (self.edge_start.len() + self.edge_tris.len()) * 4
            + (self.vert_start.len() + self.vert_tris.len()) * 4
            + (self.grid.cell_start.len() + self.grid.cell_tris.len()) * 4
            + self.grid.tri_min_cell.len() * size_of::<[u32; 3]>()
    }
    /// Grid dimensions of the spatial index (for diagnostics).
    pub fn grid_dims(&self) -> [u32; 3] {
        self.grid.dims
    }

    /// The mesh moved rigidly: `v' = R v + t` (rebuilds the derived data).
    pub fn transformed(&self, rotation: &Mat3, translation: Vec3) -> TriMesh {
        let v = self
            .vertices
            .iter()
            .map(|&p| rotation.mul(p) + translation)
            .collect();
        TriMesh::new(v, self.triangles.clone()).expect("a rigid motion keeps a valid mesh valid")
    }
    /// In-place form of [`TriMesh::transformed`].
    pub fn transform(&mut self, rotation: &Mat3, translation: Vec3) {
        *self = self.transformed(rotation, translation);
    }
    /// The mesh scaled about the origin (for unit changes).
    pub fn scaled(&self, s: f64) -> TriMesh {
        let v = self.vertices.iter().map(|&p| p * s).collect();
        TriMesh::new(v, self.triangles.clone()).expect("scaling by s > 0 keeps a mesh valid")
    }
    /// Merges two meshes into one (no welding across them).
    pub fn merged(&self, other: &TriMesh) -> TriMesh {
        let off = self.vertices.len() as u32;
        let mut v = self.vertices.clone();
        v.extend_from_slice(&other.vertices);
        let mut t = self.triangles.clone();
        t.extend(
            other
                .triangles
                .iter()
                .map(|x| [x[0] + off, x[1] + off, x[2] + off]),
        );
        TriMesh::new(v, t).expect("two valid meshes merge into a valid one")
    }
}

/// Groups triangles joined by an edge whose normals are parallel (either
/// winding) into flat patches; returns each triangle's patch and the count.
fn flat_patches(tris: &[Tri], edge_start: &[u32], edge_tris: &[u32]) -> (Vec<u32>, usize) {
    let mut parent: Vec<u32> = (0..tris.len() as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    for w in edge_start.windows(2) {
        let row = &edge_tris[w[0] as usize..w[1] as usize];
        if let [a, b] = *row {
            if tris[a as usize].n.dot(tris[b as usize].n).abs() > 1.0 - 1e-12 {
                let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
                if ra != rb {
                    parent[ra.max(rb) as usize] = ra.min(rb);
                }
            }
        }
    }
    let mut id = vec![u32::MAX; tris.len()];
    let mut out = Vec::with_capacity(tris.len());
    let mut n = 0u32;
    for t in 0..tris.len() as u32 {
        let r = find(&mut parent, t) as usize;
        if id[r] == u32::MAX {
            id[r] = n;
            n += 1;
        }
        out.push(id[r]);
    }
    (out, n as usize)
}

/// Compressed rows: for `n` keys, the items that list them.
fn csr<'a>(n: usize, items: impl Iterator<Item = &'a [u32]> + Clone) -> (Vec<u32>, Vec<u32>) {
    let mut start = vec![0u32; n + 1];
    for it in items.clone() {
        for &k in it {
            start[k as usize + 1] += 1;
        }
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut rows = vec![0u32; start[n] as usize];
    for (t, it) in items.enumerate() {
        for &k in it {
            rows[fill[k as usize] as usize] = t as u32;
            fill[k as usize] += 1;
        }
    }
    (start, rows)
}

#[cfg(test)]
mod tests {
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
}
