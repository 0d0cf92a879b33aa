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

use super::super::vec3::Vec3;
use std::collections::HashMap;

/// A 3×3 rotation matrix, row-major: `v' = R v`.
pub type Mat3 = [[f64; 3]; 3];

/// `R v`.
#[inline(always)]
pub fn mat_mul_vec(r: &Mat3, v: Vec3) -> Vec3 {
    Vec3::new(
        r[0][0] * v.x + r[0][1] * v.y + r[0][2] * v.z,
        r[1][0] * v.x + r[1][1] * v.y + r[1][2] * v.z,
        r[2][0] * v.x + r[2][1] * v.y + r[2][2] * v.z,
    )
}

/// `Rᵀ v` (the inverse rotation for an orthonormal `R`).
#[inline(always)]
pub fn mat_t_mul_vec(r: &Mat3, v: Vec3) -> Vec3 {
    Vec3::new(
        r[0][0] * v.x + r[1][0] * v.y + r[2][0] * v.z,
        r[0][1] * v.x + r[1][1] * v.y + r[2][1] * v.z,
        r[0][2] * v.x + r[1][2] * v.y + r[2][2] * v.z,
    )
}

/// Rotation by `angle` (rad) about the unit `axis` (Rodrigues).
pub fn rotation_about(axis: Vec3, angle: f64) -> Mat3 {
    let k = axis.normalized();
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    [
        [
            c + k.x * k.x * t,
            k.x * k.y * t - k.z * s,
            k.x * k.z * t + k.y * s,
        ],
        [
            k.y * k.x * t + k.z * s,
            c + k.y * k.y * t,
            k.y * k.z * t - k.x * s,
        ],
        [
            k.z * k.x * t - k.y * s,
            k.z * k.y * t + k.x * s,
            c + k.z * k.z * t,
        ],
    ]
}

/// The identity rotation.
pub const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// The mesh feature a contact point lies on (indices into the mesh's vertices
/// and triangles). Edges are keyed by their sorted vertex pair, so the same
/// edge seen from both of its triangles has one key (use it for contact history).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Feature {
    Face(u32),
    /// Sorted vertex indices `(lo, hi)`.
    Edge(u32, u32),
    Vertex(u32),
}

impl Feature {
    fn rank(self) -> u8 {
        match self {
            Feature::Face(_) => 2,
            Feature::Edge(..) => 1,
            Feature::Vertex(_) => 0,
        }
    }
}

/// One sphere–mesh contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshContact {
    /// Unit normal from the surface to the sphere centre.
    pub n: Vec3,
    /// Overlap δ = r − distance (negative = gap, down to −reach).
    pub delta: f64,
    /// Closest point on the surface.
    pub point: Vec3,
    pub feature: Feature,
    /// The triangle that reported it (for a shared edge or vertex, one of them).
    pub triangle: u32,
    /// The flat patch of that triangle (edge-connected coplanar triangles share
    /// one): a key for tangential history that survives sliding from facet to
    /// facet of a flat plate.
    pub patch: u32,
}

/// What a query did (for performance checks and counters).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct QueryStats {
    /// Grid cells visited.
    pub cells: u32,
    /// Distinct triangles whose distance was evaluated.
    pub triangles: u32,
}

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

/// Closest point of a triangle and the local feature it lies on:
/// 0..=2 the vertices a, b, c; 3 edge ab, 4 edge bc, 5 edge ca; 6 the face.
#[derive(Debug, Clone, Copy)]
struct Closest {
    p: Vec3,
    region: u8,
}

/// Closest point on triangle `t` to `q` with its Voronoi region
/// (after Ericson, *Real-Time Collision Detection*, §5.1.5).
#[inline(always)]
fn closest_on_tri(t: &Tri, q: Vec3) -> Closest {
    let (a, b, c) = (t.a, t.b, t.c);
    let ab = b - a;
    let ac = c - a;
    let ap = q - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return Closest { p: a, region: 0 };
    }
    let bp = q - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return Closest { p: b, region: 1 };
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return Closest {
            p: a + ab * v,
            region: 3,
        };
    }
    let cp = q - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return Closest { p: c, region: 2 };
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return Closest {
            p: a + ac * w,
            region: 5,
        };
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return Closest {
            p: b + (c - b) * w,
            region: 4,
        };
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    Closest {
        p: a + ab * v + ac * w,
        region: 6,
    }
}

