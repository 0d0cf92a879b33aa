//! The particle factory: seeded placement of spheres in a box without initial
//! overlap (a jittered lattice visited in a random order, or a loose random
//! column), drawn from the crate's one seeded generator ([`crate::rng::Rng`]).

use super::super::vec3::Vec3;

pub use crate::rng::Rng;

/// The solid volume (m³) of spheres of these radii.
pub fn solid_volume(radii: &[f64]) -> f64 {
    radii
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
        .sum()
}

/// Places `count` spheres of radius up to `r_max` inside the box [lo, hi]
/// (centres at least `r_max` from the faces) with no two closer than 2·r_max:
/// a cubic lattice of pitch 2·r_max·(1 + gap), each site jittered by up to
/// gap·r_max/2, filled bottom-up (lowest layers first) in a seeded random order
/// within each layer. Errors when the box holds fewer sites than `count`;
/// `count = usize::MAX` takes every site.
pub fn fill_box(
    lo: Vec3,
    hi: Vec3,
    r_max: f64,
    count: usize,
    gap: f64,
    rng: &mut Rng,
) -> Result<Vec<Vec3>, String> {
    let pitch = 2.0 * r_max * (1.0 + gap);
    let jitter = 0.5 * gap * r_max;
    // sites keep r_max + jitter from the faces, so jittered centres stay r_max inside
    let edge = r_max + jitter;
    let n_of = |a: f64, b: f64| (((b - a) - 2.0 * edge) / pitch).floor() as i64 + 1;
    let (nx, ny, nz) = (n_of(lo.x, hi.x), n_of(lo.y, hi.y), n_of(lo.z, hi.z));
    if nx < 1 || ny < 1 || nz < 1 {
        return Err("the insertion region is smaller than one particle".into());
    }
    let per_layer = (nx * ny) as usize;
    let capacity = per_layer * nz as usize;
    if capacity < count && count != usize::MAX {
        return Err(format!(
            "the insertion region holds {capacity} particles, {count} requested"
        ));
    }
    let count = count.min(capacity);
    let mut out = Vec::with_capacity(count);
    let mut layer: Vec<(i64, i64)> = Vec::with_capacity(per_layer);
    for k in 0..nz {
        layer.clear();
        layer.extend((0..nx).flat_map(|i| (0..ny).map(move |j| (i, j))));
        // Fisher–Yates
        for a in (1..layer.len()).rev() {
            let b = (rng.next_u64() % (a as u64 + 1)) as usize;
            layer.swap(a, b);
        }
        for &(i, j) in &layer {
            if out.len() == count {
                return Ok(out);
            }
            let site = Vec3::new(
                lo.x + edge + pitch * i as f64,
                lo.y + edge + pitch * j as f64,
                lo.z + edge + pitch * k as f64,
            );
            let jit = Vec3::new(
                rng.range(-jitter, jitter),
                rng.range(-jitter, jitter),
                rng.range(-jitter, jitter),
            );
            out.push(site + jit);
        }
    }
    Ok(out)
}

/// Where a loose column stands: centred on the origin of the xy plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Region {
    /// The rectangle of half extents `hx`, `hy` (m).
    Rect { hx: f64, hy: f64 },
    /// The disc of radius `radius` (m), e.g. a beaker's inside.
    Disc { radius: f64 },
}

impl Region {
    pub(crate) fn area(&self) -> f64 {
        match *self {
            Region::Rect { hx, hy } => 4.0 * hx * hy,
            Region::Disc { radius } => std::f64::consts::PI * radius * radius,
        }
    }

    /// Whether (`x`, `y`) lies inside the region shrunk by `inset` (m).
    pub(crate) fn contains_inset(&self, x: f64, y: f64, inset: f64) -> bool {
        match *self {
            Region::Rect { hx, hy } => x.abs() < hx - inset && y.abs() < hy - inset,
            Region::Disc { radius } => {
                let rc = radius - inset;
                rc > 0.0 && x * x + y * y < rc * rc
            }
        }
    }
}

