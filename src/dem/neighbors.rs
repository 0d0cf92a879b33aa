//! Neighbour search: a uniform cell grid with a skin, and a half neighbour list
//! (each pair once, `i < j`) in CSR form plus its transpose, so forces can be
//! computed per pair and gathered per particle without locks or atomics (and
//! therefore bitwise-identically for any thread count). The list is rebuilt when
//! a particle has moved more than half the skin since the last build.

use super::vec3::Vec3;

#[derive(Debug, Default, Clone, serde::Serialize, serde::Deserialize)]
pub struct NeighborList {
    /// First and second slot of each pair (`pair_i[k] < pair_j[k]`), sorted by `pair_i`.
    pub pair_i: Vec<u32>,
    pub pair_j: Vec<u32>,
    /// Pairs whose first slot is `i`: `row_start[i]..row_start[i + 1]`.
    pub row_start: Vec<u32>,
    /// Pairs whose second slot is `j`: `rev_pair[rev_start[j]..rev_start[j + 1]]`.
    pub rev_start: Vec<u32>,
    pub rev_pair: Vec<u32>,
    ref_pos: Vec<Vec3>,
    /// Extra reach beyond touching (break separation + skin) used at the last build.
    pub reach: f64,
    pub skin: f64,
    pub builds: u64,
    /// Rebuilt from the positions at every build: not part of a saved state.
    #[serde(skip)]
    grid: Grid,
}

#[derive(Debug, Default, Clone)]
struct Grid {
    origin: Vec3,
    h: f64,
    dims: [usize; 3],
    cell_of: Vec<u32>,
    cell_start: Vec<u32>,
    items: Vec<u32>,
}