/// A uniform grid over triangle bounding boxes (compressed rows: cell → triangles).
#[derive(Debug, Clone)]
struct Grid {
    origin: Vec3,
    inv_h: f64,
    dims: [u32; 3],
    cell_start: Vec<u32>,
    cell_tris: Vec<u32>,
    /// Per triangle, the grid cell of its bounding box's lower corner
    /// (a triangle in several visited cells is evaluated only in the first).
    tri_min_cell: Vec<[u32; 3]>,
}

impl Grid {
    #[inline(always)]
    fn coord(&self, x: f64, o: f64, dim: u32) -> u32 {
        let i = ((x - o) * self.inv_h).floor();
        if i <= 0.0 {
            0
        } else {
            (i as u64).min(dim as u64 - 1) as u32
        }
    }
    #[inline(always)]
    fn cell_of(&self, p: Vec3) -> [u32; 3] {
        [
            self.coord(p.x, self.origin.x, self.dims[0]),
            self.coord(p.y, self.origin.y, self.dims[1]),
            self.coord(p.z, self.origin.z, self.dims[2]),
        ]
    }
    #[inline(always)]
    fn index(&self, c: [u32; 3]) -> usize {
        (c[2] as usize * self.dims[1] as usize + c[1] as usize) * self.dims[0] as usize
            + c[0] as usize
    }