/// A random loose column at rest, the protocol of LAMMPS's
/// `peers/lammps/bulk/gen_column.py`: centres uniform in `region` shrunk by
/// 1.05 r (each particle by its own radius) and in z over
/// [z0 + 1.05 r, z0 + H], placed by random sequential addition with a gap of
/// 5 % of the radii sum between any two (2.1 R for one size), H chosen so the
/// column's solid volume over the whole section is `solid_fraction`. Returns
/// the centres in the order of `radii` and the column's top z0 + H + r_max.
/// Nothing of a lattice is left in it: when it collapses under gravity the
/// packing is made by the fall. Errors (a sentence) when the fraction is
/// outside (0, 0.3] or the column cannot take a particle after 200 tries per
/// particle.
pub fn loose_column(
    region: Region,
    z0: f64,
    radii: &[f64],
    solid_fraction: f64,
    rng: &mut Rng,
) -> Result<(Vec<Vec3>, f64), String> {
    if !(solid_fraction > 0.0 && solid_fraction <= 0.3) {
        return Err(format!(
            "must lie in (0, 0.3] (got {solid_fraction}); random sequential addition with a 5 % gap jams near 0.33"
        ));
    }
    let r_max = radii.iter().copied().fold(0.0, f64::max);
    let volume = solid_volume(radii);
    let h = 1.05 * r_max + volume / (solid_fraction * region.area());
    let (top, bottom) = (z0 + h, z0);
    let cell = 2.1 * r_max;
    let key = |p: Vec3| {
        (
            (p.x / cell).floor() as i64,
            (p.y / cell).floor() as i64,
            (p.z / cell).floor() as i64,
        )
    };
    let mut grid: std::collections::HashMap<(i64, i64, i64), Vec<u32>> =
        std::collections::HashMap::new();
    let mut out: Vec<Vec3> = Vec::with_capacity(radii.len());
    let mut tries = 0usize;
    let limit = 200usize.saturating_mul(radii.len().max(1));
    for &r in radii {
        let inset = 1.05 * r;
        loop {
            tries += 1;
            if tries > limit {
                return Err(format!(
                    "the loose column took {} of {} particles in {limit} tries; lower the solid fraction",
                    out.len(),
                    radii.len()
                ));
            }
            let (x, y) = match region {
                Region::Rect { hx, hy } => {
                    if hx <= inset || hy <= inset {
                        return Err("the region is narrower than one particle".into());
                    }
                    (
                        rng.range(-hx + inset, hx - inset),
                        rng.range(-hy + inset, hy - inset),
                    )
                }
                Region::Disc { radius } => {
                    let rc = radius - inset;
                    if rc <= 0.0 {
                        return Err("the region is narrower than one particle".into());
                    }
                    let (x, y) = (rng.range(-rc, rc), rng.range(-rc, rc));
                    if x * x + y * y > rc * rc {
                        continue;
                    }
                    (x, y)
                }
            };
            let z = rng.range(bottom + inset, top);
            let p = Vec3::new(x, y, z);
            let (ci, cj, ck) = key(p);
            let mut free = true;
            'near: for di in -1..=1 {
                for dj in -1..=1 {
                    for dk in -1..=1 {
                        if let Some(v) = grid.get(&(ci + di, cj + dj, ck + dk)) {
                            for &k in v {
                                let q = out[k as usize];
                                let d = 1.05 * (r + radii[k as usize]);
                                if (p - q).norm2() < d * d {
                                    free = false;
                                    break 'near;
                                }
                            }
                        }
                    }
                }
            }
            if free {
                grid.entry((ci, cj, ck)).or_default().push(out.len() as u32);
                out.push(p);
                break;
            }
        }
    }
    Ok((out, top + r_max))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_loose_column_has_its_solid_fraction_no_overlap_and_no_lattice() {
        let radii = vec![1e-3; 600];
        let region = Region::Disc { radius: 0.02 };
        let (a, top) = loose_column(region, 0.0, &radii, 0.25, &mut Rng::new(3)).unwrap();
        let (b, _) = loose_column(region, 0.0, &radii, 0.25, &mut Rng::new(3)).unwrap();
        let (c, _) = loose_column(region, 0.0, &radii, 0.25, &mut Rng::new(4)).unwrap();
        assert_eq!(a, b, "seeded");
        assert_ne!(a, c);
        // the protocol's height: 1.05 R + N V / (phi pi Rb^2)
        let v = 600.0 * 4.0 / 3.0 * std::f64::consts::PI * 1e-9;
        let h = 1.05e-3 + v / (0.25 * std::f64::consts::PI * 4e-4);
        assert!((top - (h + 1e-3)).abs() < 1e-12, "{top} vs {h}");
        for (k, p) in a.iter().enumerate() {
            assert!((p.x * p.x + p.y * p.y).sqrt() <= 0.02 - 1.05e-3 + 1e-12);
            assert!(p.z >= 1.05e-3 && p.z <= h);
            for q in &a[k + 1..] {
                assert!((*p - *q).norm() >= 2.1e-3 - 1e-12, "overlap");
            }
        }
        // no lattice: the x coordinates modulo a lattice pitch are spread evenly
        let pitch = 2.1e-3;
        let mut bins = [0usize; 4];
        for p in &a {
            let f = (p.x / pitch).rem_euclid(1.0);
            bins[((f * 4.0) as usize).min(3)] += 1;
        }
        assert!(bins.iter().all(|&n| n > 100), "{bins:?}");
        // a fraction RSA cannot reach is refused with the reason
        let e = loose_column(region, 0.0, &radii, 0.5, &mut Rng::new(1)).unwrap_err();
        assert!(e.contains("(0, 0.3]"), "{e}");
        // a rectangle works the same way, sizes mixed
        let mixed: Vec<f64> = (0..300)
            .map(|k| 1e-3 * (0.8 + 0.4 * (k % 5) as f64 / 4.0))
            .collect();
        let (m, _) = loose_column(
            Region::Rect { hx: 0.01, hy: 0.02 },
            0.001,
            &mixed,
            0.2,
            &mut Rng::new(9),
        )
        .unwrap();
        for (k, p) in m.iter().enumerate() {
            assert!(p.x.abs() <= 0.01 - 1.05 * mixed[k] + 1e-12 && p.z >= 0.001 + 1.05 * mixed[k]);
            for (j, q) in m.iter().enumerate().skip(k + 1) {
                assert!((*p - *q).norm() >= 1.05 * (mixed[k] + mixed[j]) - 1e-12);
            }
        }
    }

    #[test]
    fn no_overlap_inside_the_box_and_seeded() {
        let (lo, hi) = (Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.01, 0.01, 0.02));
        let a = fill_box(lo, hi, 0.0008, 100, 0.05, &mut Rng::new(7)).unwrap();
        let b = fill_box(lo, hi, 0.0008, 100, 0.05, &mut Rng::new(7)).unwrap();
        let c = fill_box(lo, hi, 0.0008, 100, 0.05, &mut Rng::new(8)).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        for (k, p) in a.iter().enumerate() {
            assert!(
                p.x >= 0.0008 - 1e-12 && p.x <= 0.01 - 0.0008 + 1e-12,
                "{p:?}"
            );
            for q in &a[k + 1..] {
                assert!((*p - *q).norm() >= 0.0016, "overlap");
            }
        }
        assert!(fill_box(lo, hi, 0.0008, 10_000, 0.05, &mut Rng::new(1)).is_err());
    }
}