impl Grid {
    fn build(&mut self, pos: &[Vec3], h: f64) {
        let n = pos.len();
        let (mut lo, mut hi) = (
            Vec3::new(f64::MAX, f64::MAX, f64::MAX),
            Vec3::new(f64::MIN, f64::MIN, f64::MIN),
        );
        for p in pos {
            lo = Vec3::new(lo.x.min(p.x), lo.y.min(p.y), lo.z.min(p.z));
            hi = Vec3::new(hi.x.max(p.x), hi.y.max(p.y), hi.z.max(p.z));
        }
        if n == 0 {
            lo = Vec3::ZERO;
            hi = Vec3::ZERO;
        }
        let ext = hi - lo;
        // keep the grid at most ~4 cells per particle for sparse systems
        let mut h = h.max(1e-12);
        loop {
            let d = |e: f64| (e / h).floor() as usize + 1;
            let dims = [d(ext.x), d(ext.y), d(ext.z)];
            if dims[0] * dims[1] * dims[2] <= 4 * n.max(16) {
                self.dims = dims;
                break;
            }
            h *= 1.26;
        }
        self.origin = lo;
        self.h = h;
        let ncell = self.dims[0] * self.dims[1] * self.dims[2];
        let mut cell_of = std::mem::take(&mut self.cell_of);
        cell_of.clear();
        cell_of.extend(pos.iter().map(|p| self.cell_index(*p) as u32));
        self.cell_of = cell_of;
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
        for &c in &self.cell_of {
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.items.clear();
        self.items.resize(n, 0);
        let mut fill: Vec<u32> = self.cell_start[..ncell].to_vec();
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.items[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
    }

    #[inline]
    fn coords(&self, p: Vec3) -> [usize; 3] {
        let f =
            |v: f64, o: f64, d: usize| (((v - o) / self.h).floor().max(0.0) as usize).min(d - 1);
        [
            f(p.x, self.origin.x, self.dims[0]),
            f(p.y, self.origin.y, self.dims[1]),
            f(p.z, self.origin.z, self.dims[2]),
        ]
    }

    #[inline]
    fn cell_index(&self, p: Vec3) -> usize {
        let [x, y, z] = self.coords(p);
        (z * self.dims[1] + y) * self.dims[0] + x
    }
}

impl NeighborList {
    pub fn new(skin: f64) -> Self {
        NeighborList {
            skin,
            ..Default::default()
        }
    }

    pub fn len(&self) -> usize {
        self.pair_i.len()
    }
    pub fn is_empty(&self) -> bool {
        self.pair_i.is_empty()
    }

    /// Slot order that groups particles by grid cell (for memory locality).
    pub fn cell_order(&mut self, pos: &[Vec3], radius: &[f64], reach: f64, out: &mut Vec<u32>) {
        let rmax = radius.iter().cloned().fold(0.0, f64::max);
        self.grid.build(pos, 2.0 * rmax + reach + self.skin);
        out.clear();
        out.extend_from_slice(&self.grid.items);
    }

    /// The positions the list was built at.
    pub fn ref_pos(&self) -> &[Vec3] {
        &self.ref_pos
    }

    /// True when some particle moved more than half the skin since the last build.
    pub fn needs_rebuild(&self, pos: &[Vec3]) -> bool {
        if self.ref_pos.len() != pos.len() {
            return true;
        }
        let lim = 0.25 * self.skin * self.skin;
        pos.iter()
            .zip(&self.ref_pos)
            .any(|(p, r)| (*p - *r).norm2() > lim)
    }

    /// Builds the list of all pairs closer than r_i + r_j + reach + skin.
    pub fn build(&mut self, pos: &[Vec3], radius: &[f64], reach: f64) {
        let n = pos.len();
        let rmax = radius.iter().cloned().fold(0.0, f64::max);
        let extra = reach + self.skin;
        self.reach = reach;
        self.grid.build(pos, 2.0 * rmax + extra);
        self.pair_i.clear();
        self.pair_j.clear();
        self.row_start.clear();
        self.row_start.reserve(n + 1);
        let g = &self.grid;
        let [dx, dy, dz] = g.dims;
        for i in 0..n {
            self.row_start.push(self.pair_i.len() as u32);
            let pi = pos[i];
            let [cx, cy, cz] = g.coords(pi);
            for z in cz.saturating_sub(1)..=(cz + 1).min(dz - 1) {
                for y in cy.saturating_sub(1)..=(cy + 1).min(dy - 1) {
                    let row = (z * dy + y) * dx;
                    let c0 = row + cx.saturating_sub(1);
                    let c1 = row + (cx + 1).min(dx - 1);
                    // cells c0..=c1 are contiguous in `items`
                    let (s, e) = (g.cell_start[c0] as usize, g.cell_start[c1 + 1] as usize);
                    for &j in &g.items[s..e] {
                        let j = j as usize;
                        if j <= i {
                            continue;
                        }
                        let cut = radius[i] + radius[j] + extra;
                        if (pos[j] - pi).norm2() < cut * cut {
                            self.pair_i.push(i as u32);
                            self.pair_j.push(j as u32);
                        }
                    }
                }
            }
        }
        self.row_start.push(self.pair_i.len() as u32);
        // rows are built in order of i, but within a row j comes in cell order: sort rows
        for i in 0..n {
            let (s, e) = (self.row_start[i] as usize, self.row_start[i + 1] as usize);
            self.pair_j[s..e].sort_unstable();
        }
        self.rev_start.clear();
        self.rev_start.resize(n + 1, 0);
        for &j in &self.pair_j {
            self.rev_start[j as usize + 1] += 1;
        }
        for k in 0..n {
            self.rev_start[k + 1] += self.rev_start[k];
        }
        self.rev_pair.clear();
        self.rev_pair.resize(self.pair_j.len(), 0);
        let mut fill: Vec<u32> = self.rev_start[..n].to_vec();
        for (k, &j) in self.pair_j.iter().enumerate() {
            self.rev_pair[fill[j as usize] as usize] = k as u32;
            fill[j as usize] += 1;
        }
        self.ref_pos.clear();
        self.ref_pos.extend_from_slice(pos);
        self.builds += 1;
    }

    /// Index of pair (a, b) with a < b, if listed.
    pub fn find(&self, a: u32, b: u32) -> Option<usize> {
        let (s, e) = (
            self.row_start[a as usize] as usize,
            self.row_start[a as usize + 1] as usize,
        );
        self.pair_j[s..e].binary_search(&b).ok().map(|k| s + k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_exactly_the_brute_force_pairs() {
        let mut s = 12345u64;
        let mut rnd = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s % 1_000_000) as f64 / 1_000_000.0
        };
        let pos: Vec<Vec3> = (0..500)
            .map(|_| Vec3::new(rnd() * 0.02, rnd() * 0.01, rnd() * 0.005))
            .collect();
        let rad: Vec<f64> = (0..500).map(|_| 0.0005 + 0.0005 * rnd()).collect();
        let mut nl = NeighborList::new(0.0002);
        nl.build(&pos, &rad, 1e-5);
        let mut brute = 0;
        for i in 0..500 {
            for j in i + 1..500 {
                let cut = rad[i] + rad[j] + 1e-5 + 0.0002;
                if (pos[i] - pos[j]).norm2() < cut * cut {
                    brute += 1;
                    assert!(nl.find(i as u32, j as u32).is_some(), "missing {i} {j}");
                }
            }
        }
        assert_eq!(brute, nl.len());
        for j in 0..500 {
            for &k in &nl.rev_pair[nl.rev_start[j] as usize..nl.rev_start[j + 1] as usize] {
                assert_eq!(nl.pair_j[k as usize] as usize, j);
            }
        }
    }
}