    fn build(tris: &[Tri], lo: Vec3, hi: Vec3) -> Grid {
        // Cell size: about twice the mean triangle extent, enlarged until the
        // grid has at most a few cells per triangle.
        let mean_ext = tris
            .iter()
            .map(|t| {
                let (mn, mx) = tri_aabb(t);
                let e = mx - mn;
                e.x.max(e.y).max(e.z)
            })
            .sum::<f64>()
            / tris.len() as f64;
        let ext = hi - lo;
        let diag = ext.norm().max(1e-12);
        let mut h = (1.0 * mean_ext).max(diag * 1e-6);
        let max_cells = (8 * tris.len()).max(1024) as f64;
        loop {
            let n = |e: f64| (e / h).floor() + 1.0;
            if n(ext.x) * n(ext.y) * n(ext.z) <= max_cells {
                break;
            }
            h *= 1.25;
        }
        let dims = [
            ((ext.x / h).floor() as u32 + 1).max(1),
            ((ext.y / h).floor() as u32 + 1).max(1),
            ((ext.z / h).floor() as u32 + 1).max(1),
        ];
        let mut g = Grid {
            origin: lo,
            inv_h: 1.0 / h,
            dims,
            cell_start: Vec::new(),
            cell_tris: Vec::new(),
            tri_min_cell: Vec::with_capacity(tris.len()),
        };
        let n_cells = dims.iter().map(|&d| d as usize).product::<usize>();
        let mut count = vec![0u32; n_cells + 1];
        let mut ranges = Vec::with_capacity(tris.len());
        for t in tris {
            let (mn, mx) = tri_aabb(t);
            let (c0, c1) = (g.cell_of(mn), g.cell_of(mx));
            ranges.push((c0, c1));
            g.tri_min_cell.push(c0);
            for z in c0[2]..=c1[2] {
                for y in c0[1]..=c1[1] {
                    for x in c0[0]..=c1[0] {
                        count[g.index([x, y, z]) + 1] += 1;
                    }
                }
            }
        }
        for i in 0..n_cells {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        let mut cell_tris = vec![0u32; count[n_cells] as usize];
        for (k, (c0, c1)) in ranges.into_iter().enumerate() {
            for z in c0[2]..=c1[2] {
                for y in c0[1]..=c1[1] {
                    for x in c0[0]..=c1[0] {
                        let i = g.index([x, y, z]);
                        cell_tris[fill[i] as usize] = k as u32;
                        fill[i] += 1;
                    }
                }
            }
        }
        g.cell_start = count;
        g.cell_tris = cell_tris;
        g
    }
}

fn tri_aabb(t: &Tri) -> (Vec3, Vec3) {
    let mn = Vec3::new(
        t.a.x.min(t.b.x).min(t.c.x),
        t.a.y.min(t.b.y).min(t.c.y),
        t.a.z.min(t.b.z).min(t.c.z),
    );
    let mx = Vec3::new(
        t.a.x.max(t.b.x).max(t.c.x),
        t.a.y.max(t.b.y).max(t.c.y),
        t.a.z.max(t.b.z).max(t.c.z),
    );
    (mn, mx)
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
            .map(|&p| mat_mul_vec(rotation, p) + translation)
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

    /// Appends to `out` every contact of the sphere (`center`, `radius`) with
    /// overlap δ > −`reach`: one per local minimum of the distance to the
    /// surface (see the module docs).
    #[inline]
    pub fn contacts(&self, center: Vec3, radius: f64, reach: f64, out: &mut Vec<MeshContact>) {
        self.contacts_with_stats(center, radius, reach, out);
    }

    /// [`TriMesh::contacts`] for a mesh placed at pose (`rotation`, `translation`)
    /// (body frame → world frame: `x = R x_body + t`); the mesh itself stays in
    /// its body frame, so a rotating wall needs no rebuild. Output in world frame.
    pub fn contacts_posed(
        &self,
        rotation: &Mat3,
        translation: Vec3,
        center: Vec3,
        radius: f64,
        reach: f64,
        out: &mut Vec<MeshContact>,
    ) {
        let start = out.len();
        let local = mat_t_mul_vec(rotation, center - translation);
        self.contacts(local, radius, reach, out);
        for c in &mut out[start..] {
            c.n = mat_mul_vec(rotation, c.n);
            c.point = mat_mul_vec(rotation, c.point) + translation;
        }
    }

    /// [`TriMesh::contacts`], also saying how many cells and triangles it visited.
    pub fn contacts_with_stats(
        &self,
        center: Vec3,
        radius: f64,
        reach: f64,
        out: &mut Vec<MeshContact>,
    ) -> QueryStats {
        let mut stats = QueryStats::default();
        let cutoff = radius + reach;
        if cutoff.is_nan() || cutoff <= 0.0 || !center.is_finite() {
            return stats;
        }
        let e = Vec3::new(cutoff, cutoff, cutoff);
        let (qlo, qhi) = (center - e, center + e);
        if qhi.x < self.lo.x
            || qhi.y < self.lo.y
            || qhi.z < self.lo.z
            || qlo.x > self.hi.x
            || qlo.y > self.hi.y
            || qlo.z > self.hi.z
        {
            return stats;
        }
        let g = &self.grid;
        let (c0, c1) = (g.cell_of(qlo), g.cell_of(qhi));
        let start = out.len();
        let tol = 1e-9 * cutoff.max(1e-300);
        for z in c0[2]..=c1[2] {
            for y in c0[1]..=c1[1] {
                for x in c0[0]..=c1[0] {
                    stats.cells += 1;
                    let ci = g.index([x, y, z]);
                    let (s, e) = (g.cell_start[ci] as usize, g.cell_start[ci + 1] as usize);
                    for &t in &g.cell_tris[s..e] {
                        let m = g.tri_min_cell[t as usize];
                        if m[0].max(c0[0]) != x || m[1].max(c0[1]) != y || m[2].max(c0[2]) != z {
                            continue; // evaluated in an earlier cell of this query
                        }
                        stats.triangles += 1;
                        self.triangle_candidate(t as usize, center, radius, cutoff, out);
                    }
                }
            }
        }
        self.prune_spurious(out, start, tol);
        merge_coincident(out, start, tol);
        if self.smooth_cos <= 1.0 && out.len() > start + 1 {
            self.merge_smooth_folds(out, start);
        }
        stats
    }

    /// Pushes triangle `t`'s closest point as a candidate if within the cutoff
    /// (edge and vertex candidates are screened afterwards, see `prune_spurious`).
    #[inline(always)]
    fn triangle_candidate(
        &self,
        t: usize,
        q: Vec3,
        radius: f64,
        cutoff: f64,
        out: &mut Vec<MeshContact>,
    ) {
        let tri = &self.tris[t];
        if (q - tri.a).dot(tri.n).abs() >= cutoff {
            return;
        }
        // bounding-box distance: cheaper than the closest point, rejects most
        let (lo, hi) = tri_aabb(tri);
        let gap = |x: f64, l: f64, h: f64| (l - x).max(x - h).max(0.0);
        let (gx, gy, gz) = (
            gap(q.x, lo.x, hi.x),
            gap(q.y, lo.y, hi.y),
            gap(q.z, lo.z, hi.z),
        );
        if gx * gx + gy * gy + gz * gz >= cutoff * cutoff {
            return;
        }
        let cl = closest_on_tri(tri, q);
        let d = q - cl.p;
        let dist2 = d.norm2();
        if dist2 >= cutoff * cutoff {
            return;
        }
        let idx = self.triangles[t];
        let feature = match cl.region {
            6 => Feature::Face(t as u32),
            r @ 0..=2 => Feature::Vertex(idx[r as usize]),
            r => {
                let k = (r - 3) as usize;
                let (i, j) = (idx[k], idx[(k + 1) % 3]);
                Feature::Edge(i.min(j), i.max(j))
            }
        };
        let dist = dist2.sqrt();
        let n = if dist > 0.0 { d * (1.0 / dist) } else { tri.n };
        out.push(MeshContact {
            n,
            delta: radius - dist,
            point: cl.p,
            feature,
            triangle: t as u32,
            patch: self.patch[t],
        });
    }

    /// Drops the edge and vertex candidates of `out[start..]` that are not local
    /// minima: one is, exactly when every triangle sharing its edge or vertex has
    /// its closest point there too. A sharing triangle whose closest point is
    /// elsewhere is strictly nearer (its closest point is unique and the shared
    /// point is on it), so it is within the cutoff and among the candidates:
    /// the candidates alone decide, with no further distance evaluations.
    fn prune_spurious(&self, out: &mut Vec<MeshContact>, start: usize, tol: f64) {
        let n = out.len();
        for i in start..n {
            let (p, f) = (out[i].point, out[i].feature);
            let incident = |u: u32| {
                let t = &self.triangles[u as usize];
                match f {
                    Feature::Face(_) => false,
                    Feature::Edge(a, b) => t.contains(&a) && t.contains(&b),
                    Feature::Vertex(v) => t.contains(&v),
                }
            };
            if matches!(f, Feature::Face(_)) {
                continue;
            }
            let spurious = (start..n).any(|j| {
                j != i && incident(out[j].triangle) && (out[j].point - p).norm2() > tol * tol
            });
            if spurious {
                out[i].delta = f64::NAN; // marked; removed below
            }
        }
        let mut w = start;
        for r in start..n {
            if !out[r].delta.is_nan() {
                out[w] = out[r];
                w += 1;
            }
        }
        out.truncate(w);
    }

    /// Keeps, of face contacts on vertex-sharing triangles with normals within
    /// the smooth-fold angle, only the deepest (ties: the lower triangle index).
    fn merge_smooth_folds(&self, out: &mut Vec<MeshContact>, start: usize) {
        let n = out.len();
        for i in start..n {
            if !matches!(out[i].feature, Feature::Face(_)) {
                continue;
            }
            let ti = self.triangles[out[i].triangle as usize];
            let beaten = (start..n).any(|j| {
                let (a, b) = (&out[i], &out[j]);
                j != i
                    && matches!(b.feature, Feature::Face(_))
                    && (b.delta > a.delta || (b.delta == a.delta && b.triangle < a.triangle))
                    && a.n.dot(b.n) >= self.smooth_cos
                    && self.triangles[b.triangle as usize]
                        .iter()
                        .any(|v| ti.contains(v))
            });
            if beaten {
                // marked (δ, n and triangle stay intact for the other verdicts)
                out[i].patch = u32::MAX;
            }
        }
        let mut w = start;
        for r in start..n {
            if out[r].patch != u32::MAX {
                out[w] = out[r];
                w += 1;
            }
        }
        out.truncate(w);
    }

    /// The reference form of the edge/vertex screening (each sharing
    /// triangle's closest point computed afresh), kept to test `prune_spurious`.
    #[cfg(test)]
    fn contacts_reference(&self, q: Vec3, radius: f64, reach: f64) -> Vec<MeshContact> {
        let cutoff = radius + reach;
        let tol = 1e-9 * cutoff;
        let mut out = Vec::new();
        for t in 0..self.tris.len() {
            let before = out.len();
            self.triangle_candidate(t, q, radius, cutoff, &mut out);
            if out.len() == before {
                continue;
            }
            let c = out[before];
            let rows = match c.feature {
                Feature::Face(_) => continue,
                Feature::Vertex(v) => self.vertex_triangles(v as usize),
                Feature::Edge(a, b) => {
                    let k = (0..3)
                        .find(|&k| {
                            let (i, j) = (self.triangles[t][k], self.triangles[t][(k + 1) % 3]);
                            (i.min(j), i.max(j)) == (a, b)
                        })
                        .unwrap();
                    self.edge_triangles(self.tri_edges[t][k] as usize)
                }
            };
            let genuine = rows.iter().all(|&u| {
                u as usize == t
                    || (closest_on_tri(&self.tris[u as usize], q).p - c.point).norm2() <= tol * tol
            });
            if !genuine {
                out.pop();
            }
        }
        merge_coincident(&mut out, 0, tol);
        out
    }
}

/// Merges contacts of this query (`out[start..]`) that share a feature key or a
/// point: keeps the
/// higher-dimensional feature (face over edge over vertex).
fn merge_coincident(out: &mut Vec<MeshContact>, start: usize, tol: f64) {
    let mut i = start;
    while i < out.len() {
        let mut j = i + 1;
        while j < out.len() {
            if out[i].feature == out[j].feature
                || (out[i].point - out[j].point).norm2() <= tol * tol
            {
                if out[j].feature.rank() > out[i].feature.rank() {
                    out[i] = out[j];
                }
                out.swap_remove(j);
            } else {
                j += 1;
            }
        }
        i += 1;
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

/// Merges vertices closer than `tol` (same units as the vertices) and remaps the
/// triangles; triangles that collapse (two corners welded together) are dropped.
/// Returns the welded vertices and triangles.
pub fn weld(vertices: &[Vec3], triangles: &[[u32; 3]], tol: f64) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let tol = tol.max(0.0);
    let h = if tol > 0.0 { tol } else { 1.0 };
    let key = |p: Vec3| {
        if tol > 0.0 {
            [
                (p.x / h).floor() as i64,
                (p.y / h).floor() as i64,
                (p.z / h).floor() as i64,
            ]
        } else {
            [
                p.x.to_bits() as i64,
                p.y.to_bits() as i64,
                p.z.to_bits() as i64,
            ]
        }
    };
    let mut cells: HashMap<[i64; 3], Vec<u32>> = HashMap::with_capacity(vertices.len());
    let mut out_v: Vec<Vec3> = Vec::new();
    let mut remap = Vec::with_capacity(vertices.len());
    for &p in vertices {
        let k = key(p);
        let mut found = None;
        if tol > 0.0 {
            'search: for dz in -1..=1 {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        if let Some(list) = cells.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                            for &i in list {
                                if (out_v[i as usize] - p).norm2() <= tol * tol {
                                    found = Some(i);
                                    break 'search;
                                }
                            }
                        }
                    }
                }
            }
        } else if let Some(list) = cells.get(&k) {
            found = list.first().copied();
        }
        let i = found.unwrap_or_else(|| {
            let i = out_v.len() as u32;
            out_v.push(p);
            cells.entry(k).or_default().push(i);
            i
        });
        remap.push(i);
    }
    let tris = triangles
        .iter()
        .map(|t| {
            [
                remap[t[0] as usize],
                remap[t[1] as usize],
                remap[t[2] as usize],
            ]
        })
        .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
        .collect();
    (out_v, tris)
}

