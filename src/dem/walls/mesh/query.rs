//! The sphere–mesh contact query: each nearby triangle's closest point and
//! the feature it lies on, kept when it is a local minimum of the distance,
//! coincident contacts merged (see the parent module's docs).

use super::super::super::vec3::Vec3;
use super::index::tri_aabb;
use super::{Mat3, Tri, TriMesh};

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

/// Closest point of a triangle and the local feature it lies on:
/// 0..=2 the vertices a, b, c; 3 edge ab, 4 edge bc, 5 edge ca; 6 the face.
#[derive(Debug, Clone, Copy)]
pub(super) struct Closest {
    pub(super) p: Vec3,
    pub(super) region: u8,
}

/// Closest point on triangle `t` to `q` with its Voronoi region
/// (after Ericson, *Real-Time Collision Detection*, §5.1.5).
#[inline(always)]
pub(super) fn closest_on_tri(t: &Tri, q: Vec3) -> Closest {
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

impl TriMesh {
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
        let local = rotation.mul_t(center - translation);
        self.contacts(local, radius, reach, out);
        for c in &mut out[start..] {
            c.n = rotation.mul(c.n);
            c.point = rotation.mul(c.point) + translation;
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
        self.settle_candidates(out, start, tol);
        stats
    }

    /// The candidates of one query, screened: spurious edge and vertex
    /// minima dropped, coincident ones merged, smooth folds merged.
    fn settle_candidates(&self, out: &mut Vec<MeshContact>, start: usize, tol: f64) {
        self.prune_spurious(out, start, tol);
        merge_coincident(out, start, tol);
        if self.smooth_cos <= 1.0 && out.len() > start + 1 {
            self.merge_smooth_folds(out, start);
        }
    }

    /// Appends to `tris` the triangles that come within `cutoff` of
    /// `center`, in the order [`TriMesh::contacts`] visits
    /// them: what a particle may touch while it stays within `cutoff` less
    /// its contact cutoff of `center` (the engine lists them at each
    /// neighbour rebuild with the skin added and queries only those).
    pub fn triangles_near(&self, center: Vec3, cutoff: f64, tris: &mut Vec<u32>) {
        if cutoff.is_nan() || cutoff <= 0.0 || !center.is_finite() {
            return;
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
            return;
        }
        let g = &self.grid;
        let (c0, c1) = (g.cell_of(qlo), g.cell_of(qhi));
        for z in c0[2]..=c1[2] {
            for y in c0[1]..=c1[1] {
                for x in c0[0]..=c1[0] {
                    let ci = g.index([x, y, z]);
                    let (s, e) = (g.cell_start[ci] as usize, g.cell_start[ci + 1] as usize);
                    for &t in &g.cell_tris[s..e] {
                        let m = g.tri_min_cell[t as usize];
                        if m[0].max(c0[0]) != x || m[1].max(c0[1]) != y || m[2].max(c0[2]) != z {
                            continue;
                        }
                        if self.within(t as usize, center, cutoff) {
                            tris.push(t);
                        }
                    }
                }
            }
        }
    }

    /// Whether triangle `t` comes within `cutoff` of `center` (the plane and
    /// bounding-box distances reject most before the closest point).
    #[inline(always)]
    fn within(&self, t: usize, center: Vec3, cutoff: f64) -> bool {
        let tri = &self.tris[t];
        !clearly_beyond(tri, center, cutoff)
            && (center - closest_on_tri(tri, center).p).norm2() < cutoff * cutoff
    }

    /// Writes to `into`, in their order, the triangles of `from` that come
    /// within `cutoff` of `center`, and returns how many; `None` when they
    /// are more than `into` holds. [`TriMesh::contacts_among`] the result
    /// gives the contacts of `from` for any sphere whose contact cutoff plus
    /// its distance from `center` stays within `cutoff` (the same
    /// candidates, in the same order).
    pub fn near_among(
        &self,
        center: Vec3,
        cutoff: f64,
        from: &[u32],
        into: &mut [u32],
    ) -> Option<usize> {
        let mut k = 0;
        for &t in from {
            if self.within(t as usize, center, cutoff) {
                *into.get_mut(k)? = t;
                k += 1;
            }
        }
        Some(k)
    }

    /// [`TriMesh::contacts`] among the triangles `tris` only (a list from
    /// [`TriMesh::triangles_near`] that holds every triangle within the
    /// contact cutoff): the same contacts, without the grid walk.
    pub fn contacts_among(
        &self,
        center: Vec3,
        radius: f64,
        reach: f64,
        tris: &[u32],
        out: &mut Vec<MeshContact>,
    ) {
        let cutoff = radius + reach;
        if cutoff.is_nan() || cutoff <= 0.0 || !center.is_finite() {
            return;
        }
        let start = out.len();
        let tol = 1e-9 * cutoff.max(1e-300);
        for &t in tris {
            self.triangle_candidate(t as usize, center, radius, cutoff, out);
        }
        self.settle_candidates(out, start, tol);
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
        if clearly_beyond(tri, q, cutoff) {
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
    pub(super) fn contacts_reference(&self, q: Vec3, radius: f64, reach: f64) -> Vec<MeshContact> {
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

/// Whether the plane or the bounding box of `tri` is already `cutoff` or
/// farther from `q` (cheaper than the closest point; rejects most triangles).
#[inline(always)]
fn clearly_beyond(tri: &Tri, q: Vec3, cutoff: f64) -> bool {
    if (q - tri.a).dot(tri.n).abs() >= cutoff {
        return true;
    }
    let (lo, hi) = tri_aabb(tri);
    let gap = |x: f64, l: f64, h: f64| (l - x).max(x - h).max(0.0);
    let (gx, gy, gz) = (
        gap(q.x, lo.x, hi.x),
        gap(q.y, lo.y, hi.y),
        gap(q.z, lo.z, hi.z),
    );
    gx * gx + gy * gy + gz * gz >= cutoff * cutoff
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
