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
mod tests;