/// A flat rectangle `[x0, x1] × [y0, y1]` at height `z`, split into `nx × ny`
/// squares of two triangles each (normals +z). Handy for tests and plates.
pub fn grid_plane(x0: f64, x1: f64, y0: f64, y1: f64, z: f64, nx: usize, ny: usize) -> TriMesh {
    height_field(x0, x1, y0, y1, nx, ny, |_, _| z)
}

/// A height field `z = f(x, y)` over `[x0, x1] × [y0, y1]` on an `nx × ny` grid of
/// squares, each split into two triangles along alternating diagonals (so the
/// triangulation has no preferred direction); normals point up (+z).
pub fn height_field(
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    nx: usize,
    ny: usize,
    f: impl Fn(f64, f64) -> f64,
) -> TriMesh {
    let (nx, ny) = (nx.max(1), ny.max(1));
    let mut v = Vec::with_capacity((nx + 1) * (ny + 1));
    for j in 0..=ny {
        let y = y0 + (y1 - y0) * j as f64 / ny as f64;
        for i in 0..=nx {
            let x = x0 + (x1 - x0) * i as f64 / nx as f64;
            v.push(Vec3::new(x, y, f(x, y)));
        }
    }
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    let mut t = Vec::with_capacity(2 * nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            if (i + j) % 2 == 0 {
                t.push([a, b, c]);
                t.push([a, c, d]);
            } else {
                t.push([a, b, d]);
                t.push([b, c, d]);
            }
        }
    }
    TriMesh::new(v, t).expect("a finite height field is a valid mesh")
}

#[cfg(test)]
mod tests {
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
        let r = rotation_about(Vec3::new(1.0, 0.3, 0.2), 0.7);
        let t = Vec3::new(0.3, -0.2, 0.5);
        let moved = m.transformed(&r, t);
        for k in 0..50 {
            let f = k as f64 / 50.0;
            let c = mat_mul_vec(&r, Vec3::new(-0.9 + 1.8 * f, 0.7 - 1.4 * f, 0.15)) + t;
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
