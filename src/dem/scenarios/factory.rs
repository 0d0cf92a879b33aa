//! The particle factory: seeded placement of spheres in a box without initial
//! overlap (a jittered lattice visited in a random order), and the seeded
//! random numbers the scenarios use (SplitMix64: small, fast, the same on
//! every platform).

use super::super::vec3::Vec3;

/// SplitMix64 (Steele, Lea & Flood 2014).
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed ^ 0x5DEE_CE66_D1CE_4E5B)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Uniform in [a, b).
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }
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

#[cfg(test)]
mod tests {
    use super::*;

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
