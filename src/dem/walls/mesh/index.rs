//! The uniform grid over the triangles' bounding boxes that a contact query
//! visits.

use super::super::super::vec3::Vec3;
use super::Tri;

/// A uniform grid over triangle bounding boxes (compressed rows: cell → triangles).
#[derive(Debug, Clone)]
pub(super) struct Grid {
    pub(super) origin: Vec3,
    pub(super) inv_h: f64,
    pub(super) dims: [u32; 3],
    pub(super) cell_start: Vec<u32>,
    pub(super) cell_tris: Vec<u32>,
    /// Per triangle, the grid cell of its bounding box's lower corner
    /// (a triangle in several visited cells is evaluated only in the first).
    pub(super) tri_min_cell: Vec<[u32; 3]>,
}

impl Grid {
    #[inline(always)]
    pub(super) fn coord(&self, x: f64, o: f64, dim: u32) -> u32 {
        let i = ((x - o) * self.inv_h).floor();
        if i <= 0.0 {
            0
        } else {
            (i as u64).min(dim as u64 - 1) as u32
        }
    }
    #[inline(always)]
    pub(super) fn cell_of(&self, p: Vec3) -> [u32; 3] {
        [
            self.coord(p.x, self.origin.x, self.dims[0]),
            self.coord(p.y, self.origin.y, self.dims[1]),
            self.coord(p.z, self.origin.z, self.dims[2]),
        ]
    }
    #[inline(always)]
    pub(super) fn index(&self, c: [u32; 3]) -> usize {
        (c[2] as usize * self.dims[1] as usize + c[1] as usize) * self.dims[0] as usize
            + c[0] as usize
    }

    pub(super) fn build(tris: &[Tri], lo: Vec3, hi: Vec3) -> Grid {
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

pub(super) fn tri_aabb(t: &Tri) -> (Vec3, Vec3) {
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
